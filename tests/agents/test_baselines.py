"""Classical controllers: interface, mode checks, physics sanity on a fixed road."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import road_env  # noqa: F401
from agents.baselines import CONTROLLERS, make_controller
from agents.controller import obs_dim
from agents.evaluate import Protocol, rollout
from agents.lqg import relative_model
from road_env.dynamics import stiffness_matrix
from road_env.layout import DOF
from road_env.params import VehicleParams

NAMES = list(CONTROLLERS)


def test_relative_model_absorbs_the_tyre_input():
    p = VehicleParams()
    m = relative_model(p)
    e = np.zeros((5, 2))
    e[3, 0] = e[4, 1] = 1.0
    np.testing.assert_allclose(stiffness_matrix(p) @ np.linalg.inv(m.T) @ e,
                               np.array([[0, 0], [0, 0], [0, 0], [p.k_w1, 0], [0, p.k_w2]]),
                               atol=1e-6)
    assert np.max(np.linalg.eigvals(m.A).real) < 0


@pytest.mark.parametrize("name", NAMES)
def test_predict_single_and_batched(name):
    ctrl = make_controller(name)
    n = ctrl.obs_dim
    a, state = ctrl.predict(np.zeros(n, np.float32))
    assert a.shape == (2,) and a.dtype == np.float32 and state is None
    a, _ = ctrl.predict(np.zeros((3, n), np.float32), episode_start=np.ones(3, bool))
    assert a.shape == (3, 2) and np.all(np.abs(a) <= 1)


@pytest.mark.parametrize("name", [n for n in NAMES if n != "passive"])
def test_wrong_mode_is_rejected(name):
    ctrl = make_controller(name)
    for mode in ("blind", "estimated", "oracle"):
        if mode == ctrl.observation:
            continue
        with pytest.raises(ValueError, match=f"needs the '{ctrl.observation}' observation"):
            ctrl.predict(np.zeros(obs_dim(mode), np.float32))


def test_preview_controller_refuses_blind_mode():
    with pytest.raises(ValueError, match="'oracle', 'estimated' or 'ica', got 'blind'"):
        make_controller("lqr-preview", observation="blind")


@pytest.mark.parametrize(("name", "mode", "estimator"), [
    ("lqr-preview", "oracle", None),
    ("lqr-preview-estimated", "estimated", "wheel_eom_delay"),
    ("lqr-preview-ica", "estimated", "paper_ica"),
    ("lqr", "blind", None),
])
def test_controller_names_say_which_estimator_runs(name, mode, estimator):
    ctrl = make_controller(name)
    assert (ctrl.observation, ctrl.estimator) == (mode, estimator)


def test_a_blind_controller_refuses_an_estimator():
    with pytest.raises(ValueError, match="estimator='paper_ica' runs only with"):
        make_controller("passive", estimator="paper_ica")


def test_filter_state_kept_and_reset_on_episode_start():
    ctrl = make_controller("skyhook")
    obs = np.zeros((2, 12), np.float32)
    obs[:, 4:6] = 1.0  # 5 m/s^2 at both mounts
    a1, _ = ctrl.predict(obs, episode_start=np.ones(2, bool))
    a2, _ = ctrl.predict(obs, episode_start=np.zeros(2, bool))
    assert np.all(np.abs(a2) > np.abs(a1))  # integrated velocity grows
    a3, _ = ctrl.predict(obs, episode_start=np.array([True, False]))
    np.testing.assert_allclose(a3[0], a1[0])
    assert np.all(np.abs(a3[1]) > np.abs(a2[1]))


@pytest.mark.parametrize("name", NAMES)
def test_sb3_evaluate_policy(name):
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.evaluation import evaluate_policy

    from agents.training import env_kwargs_for

    ctrl = make_controller(name)
    kwargs = env_kwargs_for(ctrl.observation, episode_seconds=0.5, actuation=ctrl.actuation)
    venv = make_vec_env("road_env/HalfCar-v0", n_envs=2, seed=5,
                        env_kwargs={**kwargs, "max_episode_steps": 50})
    mean, std = evaluate_policy(ctrl, venv, n_eval_episodes=2, warn=False)
    assert np.isfinite(mean) and np.isfinite(std)
    venv.close()


def test_rollout_matches_the_single_env():
    """Batch member i of the evaluation core is env.reset(seed=s_i, options=cell_i)."""
    protocol = Protocol(classes=("C",), speeds=(20.0,), events=("bump",), episodes=2,
                        episode_seconds=0.5, burn_in_seconds=0.0)
    ctrl = make_controller("lqr")
    res = rollout(ctrl, protocol)
    seeds, options, _ = protocol.members()
    env = gym.make("road_env/HalfCar-v0", observation="blind", episode_seconds=0.5,
                   warmup_seconds=0.0, max_episode_steps=50)
    obs, _ = env.reset(seed=seeds[1], options=options[1])
    ctrl.reset()
    seat, total = [], 0.0
    start = True
    for _ in range(50):
        a, _ = ctrl.predict(obs, episode_start=np.array([start]))
        start = False
        obs, reward, *_ = env.step(a)
        total += reward
        seat.append(env.unwrapped.core.acceleration[0, DOF.index("seat")])
    # to rounding: the filter's matrix products of a batch of 2 and of 1 take other BLAS paths
    np.testing.assert_allclose(res["seat_acc"][:, 1], seat, rtol=1e-6, atol=1e-6)
    # the protocol's return is the environment's own reward, summed
    assert res["metrics"]["return"][1] == pytest.approx(total, rel=1e-6)


@pytest.fixture(scope="module")
def fixed_road_results():
    protocol = Protocol(classes=("C",), speeds=(20.0,), events=("none",), episodes=2,
                        episode_seconds=4.0, seed=11)
    return {n: rollout(make_controller(n), protocol)["metrics"]
            for n in ("passive", "skyhook", "lqr")}


@pytest.mark.parametrize("name", ["skyhook", "lqr"])
def test_active_control_lowers_seat_a_w(fixed_road_results, name):
    """Physical sanity: the paper's 2 %-damped car gains a lot from skyhook and LQR."""
    passive = fixed_road_results["passive"]["seat_a_w"]
    active = fixed_road_results[name]["seat_a_w"]
    assert np.all(active < 0.7 * passive)


@pytest.mark.parametrize(("name", "estimator"), [("lqr-preview-estimated", "wheel_eom_delay"),
                                               ("lqr-preview-ica", "paper_ica")])
def test_lqr_preview_runs_on_the_estimated_preview(name, estimator):
    protocol = Protocol(classes=("C",), speeds=(20.0,), events=("none",), episodes=1,
                        episode_seconds=0.5)
    res = rollout(make_controller(name), protocol)
    assert np.isfinite(res["metrics"]["seat_a_w"]).all()
    assert (res["observation"], res["estimator"]) == ("estimated", estimator)


def test_semi_active_controllers_command_coefficients():
    from agents.baselines import SemiSkyhook

    lo, hi = 500.0, 4000.0
    fixed = {at: make_controller(f"damper-{at}") for at in ("min", "max")}
    obs = np.zeros((3, 14))  # the blind semi-active layout
    np.testing.assert_array_equal(fixed["min"].predict(obs)[0], -1.0)
    np.testing.assert_array_equal(fixed["max"].predict(obs)[0], 1.0)
    sky = SemiSkyhook(c_sky=2000.0, damper_min=lo, damper_max=hi)
    assert sky.actuation == "semi_active"
    sky.predict(obs)  # at rest: body velocities 0
    obs[:, 4:6] = 1.0 / sky.control_dt / 5.0  # mount accelerations: v_b = 1 m/s after a step
    obs[:, 2:4] = np.array([[1.0, -1.0], [0.8, 4.0], [2.0, 1e-9]])  # rates 0.5 m/s * value
    action, _ = sky.predict(obs)
    vb = sky._vb
    rate = obs[:, 2:4] * 0.5
    c = np.clip(2000.0 * vb / rate, lo, hi)  # the clipped continuous skyhook
    np.testing.assert_allclose(action, 2.0 * (c - lo) / (hi - lo) - 1.0, rtol=1e-6)
    assert action[0, 1] == -1.0  # rate against the body velocity: the softest setting


def test_rollout_rejects_a_controller_of_the_other_actuation():
    protocol = Protocol(classes=("C",), speeds=(20.0,), events=("none",), episodes=1,
                        episode_seconds=0.5, burn_in_seconds=0.0,
                        env_kwargs={"actuation": "semi_active"})
    with pytest.raises(ValueError, match="actuation"):
        rollout(make_controller("skyhook"), protocol)
    res = rollout(make_controller("semi-skyhook"), protocol)
    assert np.isfinite(res["metrics"]["seat_a_w"]).all()


def test_added_damping_is_a_damper_on_the_measured_deflection_rates():
    ctrl = make_controller("added-damping", tuned=False, c_add=2000.0)
    obs = np.zeros((2, 12))
    obs[:, 2:4] = [[0.1, -0.2], [0.4, 0.0]]  # rates over RATE_SCALE (0.5 m/s)
    a, _ = ctrl.predict(obs)
    np.testing.assert_allclose(a, -2000.0 * obs[:, 2:4] * 0.5 / 1500.0, rtol=1e-6)
    assert ctrl.gains() == {"c_add": 2000.0}


def test_tuned_gains_are_read_per_vehicle(tmp_path):
    import json

    from agents.baselines import load_tuned_gains

    path = tmp_path / "gains.json"
    path.write_text(json.dumps({"vehicles": {
        "paper": {"gains": {"skyhook": {"c_sky": 111.0}}},
        "passenger_car_25ms": {"gains": {"skyhook": {"c_sky": 222.0}}}}}))
    assert load_tuned_gains(path, "paper") == {"skyhook": {"c_sky": 111.0}}
    assert load_tuned_gains(path, "passenger_car_25ms")["skyhook"]["c_sky"] == 222.0
    assert load_tuned_gains(path, "typical_passenger_car") == {}
