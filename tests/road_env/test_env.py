"""The environments: checkers, determinism, vector parity, pickling, reward terms, bad input."""

from __future__ import annotations

import copy
import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env

import road_env  # noqa: F401  (registers the ids)
from road_env.config import DEFAULT_ESTIMATOR, REGISTERED_MEASUREMENT
from road_env.half_car_env import HalfCarEnv
from road_env.observation import N_BLIND, NOMINAL_NOISE, ROAD_SCALE
from road_env.road import iso8608_profile, rear_wheel_profile
from road_env.simulation import SENSOR_CHANNELS
from road_env.vector_env import HalfCarVectorEnv

ENV_ID = "road_env/HalfCar-v0"
MODES = ["blind", "oracle", "estimated", "ica"]
"""Every name ``observation=`` takes ("ica": the estimated mode with the paper's ICA)."""
SETTINGS = {"semi_active": {"actuation": "semi_active", "actuator_tau": 0.02},
            "randomised": {"params_distribution": "default"}}
"""The settings beyond the default that the checkers and the parity tests cover."""


def _env(mode: str = "blind", **kwargs) -> HalfCarEnv:
    """HalfCarEnv in ``mode`` (the estimated modes with their default estimator)."""
    return HalfCarEnv(observation=mode, **kwargs)


def _rollout(env, seed, n, actions_seed=0):
    rng = np.random.default_rng(actions_seed)
    obs, _ = env.reset(seed=seed)
    out = [obs]
    rewards = []
    for _ in range(n):
        obs, r, te, tr, info = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
        out.append(obs)
        rewards.append(r)
        if te or tr:
            obs, _ = env.reset()
            out.append(obs)
    return np.array(out), np.array(rewards)


@pytest.mark.parametrize("mode", MODES)
def test_gymnasium_check_env(mode):
    gym_check_env(gym.make(ENV_ID, observation=mode).unwrapped, skip_render_check=True)


@pytest.mark.parametrize("mode", MODES)
def test_sb3_check_env(mode):
    from stable_baselines3.common.env_checker import check_env

    check_env(gym.make(ENV_ID, observation=mode), warn=True)


@pytest.mark.parametrize("setting", sorted(SETTINGS))
def test_both_checkers_in_the_other_settings(setting):
    from stable_baselines3.common.env_checker import check_env

    gym_check_env(gym.make(ENV_ID, observation="blind", **SETTINGS[setting]).unwrapped,
                  skip_render_check=True)
    check_env(gym.make(ENV_ID, observation="oracle", **SETTINGS[setting]), warn=True)


def test_registration():
    spec = gym.spec(ENV_ID)
    assert spec.max_episode_steps is None  # the env truncates at episode_seconds itself
    assert spec.entry_point == "road_env.half_car_env:HalfCarEnv"
    assert spec.vector_entry_point == "road_env.vector_env:HalfCarVectorEnv"
    env = gym.make(ENV_ID)
    assert isinstance(env.unwrapped, HalfCarEnv)
    config = env.unwrapped.config
    assert (config.observation, config.estimator) == ("estimated", "wheel_eom_delay")
    assert type(env.unwrapped.core.estimator).__name__ == "OnlineRoadEstimator"
    assert config.warmup_seconds == 10.0
    # Sensor noise and the odometry-like speed, every mode alike.
    for mode in MODES:
        c = gym.make(ENV_ID, observation=mode).unwrapped.config
        assert (c.sensor_noise, c.speed_bias_range, c.speed_noise) == (1.0, 0.02, 0.005)
    assert REGISTERED_MEASUREMENT == {"sensor_noise": 1.0, "speed_bias_range": 0.02,
                                      "speed_noise": 0.005}
    exact = gym.make(ENV_ID, sensor_noise=0.0, speed_bias_range=0.0, speed_noise=0.0)
    assert exact.unwrapped.config.sensor_noise == 0.0  # still available
    assert env.observation_space.shape == (12 + 2 * 10 + 1,)
    assert gym.make(ENV_ID, observation="blind").observation_space.shape == (12,)
    assert env.action_space == gym.spaces.Box(-1, 1, (2,), np.float32)


def test_unknown_keyword_is_an_error_that_names_it():
    with pytest.raises(TypeError, match="road_clas"):
        gym.make(ENV_ID, road_clas="B")
    with pytest.raises(TypeError, match="spead"):
        gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="vector_entry_point", spead=3.0)


@pytest.mark.parametrize(
    ("kwargs", "exc", "match"),
    [({"road_class": "Z"}, ValueError, "road_class must be one of"),
     ({"observation": "psychic"}, ValueError, "observation must be one of"),
     ({"road_method": "fractal"}, ValueError, "road_method must be one of"),
     ({"speed": -3.0}, ValueError, "speed must be positive"),
     ({"speed": float("nan")}, ValueError, "speed must be positive"),
     ({"sim_dt": 0.0}, ValueError, "sim_dt must be positive"),
     ({"control_dt": 0.0105}, ValueError, "whole multiple of sim_dt"),
     ({"preview_steps": 0}, ValueError, "preview_steps must be >= 1"),
     ({"params": "paper"}, TypeError, "params must be a VehicleParams"),
     ({"render_mode": "human"}, ValueError, "render_mode"),
     ({"observation": "ica", "estimator": "wheel_eom_delay"}, ValueError,
      r"observation='ica' is the estimated preview of the paper's ICA \(estimator="
      r"'paper_ica'\), got estimator='wheel_eom_delay'; for another estimator pass "
      r"observation='estimated'"),
     ({"observation": "blind", "estimator": "wheel_eom_delay"}, ValueError,
      r"estimator='wheel_eom_delay' runs only with observation='estimated'"),
     ({"observation": "oracle", "estimator": "paper_ica"}, ValueError,
      r"observation='oracle' has no estimated preview"),
     ({"actuation": "passive"}, ValueError, "actuation must be one of"),
     ({"damper_min": 0.0}, ValueError, "damper_min must be positive"),
     ({"damper_max": -1.0}, ValueError, "damper_max must be positive"),
     ({"damper_min": 3000.0, "damper_max": 2000.0}, ValueError,
      r"damper_min must be <= damper_max, got damper_min=3000.0 and damper_max=2000.0"),
     ({"params_distribution": "wide"}, ValueError, "params_distribution must be one of"),
     ({"params_distribution": {"m_b": (0.9, 1.1)}}, TypeError, "ParamsDistribution")],
)
def test_bad_constructor_arguments(kwargs, exc, match):
    with pytest.raises(exc, match=match):
        HalfCarEnv(**kwargs)


def test_bad_reset_options():
    env = HalfCarEnv()
    with pytest.raises(ValueError, match="road_class must be one of"):
        env.reset(options={"road_class": "Q"})
    with pytest.raises(ValueError, match="unknown reset option 'sped'"):
        env.reset(options={"sped": 3})
    with pytest.raises(ValueError, match="event must be one of"):
        env.reset(options={"event": "speed bump"})
    obs, info = env.reset(seed=3, options={"road_class": "d", "speed": 12.0})
    assert info["road_class"] == "D" and info["speed"] == 12.0
    assert obs[11] == pytest.approx(12.0 / 30.0)


def test_bad_action_leaves_the_state_unchanged():
    env = HalfCarEnv(observation="oracle")
    env.reset(seed=5)
    for _ in range(3):
        env.step(np.array([0.3, -0.2]))
    twin = copy.deepcopy(env)
    for bad in (np.array([np.nan, 0.0]), np.zeros(3), np.zeros((1, 2))):
        with pytest.raises(ValueError, match="action"):
            env.step(bad)
    a = np.array([0.5, 0.5], dtype=np.float32)
    o1, r1, *_ = env.step(a)
    o2, r2, *_ = twin.step(a)
    np.testing.assert_array_equal(o1, o2)
    assert r1 == r2


def test_out_of_range_actions_are_clipped():
    e1, e2 = HalfCarEnv(), HalfCarEnv()
    e1.reset(seed=1)
    e2.reset(seed=1)
    o1, r1, *_ = e1.step(np.array([7.0, -3.0]))
    o2, r2, *_ = e2.step(np.array([1.0, -1.0]))
    np.testing.assert_array_equal(o1, o2)
    assert o1[9] == pytest.approx(1.0) and o1[10] == pytest.approx(-1.0)


@pytest.mark.parametrize("mode", MODES)
def test_same_seed_same_episode(mode):
    a, ra = _rollout(_env(mode, road_class="C"), 11, 1200)
    b, rb = _rollout(_env(mode, road_class="C"), 11, 1200)
    c, _ = _rollout(_env(mode, road_class="C"), 12, 1200)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(ra, rb)
    assert not np.array_equal(a, c)


def test_reward_is_the_sum_of_its_terms():
    env = gym.make(ENV_ID, road_class="C", termination_penalty=7.0, w_actuator=0.5,
                   observation="blind")
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(200):
        _, r, _, _, info = env.step(rng.uniform(-1, 1, 2))
        terms = info["reward_terms"]
        assert set(terms) == {"comfort", "travel", "tyre_load", "actuator", "termination"}
        assert r == pytest.approx(sum(terms.values()), rel=1e-12, abs=1e-15)
        assert all(v <= 0 for v in terms.values())
        assert terms["comfort"] < 0 and terms["actuator"] < 0
        assert isinstance(info["newton_iterations"], int) and info["newton_iterations"] >= 10
        assert info["road"].shape == (2,)


def test_reward_weights_scale_their_terms():
    e1 = HalfCarEnv(w_comfort=1.0)
    e2 = HalfCarEnv(w_comfort=3.0)
    e1.reset(seed=2)
    e2.reset(seed=2)
    for _ in range(50):
        *_, i1 = e1.step(np.zeros(2))
        *_, i2 = e2.step(np.zeros(2))
    assert i2["reward_terms"]["comfort"] == pytest.approx(3 * i1["reward_terms"]["comfort"])
    assert i2["reward_terms"]["travel"] == pytest.approx(i1["reward_terms"]["travel"])


def test_oracle_preview_is_the_true_future_road_with_the_mask():
    env = HalfCarEnv(observation="oracle", preview_steps=20, speed=25.0)
    obs, info = env.reset(seed=4)
    p = env.config.preview_steps
    n_valid = int(np.floor(env.config.params.wheelbase / 25.0 / env.config.control_dt + 1e-9))
    assert n_valid == 10
    history = []
    previews = []
    for _ in range(60):
        previews.append(obs)
        obs, _, _, _, info = env.step(np.zeros(2))
        history.append(info["road"])
    history = np.array(history)
    previews = np.array(previews)
    mask = previews[0, N_BLIND + p:N_BLIND + 2 * p]
    np.testing.assert_array_equal(mask, [1.0] * n_valid + [0.0] * (p - n_valid))
    rear_preview = previews[:, N_BLIND:N_BLIND + p] * ROAD_SCALE
    front_now = previews[:, N_BLIND + 2 * p] * ROAD_SCALE
    front_preview = previews[:, N_BLIND + 2 * p + 1:] * ROAD_SCALE
    rear_now = history[:59, 1]  # road under the rear wheel at the instant of previews[1:]
    np.testing.assert_allclose(front_now[1:], history[:59, 0] - rear_now, rtol=1e-5,
                               atol=1e-8)
    for i in range(1, n_valid + 1):
        np.testing.assert_allclose(rear_preview[1: 60 - i, i - 1],
                                   history[i:59, 1] - rear_now[: 59 - i], rtol=1e-5,
                                   atol=1e-8)
    assert np.all(rear_preview[:, n_valid:] == 0.0)
    for i in range(1, p + 1):
        np.testing.assert_allclose(front_preview[1: 60 - i, i - 1],
                                   history[i:59, 0] - rear_now[: 59 - i], rtol=1e-5,
                                   atol=1e-8)


def test_oracle_rear_holds_the_estimated_layout_with_the_oracle_values():
    """``"oracle_rear"``: the estimated mode's entries (names and length), each equal to the
    oracle's entry of that name on the same drive; the oracle's front preview left out."""
    from road_env.observation import observation_layout

    rear = observation_layout("oracle_rear", 10)
    assert [n for n, *_ in rear] == [n for n, *_ in observation_layout("estimated", 10)]
    a, b = HalfCarEnv(observation="oracle"), HalfCarEnv(observation="oracle_rear")
    oa, _ = a.reset(seed=5)
    ob, _ = b.reset(seed=5)
    assert ob.shape == (len(rear),)
    for t in range(40):
        action = np.array([0.4 * np.sin(t / 4.0), -0.3])
        np.testing.assert_array_equal(ob, oa[:len(rear)])
        oa, *_ = a.step(action)
        ob, *_ = b.step(action)
    assert np.any(ob[N_BLIND:N_BLIND + 10] != 0.0)


def test_sensor_noise_comes_from_the_env_rng():
    a, _ = _rollout(HalfCarEnv(sensor_noise=1.0), 3, 50)
    b, _ = _rollout(HalfCarEnv(sensor_noise=1.0), 3, 50)
    clean, _ = _rollout(HalfCarEnv(sensor_noise=0.0), 3, 50)
    np.testing.assert_array_equal(a, b)
    diff = (a - clean)[1:, 0] * 0.05
    assert 0.5e-4 < diff.std() < 2e-4  # 0.1 mm RMS on the deflection


def test_termination_is_explained_and_finite():
    env = HalfCarEnv(road_class="E", bump_stop=0.01)
    env.reset(seed=0)
    for _ in range(1000):
        obs, r, te, tr, info = env.step(np.zeros(2))
        if te:
            break
    assert te and not tr
    assert info["error"] == "suspension travel beyond the bump stop"
    assert info["reward_terms"]["termination"] == -100.0
    assert np.all(np.isfinite(obs)) and np.isfinite(r)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(2))


def test_newton_failure_ends_the_episode_without_nan():
    from road_env import IntegratorSettings

    env = HalfCarEnv(road_class="C", integrator=IntegratorSettings(tol=1e-18, max_iter=2))
    obs0, _ = env.reset(seed=0)
    obs, r, te, tr, info = env.step(np.zeros(2))
    assert te and "Newton" in info["error"]
    assert np.all(np.isfinite(obs)) and np.isfinite(r)
    np.testing.assert_array_equal(obs, obs0)  # the state before the failed step


def test_truncation_at_episode_end():
    env = gym.make(ENV_ID, episode_seconds=0.5, max_episode_steps=1000, observation="blind")
    env.reset(seed=0)
    steps = 0
    while True:
        *_, te, tr, _ = env.step(np.zeros(2))
        steps += 1
        if tr or te or steps > 100:
            break
    assert steps == 50 and tr and not te


def test_pickle_round_trip_continues_identically():
    env = gym.make(ENV_ID, observation="oracle", road_class="B")
    env.reset(seed=9)
    for _ in range(10):
        env.step(np.array([0.1, 0.2]))
    clone = pickle.loads(pickle.dumps(env))
    for _ in range(20):
        o1, r1, *_ = env.step(np.array([-0.3, 0.4]))
        o2, r2, *_ = clone.step(np.array([-0.3, 0.4]))
        np.testing.assert_array_equal(o1, o2)
        assert r1 == r2


def test_render_rgb_array_headless():
    env = gym.make(ENV_ID, render_mode="rgb_array", observation="blind")
    env.reset(seed=0)
    env.step(np.zeros(2))
    frame = env.render()
    assert frame.shape == (300, 600, 3) and frame.dtype == np.uint8
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 10


# ------------------------------------------------------------------ vector env


def test_make_vec_uses_the_native_vector_env():
    venv = gym.make_vec(ENV_ID, num_envs=3, vectorization_mode="vector_entry_point",
                        observation="blind")
    assert isinstance(venv.unwrapped, HalfCarVectorEnv)
    assert venv.observation_space.shape == (3, 12)
    assert venv.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP
    obs, _ = venv.reset(seed=0)
    assert venv.observation_space.contains(obs)
    obs, r, te, tr, infos = venv.step(venv.action_space.sample())
    assert obs.shape == (3, 12) and r.shape == (3,) and infos["road"].shape == (3, 2)


@pytest.mark.parametrize("continue_drive", [True, False])
@pytest.mark.parametrize("mode", MODES)
def test_vector_env_matches_single_envs_step_for_step(mode, continue_drive):
    kwargs = {"observation": mode, "road_class": "C", "episode_seconds": 0.5,
              "sensor_noise": 1.0, "continue_drive": continue_drive}
    _check_parity(kwargs)


@pytest.mark.parametrize("continue_drive", [True, False])
@pytest.mark.parametrize("setting", sorted(SETTINGS))
def test_vector_env_matches_single_envs_in_the_other_settings(setting, continue_drive):
    _check_parity({"observation": "oracle", "road_class": "C", "episode_seconds": 0.5,
                   "sensor_noise": 1.0, "continue_drive": continue_drive,
                   **SETTINGS[setting]})


def _check_parity(kwargs):
    """Sub-env i of the vector env equals a single env seeded seed + i, step for step,
    across episode ends (NEXT_STEP autoreset), with the same info."""
    n, steps, seed = 3, 130, 21
    venv = HalfCarVectorEnv(num_envs=n, **kwargs)
    singles = [HalfCarEnv(**kwargs) for _ in range(n)]
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (steps, n, 2))
    vobs, _ = venv.reset(seed=seed)
    sobs = np.array([e.reset(seed=seed + i)[0] for i, e in enumerate(singles)])
    np.testing.assert_array_equal(vobs, sobs)
    done = np.zeros(n, dtype=bool)
    ends = 0
    for t in range(steps):
        vobs, vr, vte, vtr, vinfo = venv.step(actions[t])
        for i, e in enumerate(singles):
            if done[i]:  # NEXT_STEP autoreset: this step is the reset
                o, _ = e.reset()
                r, te, tr = 0.0, False, False
            else:
                o, r, te, tr, info = e.step(actions[t, i])
                assert vinfo["actuator_power"][i] == info["actuator_power"]
                np.testing.assert_array_equal(vinfo["road"][i], info["road"])
            np.testing.assert_array_equal(vobs[i], o, err_msg=f"env {i} step {t}")
            assert vr[i] == r and vte[i] == te and vtr[i] == tr
            done[i] = te or tr
            ends += done[i]
    assert ends >= 2 * n  # every sub-env crossed two episode ends


def test_estimated_observation_in_the_vector_env():
    n = 3
    venv = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point",
                        road_class="C", sensor_noise=1.0, episode_seconds=2.0)
    p = venv.unwrapped.config.preview_steps
    obs, _ = venv.reset(seed=0)
    assert venv.observation_space.contains(obs)
    rng = np.random.default_rng(0)
    for _ in range(250):  # crosses an episode end (NEXT_STEP autoreset)
        obs, r, te, tr, infos = venv.step(rng.uniform(-1, 1, (n, 2)).astype(np.float32))
        assert venv.observation_space.contains(obs) and np.all(np.isfinite(r))
        assert infos["road_estimate"].shape == (n, 2)
        mask = obs[:, N_BLIND + p:N_BLIND + 2 * p]
        assert np.all((mask == 0) | (mask == 1))
        assert np.all(obs[:, N_BLIND:N_BLIND + p][mask == 0] == 0)


def test_vector_env_bad_action_leaves_state():
    venv = HalfCarVectorEnv(num_envs=2)
    venv.reset(seed=0)
    state = venv.core.state.copy()
    with pytest.raises(ValueError, match="NaN"):
        venv.step(np.array([[0.0, 0.0], [np.nan, 0.0]]))
    with pytest.raises(ValueError, match="shape"):
        venv.step(np.zeros(2))
    np.testing.assert_array_equal(venv.core.state, state)
    venv.step(np.zeros((2, 2)))


def test_sb3_subproc_vec_env_runs():
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    # "module:id" makes each worker process import road_env (and so register the id).
    venv = make_vec_env(f"road_env:{ENV_ID}", n_envs=2, seed=0, vec_env_cls=SubprocVecEnv,
                        env_kwargs={"observation": "oracle"})
    try:
        venv.reset()
        for _ in range(5):
            obs, r, done, infos = venv.step(np.zeros((2, 2), dtype=np.float32))
        assert obs.shape == (2, 43) and np.all(np.isfinite(r))
    finally:
        venv.close()


def test_actuator_limit_and_first_order_lag():
    tau, dt_c = 0.05, 0.01
    ideal = HalfCarEnv(max_force=800.0)
    lagged = HalfCarEnv(max_force=800.0, actuator_tau=tau)
    ideal.reset(seed=0)
    lagged.reset(seed=0)
    forces = []
    for _ in range(20):
        o_i, *_ = ideal.step(np.array([1.0, -0.5]))
        o_l, *_ = lagged.step(np.array([1.0, -0.5]))
        forces.append(o_l[9:11] * 800.0)
    assert o_i[9] * 800.0 == pytest.approx(800.0) and o_i[10] * 800.0 == pytest.approx(-400.0)
    t = dt_c * np.arange(1, 21)
    # Exact first-order response to a step command.
    np.testing.assert_allclose(np.array(forces)[:, 0], 800.0 * (1 - np.exp(-t / tau)),
                               rtol=1e-5)
    np.testing.assert_allclose(np.array(forces)[:, 1], -400.0 * (1 - np.exp(-t / tau)),
                               rtol=1e-5)


def test_semi_active_coefficients_are_observed_and_follow_the_lag():
    tau, dt_c, c_lo, c_hi = 0.05, 0.01, 800.0, 3000.0
    kw = {"actuation": "semi_active", "damper_min": c_lo, "damper_max": c_hi}
    ideal = HalfCarEnv(**kw)
    lagged = HalfCarEnv(actuator_tau=tau, **kw)
    ideal.reset(seed=0)
    o_l, _ = lagged.reset(seed=0)
    mid = 0.5 * (c_lo + c_hi)  # a new drive's coefficient: the zero action's
    np.testing.assert_allclose(o_l[9:11] * c_hi, [mid, mid], rtol=1e-6)
    coefs = []
    for _ in range(20):
        o_i, *_ = ideal.step(np.array([1.0, -1.0]))
        o_l, *_ = lagged.step(np.array([1.0, -1.0]))
        coefs.append(o_l[9:11] * c_hi)
    np.testing.assert_allclose(o_i[9:11] * c_hi, [c_hi, c_lo], rtol=1e-6)
    t = dt_c * np.arange(1, 21)
    np.testing.assert_allclose(np.array(coefs)[:, 0], c_hi + (mid - c_hi) * np.exp(-t / tau),
                               rtol=1e-5)
    np.testing.assert_allclose(np.array(coefs)[:, 1], c_lo + (mid - c_lo) * np.exp(-t / tau),
                               rtol=1e-5)


@pytest.mark.parametrize("observation", ["blind", "estimated", "oracle"])
def test_semi_active_observation_closes_with_the_commanded_coefficients(observation):
    """The last two entries hold the command of the last step, before the lag: the new
    drive's mid coefficient after reset, then each action's coefficient, while entries 9-10
    still lag behind it."""
    c_lo, c_hi = 800.0, 3000.0
    env = HalfCarEnv(actuation="semi_active", damper_min=c_lo, damper_max=c_hi,
                     actuator_tau=0.05, observation=observation, warmup_seconds=0.0)
    from road_env.observation import observation_layout

    names = [n for n, _, _ in observation_layout(observation, env.config.preview_steps,
                                                   "semi_active")]
    obs, _ = env.reset(seed=3)
    assert obs.shape == env.observation_space.shape
    np.testing.assert_allclose(obs[-2:] * c_hi, [1900.0, 1900.0], rtol=1e-6)
    for action in ([1.0, -1.0], [-0.5, 0.25], [0.0, 1.0]):
        obs, *_ = env.step(np.array(action))
        commanded = c_lo + 0.5 * (np.array(action) + 1.0) * (c_hi - c_lo)
        np.testing.assert_allclose(obs[-2:] * c_hi, commanded, rtol=1e-6)
        assert np.all(np.abs(obs[9:11] * c_hi - commanded) > 1.0)  # the lag acts
    assert len(names) == obs.shape[0]
    assert names[-2:] == ["damper_coefficient_commanded_front",
                          "damper_coefficient_commanded_rear"]


def test_the_default_damper_range_brackets_passive_passenger_car_damping():
    """damper_min and damper_max sit either side of the 0.2-0.4 corner damping ratio of a
    passive passenger-car damper on both built-in cars (sprung mass by the lever rule), and
    the realistic car's passive damper lies within them."""
    from road_env.config import HalfCarConfig
    from road_env.params import VehicleParams

    cfg = HalfCarConfig()
    for p in (VehicleParams(), VehicleParams.typical_passenger_car()):
        sprung = p.m_b + p.m_d
        for k, share in ((p.k_b1, p.l_2 / p.wheelbase), (p.k_b2, p.l_1 / p.wheelbase)):
            critical = 2.0 * np.sqrt(k * sprung * share)
            assert cfg.damper_min / critical < 0.2
            assert cfg.damper_max / critical > 0.4
    real = VehicleParams.typical_passenger_car()
    assert cfg.damper_min < real.b_b1 < cfg.damper_max
    assert cfg.damper_min < real.b_b2 < cfg.damper_max


def test_a_randomised_drive_is_the_fixed_env_of_its_vehicle_bit_for_bit():
    from road_env.params import VehicleParams

    base = VehicleParams.typical_passenger_car()
    rand = HalfCarEnv(params=base, params_distribution="default", road_class="C",
                      sensor_noise=1.0, episode_seconds=1.0)
    obs_r, info = rand.reset(seed=3)
    drawn = VehicleParams(**info["params"])
    assert drawn != base and drawn.l_1 == base.l_1
    fixed = HalfCarEnv(params=drawn, road_class="C", sensor_noise=1.0, episode_seconds=1.0)
    obs_f, info_f = fixed.reset(seed=3)
    assert "params" not in info_f
    np.testing.assert_array_equal(obs_r, obs_f)
    actions = np.random.default_rng(0).uniform(-1, 1, (150, 2))
    for t, a in enumerate(actions):
        o_r, r_r, te_r, tr_r, _ = rand.step(a)
        o_f, r_f, te_f, tr_f, _ = fixed.step(a)
        np.testing.assert_array_equal(o_r, o_f, err_msg=f"step {t}")
        assert r_r == r_f and te_r == te_f and tr_r == tr_f
        if tr_r:  # the next episode continues the drive, and its vehicle
            _, info = rand.reset()
            fixed.reset()
            assert "params" in info and VehicleParams(**info["params"]) == drawn


def test_each_new_drive_draws_its_vehicle_within_the_ranges():
    from road_env.params import ParamsDistribution, VehicleParams

    base = VehicleParams()
    dist = ParamsDistribution({"m_b": (1000.0, 1200.0), "b_b1": (50.0, 80.0)}, relative=False)
    env = HalfCarEnv(params_distribution=dist)
    draws = [env.reset(seed=s)[1]["params"] for s in range(8)]
    m_b = np.array([d["m_b"] for d in draws])
    assert np.all((m_b >= 1000.0) & (m_b <= 1200.0)) and np.unique(m_b).size == 8
    assert all(d["m_w1"] == base.m_w1 and d["k_b2"] == base.k_b2 for d in draws)
    assert env.reset(seed=2)[1]["params"] == draws[2]  # the seed decides the vehicle
    # The estimator is built with the configured vehicle and never sees the draws.
    from road_env.estimator import resolve_estimator

    given = []

    def factory(**kwargs):
        given.append(kwargs["params"])
        return resolve_estimator(DEFAULT_ESTIMATOR)(**kwargs)

    estimated = HalfCarEnv(observation="estimated", estimator=factory,
                           params_distribution=dist)
    estimated.reset(seed=0)
    assert given == [base]


@pytest.mark.parametrize(("ranges", "relative", "match"), [
    ({"mass": (0.9, 1.1)}, True, r"unknown or fixed parameter 'mass'; allowed: \['m_d'"),
    ({"l_1": (0.9, 1.1)}, True, "unknown or fixed parameter 'l_1'"),
    ({"m_b": (-0.2, 1.1)}, True, r"m_b allows a non-physical value: low factor must be > 0"),
    ({"m_b": (0.0, 900.0)}, False, r"m_b allows a non-physical value: low value \(kg\)"),
    ({"b_s": (-5.0, 5.0)}, False, r"b_s allows a non-physical value: low value \(N s/m\) "
                                  r"must be >= 0, got \(-5.0, 5.0\)"),
    ({"k_w1": (1.2, 0.9)}, True, r"k_w1 must have low <= high, got \(1.2, 0.9\)"),
    ({"k_w1": (1.0, float("inf"))}, True, "k_w1 must be finite"),
])
def test_bad_params_distribution_names_the_field(ranges, relative, match):
    from road_env.params import ParamsDistribution

    with pytest.raises(ValueError, match=match):
        ParamsDistribution(ranges, relative=relative)


def test_threaded_batch_kernel_matches_single_envs():
    from road_env.core import PARALLEL_MIN_ENVS

    # Large enough to be stepped in chunks by several threads, and not a multiple of the
    # SIMD block: chunks and blocks end with partly filled lanes.
    n = PARALLEL_MIN_ENVS + 5
    kwargs = {"observation": "oracle", "road_class": "C"}
    venv = HalfCarVectorEnv(num_envs=n, **kwargs)
    vobs, _ = venv.reset(seed=5)
    picks = (0, n // 3, n // 2, n - 1)
    singles = {i: HalfCarEnv(**kwargs) for i in picks}
    for i, env in singles.items():
        env.reset(seed=5 + i)
    actions = np.random.default_rng(0).uniform(-1, 1, (40, n, 2))
    for t in range(40):
        vobs, vr, *_ = venv.step(actions[t])
        for i, env in singles.items():
            o, r, *_ = env.step(actions[t, i])
            np.testing.assert_array_equal(vobs[i], o)
            assert vr[i] == r


def test_a_threaded_batch_warms_its_estimator_up_as_single_envs_do():
    """The estimated preview with the registered warm-up, sensor noise and speed noise, in a
    batch large enough for the step and the default estimator to run on threads: sub-env i
    equals a single env seeded seed + i, from the first observation on."""
    from estimators.online import _THREADED_BATCH

    n = _THREADED_BATCH + 5
    kwargs = {"observation": "estimated", "road_class": "C", "warmup_seconds": 10.0,
              "sensor_noise": 1.0, "speed_noise": 0.005, "speed_bias_range": 0.02}
    venv = HalfCarVectorEnv(num_envs=n, **kwargs)
    vobs, _ = venv.reset(seed=5)
    picks = (0, n // 2, n - 1)
    singles = {i: HalfCarEnv(**kwargs) for i in picks}
    for i, env in singles.items():
        np.testing.assert_array_equal(vobs[i], env.reset(seed=5 + i)[0])
    assert vobs[picks[0], N_BLIND:].any()  # the warmed-up estimator gives a preview
    actions = np.random.default_rng(0).uniform(-1, 1, (20, n, 2))
    for t in range(20):
        vobs, vr, *_ = venv.step(actions[t])
        for i, env in singles.items():
            o, r, *_ = env.step(actions[t, i])
            np.testing.assert_array_equal(vobs[i], o, err_msg=f"env {i} step {t}")
            assert vr[i] == r


def test_docstring_example_runs():
    import doctest

    import road_env.half_car_env as module

    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS)
    assert result.attempted >= 3 and result.failed == 0


def test_episode_seconds_alone_sets_the_episode_length():
    env = gym.make(ENV_ID, observation="blind", episode_seconds=0.6, warmup_seconds=0.0)
    env.reset(seed=0)
    for t in range(1, 61):
        _, _, terminated, truncated, _ = env.step(np.zeros(2, np.float32))
        assert not terminated
        assert truncated == (t == 60), t


def test_episodes_of_a_continuing_drive_are_windows_of_one_long_drive():
    # Two 0.5 s episodes of one drive give, step for step, the first second of a 1 s
    # episode on the same seed; the reset between them returns the drive's current instant.
    kwargs = {"observation": "oracle", "road_class": "C", "warmup_seconds": 0.3}
    short = HalfCarEnv(episode_seconds=0.5, **kwargs)
    long = HalfCarEnv(episode_seconds=1.0, **kwargs)
    actions = np.random.default_rng(3).uniform(-1, 1, (100, 2))
    o_s, _ = short.reset(seed=7)
    o_l, _ = long.reset(seed=7)
    np.testing.assert_array_equal(o_s, o_l)
    for t in range(100):
        if t == 50:
            o_reset, info = short.reset()
            np.testing.assert_array_equal(o_reset, o_s)
            assert short.unwrapped.core.steps[0] == 0
        o_s, r_s, _, tr_s, _ = short.step(actions[t])
        o_l, r_l, _, tr_l, _ = long.step(actions[t])
        np.testing.assert_array_equal(o_s, o_l, err_msg=f"step {t}")
        assert r_s == r_l
        assert tr_s == (t in (49, 99)) and tr_l == (t == 99)


def test_seed_options_and_termination_start_a_new_drive():
    env = HalfCarEnv(observation="blind", road_class="C", episode_seconds=0.2)
    first, _ = env.reset(seed=1)
    for _ in range(20):
        env.step(np.zeros(2))
    again, _ = env.reset(seed=1)  # a seed starts the drive anew
    np.testing.assert_array_equal(first, again)
    for _ in range(20):
        env.step(np.zeros(2))
    other, info = env.reset(options={"speed": 10.0})
    assert info["speed"] == 10.0 and env.core.k[0] == 0
    stop = HalfCarEnv(observation="blind", road_class="E", bump_stop=0.01, episode_seconds=5.0)
    stop.reset(seed=0)
    terminated = False
    while not terminated:
        _, _, terminated, truncated, _ = stop.step(np.ones(2))
        assert not truncated
    stop.reset()
    assert stop.core.k[0] == 0 and stop.core.steps[0] == 0  # a fresh drive


def test_the_road_window_follows_the_one_shot_profile_across_refills():
    from road_env.core import ROAD_CHUNK_SECONDS

    env = HalfCarEnv(observation="blind", road_class="B", speed=23.0, warmup_seconds=0.0,
                     episode_seconds=2 * ROAD_CHUNK_SECONDS + 1.0)
    _, info = env.reset(seed=11)
    cfg = env.config
    nsub = cfg.substeps
    n = env.core.n_steps
    front = iso8608_profile("B", 23.0, (n * nsub + 1) * cfg.sim_dt, cfg.sim_dt,
                            seed=np.random.default_rng(11))
    rear = rear_wheel_profile(front, 23.0, cfg.sim_dt, cfg.params.wheelbase)
    road = [info["road"]]
    for _ in range(n):
        road.append(env.step(np.zeros(2))[4]["road"])
    road = np.array(road)
    np.testing.assert_allclose(road[:, 0], front[::nsub], rtol=0, atol=1e-15)
    np.testing.assert_allclose(road[:, 1], rear[::nsub], rtol=0, atol=1e-15)


def test_env_signature_and_docstring_follow_the_config():
    import dataclasses
    import inspect

    from road_env.config import HalfCarConfig

    sig = inspect.signature(HalfCarEnv.__init__).parameters
    fields = {f.name: f for f in dataclasses.fields(HalfCarConfig)}
    assert [n for n in sig if n not in ("self", "render_mode")] == list(fields)
    built = HalfCarEnv().config
    for name, field in fields.items():
        default = sig[name].default
        if default is None and field.default is dataclasses.MISSING:  # a default instance
            continue
        assert default == getattr(built, name) == field.default, name
        assert f"| {name} | {default!r} |" in HalfCarEnv.__doc__, name


def test_close_shuts_the_thread_pool_and_repeated_make_close_leaks_no_threads():
    import threading

    from road_env.core import PARALLEL_MIN_ENVS

    def cycle():
        venv = gym.make_vec(ENV_ID, num_envs=PARALLEL_MIN_ENVS, observation="blind",
                            warmup_seconds=0.0, vectorization_mode="vector_entry_point")
        venv.reset(seed=0)
        venv.step(np.zeros((PARALLEL_MIN_ENVS, 2), np.float32))
        assert venv.unwrapped.core._executor is not None
        venv.close()
        assert venv.unwrapped.core._executor is None

    cycle()
    before = threading.active_count()
    for _ in range(5):
        cycle()
    assert threading.active_count() == before
    env = gym.make(ENV_ID, observation="blind")
    env.reset(seed=0)
    env.close()


def test_the_observed_speed_is_a_measurement_with_bias_and_noise():
    from road_env.observation import SPEED_ENTRY, SPEED_SCALE

    env = HalfCarEnv(observation="blind", speed=20.0, speed_bias_range=0.02)
    obs, _ = env.reset(seed=0, options={"speed_bias": -0.03})
    assert obs[SPEED_ENTRY] * SPEED_SCALE == pytest.approx(20.0 * 0.97, rel=1e-6)
    drawn = [env.reset(seed=s)[0][SPEED_ENTRY] * SPEED_SCALE / 20.0 - 1.0 for s in range(20)]
    assert max(abs(b) for b in drawn) <= 0.02 and np.std(drawn) > 0.005
    noisy = HalfCarEnv(observation="blind", speed=20.0, speed_noise=0.01)
    noisy.reset(seed=0)
    seen = [noisy.step(np.zeros(2))[0][SPEED_ENTRY] * SPEED_SCALE for _ in range(200)]
    assert np.std(seen) == pytest.approx(0.2, rel=0.25)
    # The road and the physics do not depend on the speed measurement.
    plain = HalfCarEnv(observation="blind", speed=20.0)
    plain.reset(seed=0)
    noisy.reset(seed=0)
    for _ in range(50):
        a = plain.step(np.ones(2))
        b = noisy.step(np.ones(2))
        assert a[1] == b[1]
        np.testing.assert_array_equal(a[0][:SPEED_ENTRY], b[0][:SPEED_ENTRY])


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"speed_bias_range": -0.01}, "speed_bias_range"),
    ({"speed_bias_range": 0.5}, "speed_bias_range"),
    ({"speed_noise": float("nan")}, "speed_noise"),
    ({"estimator": "no_such_estimator", "observation": "estimated"}, "available"),
])
def test_bad_speed_and_estimator_settings_are_errors_that_name_them(kwargs, match):
    with pytest.raises(ValueError, match=match):
        HalfCarEnv(**kwargs)


def test_bad_speed_bias_option_and_estimator_object():
    env = HalfCarEnv(observation="blind")
    with pytest.raises(ValueError, match="speed_bias"):
        env.reset(seed=0, options={"speed_bias": 0.7})

    class NoUpdate:
        ready = np.zeros(1, bool)

        def __init__(self, **kwargs):
            pass

        def reset(self, indices):
            pass

    with pytest.raises(TypeError, match=r"missing \['update'\]"):
        HalfCarEnv(observation="estimated", estimator=NoUpdate)


def test_the_docs_arguments_table_is_the_generated_one():
    from pathlib import Path

    from road_env.config import arguments_table

    docs = Path(__file__).resolve().parents[2] / "docs" / "environment.md"
    assert arguments_table() in docs.read_text()


def test_planned_drives_match_single_envs_reset_with_those_options():
    """plan_drives: sub-env i's next drive has its own options, as HalfCarEnv.reset(options)
    would give; a marked last episode ends the drive; bad plans change nothing."""
    kw = {"observation": "blind", "episode_seconds": 0.1, "warmup_seconds": 0.0}
    venv = HalfCarVectorEnv(num_envs=2, **kw)
    plans = [{"road_class": "D", "speed": 12.0}, {"road_class": "B", "speed": 27.0}]
    venv.plan_drives([0, 1], plans)
    obs, _ = venv.reset(seed=4)
    assert venv.drive_started.all()
    singles = [HalfCarEnv(**kw) for _ in range(2)]
    for i, env in enumerate(singles):
        np.testing.assert_array_equal(obs[i], env.reset(seed=4 + i, options=plans[i])[0])
    later = {"road_class": "E", "speed": 15.0}
    venv.plan_drives([1], [later], last_episode=True)
    for _ in range(11):  # an episode, then the autoreset step: sub-env 1 begins a new drive
        obs, *_ = venv.step(np.zeros((2, 2)))
    assert venv.drive_started.tolist() == [False, True]
    assert venv.drive_settings[1]["road_class"] == "E" and venv.drive_settings[0]["speed"] == 12
    with pytest.raises(ValueError, match="road_class"):
        venv.plan_drives([0], [{"road_class": "Z"}])
    with pytest.raises(ValueError, match="indices must be"):
        venv.plan_drives([5], [{}])
    assert venv._planned == [None, None]
    venv.close()


@pytest.mark.parametrize("observation", ["blind", "oracle", "estimated"])
def test_the_warm_up_drive_is_the_zero_action_steps_it_replaces(observation):
    """A new drive's 10 s warm-up (the compiled kernel in pieces, its measurement noise
    drawn and skipped, or added and recorded for the estimator) leaves the car, the road and
    the noise stream where 1000 zero-action steps of a drive without warm-up do: the first
    observations are equal to the bit (with an estimator, their part from the sensors: the
    stepped drive's estimator has seen one sample more, the drive's start)."""
    kw = {"observation": observation, "sensor_noise": 1.0, "speed_bias_range": 0.02,
          "speed_noise": 0.005, "episode_seconds": 20.0}
    warmed = HalfCarEnv(warmup_seconds=10.0, **kw)
    stepped = HalfCarEnv(warmup_seconds=0.0, **kw)
    obs_w, _ = warmed.reset(seed=4)
    stepped.reset(seed=4)
    for _ in range(1000):
        obs_s, *_ = stepped.step(np.zeros(2))
    part = slice(0, N_BLIND) if observation == "estimated" else slice(None)
    np.testing.assert_array_equal(obs_w[part], obs_s[part])
    np.testing.assert_array_equal(warmed.step(np.full(2, 0.3))[0][part],
                                  stepped.step(np.full(2, 0.3))[0][part])


class _RecordingEstimator:
    """A road estimator that keeps every sample it is fed and estimates nothing; with
    ``sequence``, it also takes the warm-up's samples through ``update_sequence``."""

    def __init__(self, *, n_envs, sim_dt, control_dt, params, preview_steps, sequence):
        self.ready = np.zeros(n_envs, dtype=bool)
        self.preview_steps = preview_steps
        self.samples: list[tuple[np.ndarray, ...]] = []
        if sequence:
            self.update_sequence = self._update_sequence

    def reset(self, indices):
        pass

    def update(self, indices, sensors, force, speed):
        self.samples.append(tuple(np.array(a, dtype=float) for a in (sensors, force, speed)))
        return np.zeros((len(indices), self.preview_steps + 3))

    def _update_sequence(self, indices, sensors, force, speed):
        for t in range(sensors.shape[1]):
            self.update(indices, sensors[:, t], force[:, t], speed[:, t])


def _warm_up_samples(sequence: bool, warmup_seconds: float, steps: int = 0,
                     **kw) -> list[tuple[np.ndarray, ...]]:
    """The samples a recording estimator is fed by a reset (seed 4) and ``steps``
    zero-action steps."""
    made = []

    def factory(**kwargs):
        made.append(_RecordingEstimator(sequence=sequence, **kwargs))
        return made[-1]

    env = HalfCarEnv(observation="estimated", estimator=factory, warmup_seconds=warmup_seconds,
                     speed_bias_range=0.02, episode_seconds=20.0, **kw)
    env.reset(seed=4)
    for _ in range(steps):
        env.step(np.zeros(2))
    return made[0].samples


@pytest.mark.parametrize("sequence", [True, False])
def test_the_estimator_reads_the_warm_up_drive_as_it_would_stepping(sequence):
    """With an estimator, the compiled warm-up feeds it, through ``update_sequence`` or one
    ``update`` per step, the samples that 1000 zero-action steps of a drive without warm-up
    give it (equal to the bit without measurement noise), with each step's measurement
    noise added."""
    fed = _warm_up_samples(sequence, 10.0)
    read = _warm_up_samples(sequence, 0.0, steps=1000)[1:]  # [0]: the drive's start
    assert len(fed) == 1001 and len(read) == 1000  # the warm-up's, then the episode's first
    for t, (a, b) in enumerate(zip(fed[:1000], read, strict=True)):
        for x, y in zip(a, b, strict=True):
            np.testing.assert_array_equal(x, y, err_msg=f"warm-up step {t}")
    assert fed[0][0][0, 0] != fed[1][0][0, 0]  # the samples do move
    noisy = _warm_up_samples(sequence, 10.0, sensor_noise=1.0, speed_noise=0.005)
    for c, rms in enumerate(NOMINAL_NOISE):
        err = [n[0][0, c] - f[0][0, c] for n, f in zip(noisy[:1000], fed[:1000], strict=True)]
        assert np.std(err) == pytest.approx(rms, rel=0.1), SENSOR_CHANNELS[c]
    speed_err = [n[2][0] / f[2][0] - 1.0 for n, f in zip(noisy[:1000], fed[:1000], strict=True)]
    assert np.std(speed_err) == pytest.approx(0.005, rel=0.1)
