"""Tests of the online road estimator and of the env's "estimated" observation with it."""

import copy
import pickle
import warnings

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import road_env
from estimators.metrics import band_mac, mac
from estimators.online import OnlineRoadEstimator
from road_env.half_car_env import HalfCarEnv
from road_env.observation import N_BLIND, ROAD_SCALE

P = road_env.VehicleParams()
DT = 0.01
NOISE = 1.0  # the env's nominal sensor noise


def stream(road_class: str, speed: float, policy: str, seconds: float, seed: int,
           start: float = 0.0):
    """Noisy 100 Hz sensors, forces and true road from the env (observation "blind"); the
    car is passive for the first ``start`` seconds, then ``policy`` acts."""
    env = HalfCarEnv(observation="blind", road_class=road_class, speed=speed,
                     episode_seconds=seconds, sensor_noise=NOISE)
    _, info = env.reset(seed=seed)
    core = env.core
    n = round(seconds / DT) + 1
    sens, force, road = np.empty((n, 9)), np.empty((n, 2)), np.empty((n, 2))
    sens[0], force[0], road[0] = core.sensors[0], core.actuator_force[0], info["road"]
    rng = np.random.default_rng(seed)
    vel = np.zeros(2)
    for k in range(1, n):
        if policy == "passive" or k * DT < start:
            action = np.zeros(2)
        elif policy == "random":
            action = rng.uniform(-1.0, 1.0, 2)
        else:  # skyhook-like: force against the leaky-integrated mount acceleration
            vel = vel * np.exp(-2 * np.pi * 0.1 * DT) + core.sensors[0, 4:6] * DT
            action = np.clip(-2.0 * vel, -1.0, 1.0)
        _, _, term, _, info = env.step(action.astype(np.float32))
        assert not term
        sens[k], force[k], road[k] = core.sensors[0], core.actuator_force[0], info["road"]
    return sens, force, road


def make_est(n_envs: int = 1, **kw) -> OnlineRoadEstimator:
    est = OnlineRoadEstimator(n_envs=n_envs, sim_dt=1e-3, control_dt=DT, params=P,
                              preview_steps=10, **kw)
    est.reset(np.arange(n_envs))
    return est


def run(est: OnlineRoadEstimator, sens: np.ndarray, force: np.ndarray,
        speed: float) -> np.ndarray:
    idx = np.array([0])
    v = np.array([speed])
    return np.vstack([est.update(idx, sens[k:k + 1], force[k:k + 1], v)
                      for k in range(len(sens))])


@pytest.fixture(scope="module")
def passive():
    return stream("C", 25.0, "passive", 30.0, seed=3)


@pytest.mark.parametrize(("road_class", "speed", "policy"), [
    ("C", 25.0, "passive"),  # fractional wheelbase delay (10.4 samples), aliased road
    ("B", 15.0, "random"),
    ("D", 30.0, "skyhook"),
])
def test_quality_after_warmup(road_class, speed, policy, passive):
    sens, force, road = (passive if policy == "passive"
                         else stream(road_class, speed, policy, 30.0, seed=5))
    out = run(make_est(), sens, force, speed)
    keep = slice(1501, None)  # the last 15 s
    macs = band_mac(road[keep], out[keep, :2], DT)
    assert np.all(macs > 0.9), macs
    # Preview entry i (i dt <= wheelbase / speed) estimates the rear road at t + i dt.
    i = min(10, int(np.floor(P.wheelbase / speed / DT)))
    assert band_mac(road[1501 + i:, 1], out[1501:-i, 1 + i], DT) > 0.9


def test_nearest_entry_at_a_fractional_delay_uses_the_rear_estimate(passive):
    """At 25 m/s the delay is 10.4 samples: the front samples carry road content from above
    the 50 Hz Nyquist frequency at the wrong phase for a read between samples, which the
    shortest entry (a 10 ms difference) is dominated by. With the rear corner's estimate in
    the reference's high band entry 1 scores above 0.75 (the front history alone: 0.6)."""
    sens, force, road = passive
    k = np.arange(1501, len(road) - 1)  # the last 15 s
    true = road[k + 1, 1] - road[k, 1]
    macs = {}
    for rear_hp in (2.0, 0.0):
        out = run(make_est(rear_hp=rear_hp), sens, force, 25.0)
        macs[rear_hp] = mac(true, out[k, 3] - out[k, 2])
    assert macs[2.0] > 0.75 > macs[0.0] + 0.1, macs


@pytest.mark.parametrize("seed", [1, 5])
def test_preview_survives_a_controller_taking_over_after_passive_driving(seed):
    """A feedback law starts acting after 10 s of passive driving (as after the env's
    warm-up drive): the force gains of both fits are unknown then (no force data yet), and
    the nearest preview entry still follows the road from 2 s after the take-over."""
    speed = 20.0
    sens, force, road = stream("C", speed, "skyhook", 20.0, seed=seed, start=10.0)
    assert np.abs(force[:1000]).max() == 0.0 and np.abs(force[1000:]).std() > 100.0
    est = make_est()
    assert est.coefficients[0, :, 4].tolist() == [0.0, 0.0]
    out = run(est, sens, force, speed)
    keep = slice(1200, len(road) - 1)  # entry 1 at t is the rear road at t + dt
    true = road[1201:, 1] - road[1200:-1, 1]
    assert np.corrcoef(out[keep, 3] - out[keep, 2], true)[0, 1] > 0.95
    # The force coefficients are fitted on the forces: a_4 > 0 (a smooth feedback force is
    # nearly collinear with the deflection and its rate, so a_4 is not 1/k_w alone), and
    # the body gain of each force on its own mount 1/m_b + l^2/J_b.
    assert np.all(est.coefficients[0, :, 4] > 0.0)
    own = [1 / P.m_b + P.l_1 ** 2 / P.J_b, 1 / P.m_b + P.l_2 ** 2 / P.J_b]
    assert np.allclose([est.body_gain[0, 4, 0], est.body_gain[0, 5, 1]], own, rtol=0.05)


def test_ready_flag_and_output_shape(passive):
    sens, force, _ = passive
    est = make_est()
    assert not est.ready[0]
    warm = round(est.options["warmup"] / DT)
    out = run(est, sens[:warm - 1], force[:warm - 1], 25.0)
    assert out.shape == (warm - 1, 13) and np.isfinite(out).all()
    assert not est.ready[0]
    est.update(np.array([0]), sens[warm - 1:warm], force[warm - 1:warm], np.array([25.0]))
    assert est.ready[0]
    est.reset(np.array([0]))
    assert not est.ready[0]


def test_causal_future_samples_do_not_change_the_past(passive):
    sens, force, _ = passive
    sens, force = sens[:1300], force[:1300].copy()
    bad = sens.copy()
    bad[1100:] = np.random.default_rng(0).normal(size=bad[1100:].shape) * 10.0
    force[1100:] = 800.0
    a = run(make_est(), sens, np.zeros_like(force), 25.0)
    b = run(make_est(), bad, force, 25.0)
    np.testing.assert_array_equal(a[:1100], b[:1100])
    assert not np.allclose(a[1100:, :2], b[1100:, :2])


def test_batch_members_are_independent_and_reset_clears_state(passive):
    sens, force, _ = passive
    sens, force = sens[:1200], force[:1200]
    single = run(make_est(), sens, force, 25.0)
    est = make_est(n_envs=3)
    both = np.empty((len(sens), 13))
    for k in range(len(sens)):
        out = est.update(np.array([2, 0, 1]), np.vstack([2.0 * sens[k], sens[k], -sens[k]]),
                         np.vstack([force[k], force[k], force[k]]),
                         np.array([30.0, 25.0, 12.0]))
        both[k] = out[1]
        if k == 600:  # member 2 restarts mid-stream: member 0 must not notice
            est.reset(np.array([2]))
    np.testing.assert_array_equal(both, single)
    # Reset clears: member 1 restarted at 25 m/s replays member 0's stream exactly.
    est.reset(np.array([1]))
    again = np.vstack([est.update(np.array([1]), sens[k:k + 1], force[k:k + 1],
                                  np.array([25.0])) for k in range(len(sens))])
    np.testing.assert_array_equal(again, single)


def test_pickle_and_deepcopy_round_trip(passive):
    sens, force, _ = passive
    est = make_est()
    run(est, sens[:1100], force[:1100], 25.0)
    clones = [pickle.loads(pickle.dumps(est)), copy.deepcopy(est)]
    ref = run(est, sens[1100:1200], force[1100:1200], 25.0)
    for clone in clones:
        np.testing.assert_array_equal(run(clone, sens[1100:1200], force[1100:1200], 25.0), ref)


def test_bad_input():
    est = make_est()
    idx = np.array([0])
    V = np.array([20.0])
    with pytest.raises(ValueError, match="sensors must have shape"):
        est.update(idx, np.zeros((1, 8)), np.zeros((1, 2)), V)
    with pytest.raises(ValueError, match="force must have shape"):
        est.update(idx, np.zeros((1, 9)), np.zeros((1, 3)), V)
    with pytest.raises(ValueError, match="sensors contain NaN"):
        est.update(idx, np.full((1, 9), np.nan), np.zeros((1, 2)), V)
    with pytest.raises(ValueError, match="force contains NaN"):
        est.update(idx, np.zeros((1, 9)), np.array([[np.inf, 0.0]]), V)
    with pytest.raises(ValueError, match="indices"):
        est.update(np.array([3]), np.zeros((1, 9)), np.zeros((1, 2)), V)
    with pytest.raises(ValueError, match="indices must be unique"):
        make_est(n_envs=2).update(np.array([1, 1]), np.zeros((2, 9)), np.zeros((2, 2)),
                                                np.full(2, 20.0))
    with pytest.raises(ValueError, match="never reset"):
        OnlineRoadEstimator(1, 1e-3, DT, P, 10).update(idx, np.zeros((1, 9)), np.zeros((1, 2)), V)
    with pytest.raises(ValueError, match="speed must be finite and >= min_speed"):
        est.update(idx, np.zeros((1, 9)), np.zeros((1, 2)), np.array([0.0]))
    with pytest.raises(ValueError, match="speed must have shape"):
        est.update(idx, np.zeros((1, 9)), np.zeros((1, 2)), np.zeros(2))
    with pytest.raises(ValueError, match="warmup"):
        OnlineRoadEstimator(1, 1e-3, DT, P, 10, warmup=5.0)
    with pytest.raises(ValueError, match="n_envs"):
        OnlineRoadEstimator(0, 1e-3, DT, P, 10)
    with pytest.raises(ValueError, match="band"):
        OnlineRoadEstimator(1, 1e-3, DT, P, 10, band=(0.5, 60.0))


def test_env_estimated_observation_with_the_estimator():
    env = HalfCarEnv(observation="estimated", estimator=OnlineRoadEstimator, road_class="C",
                     speed=20.0, episode_seconds=30.0, sensor_noise=NOISE)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        check_env(env, skip_render_check=True)
    _, info = env.reset(seed=7)
    rng = np.random.default_rng(1)
    est, road, prev = [np.zeros(2)], [info["road"]], []  # reset's info has no estimate
    done = False
    while not done:
        obs, _, term, trunc, info = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
        est.append(info["road_estimate"])
        road.append(info["road"])
        prev.append(obs[N_BLIND:N_BLIND + 10] * ROAD_SCALE)
        done = term or trunc
    assert not term
    est, road = np.array(est), np.array(road)
    warm = round(env.core.estimator.options["warmup"] / DT)
    assert np.all(est[:warm - 1] == 0.0) and np.any(est[warm:] != 0.0)
    assert np.all(band_mac(road[1501:], est[1501:], DT) > 0.9)
    # Row k: preview after step k + 1, entry i: rear road at k + 1 + i minus rear road now.
    prev = np.array(prev)
    i = 10
    n = len(prev)
    true = road[1500 + i:n, 1] - road[1500:n - i, 1]
    assert band_mac(true, prev[1500:n - i, i - 1], DT) > 0.9


def test_iv_admissibility_follows_the_wheel_equation_of_motion():
    """The IV solution is kept only with the signs of m_w/k_w, -k_b/k_w, 1/k_w per corner
    and an a_1 no smaller than least squares' (attenuation bias); else least squares."""
    from estimators.online_kernel import _admissible

    corner = [P.m_w1 / P.k_w1, -P.k_b1 / P.k_w1, -P.b_b1 / P.k_w1, 1.0 / P.k_w1]
    good = np.array(corner + corner)
    ols = good.copy()
    ols[[0, 4]] *= 0.5  # least squares' a_1 shrunk by aliasing
    assert _admissible(good, ols)
    passive_car = good.copy()
    passive_car[[3, 7]] = 0.0  # no force data: a_4 solved as 0
    assert _admissible(passive_car, ols)
    for j, value in [(0, -1e-4), (1, 0.05), (3, -1e-6), (4, 0.4 * good[4]), (5, 0.1)]:
        bad = good.copy()
        bad[j] = value
        assert not _admissible(bad, ols), j


@pytest.mark.parametrize("bias", [-0.03, 0.03])
def test_delay_is_estimated_under_a_speed_bias(bias):
    """With the measured speed 3 % off, the delay still converges to wheelbase / speed
    (the prior alone would be 3 % off), and the estimate tracks the road."""
    speed = 20.0
    sens, force, road = stream("C", speed, "passive", 30.0, seed=2)
    est = make_est()
    out = run(est, sens, force, speed * (1.0 + bias))
    true = P.wheelbase / speed
    prior = P.wheelbase / (speed * (1.0 + bias))
    assert abs(prior / true - 1.0) > 0.025
    assert abs(est.delay[0] / true - 1.0) < 0.005, est.delay[0] / true - 1.0
    assert np.all(band_mac(road[1501:], out[1501:, :2], DT) > 0.95)


@pytest.mark.parametrize("speed", [25.0, 15.0])
def test_delay_is_estimated_under_a_feedback_force(speed):
    """Under a skyhook-like feedback force from the start, the candidate fits' residual
    has a sharp minimum with flat sides: the delay still converges to within 1 % of
    wheelbase / speed (10.4 and 17.3 samples: fractional), with the speed measured 3 % low."""
    sens, force, road = stream("C", speed, "skyhook", 40.0, seed=1)
    assert np.abs(force[500:]).std() > 50.0
    est = make_est()
    run(est, sens, force, 0.97 * speed)
    assert abs(est.delay[0] / (P.wheelbase / speed) - 1.0) < 0.01, est.delay[0]


@pytest.mark.parametrize("delay_spacing", [0.0, 1.0, -0.25, float("nan")])
def test_bad_delay_spacing_is_a_value_error(delay_spacing):
    with pytest.raises(ValueError, match="delay_spacing"):
        make_est(delay_spacing=delay_spacing)


@pytest.mark.parametrize("speed", [-20.0, np.nan, np.inf, 1.0])
def test_bad_speed_is_a_value_error_naming_it(speed):
    est = make_est()
    with pytest.raises(ValueError, match="speed must be finite"):
        est.update(np.array([0]), np.zeros((1, 9)), np.zeros((1, 2)), np.array([speed]))


def test_a_large_batch_updated_on_threads_equals_the_serial_updates(passive):
    from estimators import online

    sens, force, _ = passive
    n, steps = online._THREADED_BATCH + 44, 400
    scale = np.linspace(0.5, 1.5, n)[:, None]
    idx = np.arange(n)
    big, small = make_est(n_envs=n), make_est(n_envs=n)
    speed = np.full(n, 25.0)
    halves = (idx[: n // 2], idx[n // 2:])
    for k in range(steps):
        s, f = scale * sens[k], np.repeat(force[k:k + 1], n, axis=0)
        out = big.update(idx, s, f, speed)
        parts = [small.update(h, s[h], f[h], speed[h]) for h in halves]
        np.testing.assert_array_equal(out, np.vstack(parts), err_msg=f"step {k}")
    bad = scale * sens[steps]
    bad[-1, 0] = np.nan  # a rejected batch changes no member, on any thread
    before = big.road_estimate.copy()
    with pytest.raises(ValueError, match="NaN"):
        big.update(idx, bad, np.repeat(force[steps:steps + 1], n, axis=0), speed)
    np.testing.assert_array_equal(big.road_estimate, before)


@pytest.mark.parametrize("force_data", [-0.1, float("nan"), 1e6])
def test_bad_force_data_is_a_value_error(force_data):
    with pytest.raises(ValueError, match="force_data"):
        make_est(force_data=force_data)


@pytest.mark.parametrize("rear_hp", [-1.0, 50.0, float("nan")])
def test_bad_rear_hp_is_a_value_error(rear_hp):
    with pytest.raises(ValueError, match="rear_hp"):
        make_est(rear_hp=rear_hp)


@pytest.mark.parametrize("n_envs", [3, 300])  # serial, and on threads (300 > the threshold)
def test_a_sequence_update_is_the_updates_one_sample_at_a_time(passive, n_envs):
    """update_sequence of T samples per member leaves each member where T updates leave it:
    the next updates return the same estimates, to the bit."""
    sens, force, _ = passive
    scale = np.linspace(0.5, 1.5, n_envs)[:, None]
    idx = np.arange(n_envs)[::-1].copy()  # any order of the members
    speed = np.linspace(12.0, 30.0, n_envs)[idx]
    stepped, fed = make_est(n_envs=n_envs), make_est(n_envs=n_envs)
    n, tail = 900, 200
    for k in range(n):
        stepped.update(idx, scale[idx] * sens[k], np.repeat(force[k:k + 1], n_envs, axis=0),
                       speed)
    seq = scale[idx][:, None, :] * sens[None, :n]
    fed.update_sequence(idx, seq, np.repeat(force[None, :n], n_envs, axis=0),
                        np.repeat(speed[:, None], n, axis=1))
    np.testing.assert_array_equal(fed.road_estimate, stepped.road_estimate)
    np.testing.assert_array_equal(fed.delay, stepped.delay)
    for k in range(n, n + tail):
        s, f = scale[idx] * sens[k], np.repeat(force[k:k + 1], n_envs, axis=0)
        np.testing.assert_array_equal(fed.update(idx, s, f, speed),
                                      stepped.update(idx, s, f, speed), err_msg=f"step {k}")


@pytest.mark.parametrize("policy", ["passive", "random"])
def test_the_fits_rows_in_batches_give_the_row_by_row_fits(passive, policy):
    """The fits' normal equations take each step's rows in batches (ROW_BUFFER steps at
    most, and before every solve); an estimator whose batches hold one step, each
    accumulated at the end of its step, gives the same estimates, delays and fits to the
    bit, through the body fit's first solves, the delay's moves and the force's entry."""
    from estimators.online_kernel import _N_BODY_ROW

    sens, force, _ = passive if policy == "passive" else stream("B", 27.0, "random", 30.0,
                                                                 seed=4, start=12.0)
    speed = 25.0 if policy == "passive" else 27.0
    batched, row_by_row = make_est(), make_est()
    row_by_row._hbuf = np.zeros((1, 1, _N_BODY_ROW))
    row_by_row._state = row_by_row._make_state()
    idx, v = np.array([0]), np.array([speed])
    for k in range(len(sens)):
        np.testing.assert_array_equal(
            batched.update(idx, sens[k:k + 1], force[k:k + 1], v),
            row_by_row.update(idx, sens[k:k + 1], force[k:k + 1], v), err_msg=f"step {k}")
    assert batched.ready[0]
    np.testing.assert_array_equal(batched.coefficients, row_by_row.coefficients)
    np.testing.assert_array_equal(batched.body_gain, row_by_row.body_gain)
    np.testing.assert_array_equal(batched.delay, row_by_row.delay)


def test_a_bad_sequence_update_is_a_value_error_that_changes_nothing(passive):
    sens, force, _ = passive
    est = make_est(n_envs=2)
    idx = np.arange(2)
    seq = np.repeat(sens[None, :50], 2, axis=0)
    f = np.repeat(force[None, :50], 2, axis=0)
    v = np.full((2, 50), 25.0)
    with pytest.raises(ValueError, match=r"sensors must have shape \(2, T, 9\)"):
        est.update_sequence(idx, seq[..., :8], f, v)
    with pytest.raises(ValueError, match=r"force must have shape \(2, 50, 2\)"):
        est.update_sequence(idx, seq, f[:, :49], v)
    with pytest.raises(ValueError, match=r"speed must have shape \(2, 50\)"):
        est.update_sequence(idx, seq, f, v[0])
    bad = seq.copy()
    bad[1, 49, 3] = np.inf  # the last sample of the last member
    with pytest.raises(ValueError, match="sensors contain NaN"):
        est.update_sequence(idx, bad, f, v)
    slow = v.copy()
    slow[0, 10] = 0.0
    with pytest.raises(ValueError, match=r"speed must be finite.*got speed \[0.0\]"):
        est.update_sequence(idx, seq, f, slow)
    with pytest.raises(ValueError, match="indices must be unique"):
        est.update_sequence(np.array([1, 1]), seq[:, :0], f[:, :0], v[:, :0])
    fresh = make_est(n_envs=2)  # the rejected calls changed nothing
    np.testing.assert_array_equal(est.delay, fresh.delay)  # not even the delay's prior
    est.update_sequence(idx, seq, f, v)
    fresh.update_sequence(idx, seq, f, v)
    np.testing.assert_array_equal(est.road_estimate, fresh.road_estimate)
    np.testing.assert_array_equal(est.delay, fresh.delay)
    est.update_sequence(idx, seq[:, :0], f[:, :0], v[:, :0])  # no samples: nothing to do
    np.testing.assert_array_equal(est.road_estimate, fresh.road_estimate)


@pytest.mark.parametrize("preview_hp", [-0.1, float("nan"), 0.5, 2.0])
def test_bad_preview_hp_is_a_value_error(preview_hp):
    with pytest.raises(ValueError, match="preview_hp"):
        make_est(preview_hp=preview_hp)


def test_the_preview_high_pass_is_a_first_order_filter_of_the_entries(passive):
    """With ``preview_hp`` the entries (differences from the reference) are those without it
    through scipy's first-order high-pass ``a (1 - z^-1) / (1 - a z^-1)``; the reference and
    the rear estimate are unchanged (the filter acts on the outputs only)."""
    from scipy.signal import lfilter

    sens, force, _ = passive
    plain = run(make_est(), sens, force, 25.0)
    filtered = run(make_est(preview_hp=0.3), sens, force, 25.0)
    np.testing.assert_array_equal(filtered[:, 1:3], plain[:, 1:3])
    a = np.exp(-2 * np.pi * 0.3 * DT)
    cols = [0, *range(3, plain.shape[1])]
    want = lfilter([a, -a], [1.0, -a], plain[:, cols] - plain[:, 2:3], axis=0)
    np.testing.assert_allclose(filtered[:, cols] - filtered[:, 2:3], want, rtol=0, atol=1e-12)
    assert np.abs(want - (plain[:, cols] - plain[:, 2:3])).max() > 1e-4  # it does filter



def test_the_preview_high_pass_restarts_at_reset_and_survives_a_pickle(passive):
    """The filter's state is per member: a reset member starts it again from rest, and a
    pickled estimator continues it where it was."""
    sens, force, _ = passive
    idx, v = np.array([0]), np.array([25.0])
    half = len(sens) // 2
    fresh = run(make_est(preview_hp=0.3), sens[:half], force[:half], 25.0)
    est = make_est(preview_hp=0.3)
    run(est, sens[half:], force[half:], 25.0)
    est.reset(idx)
    np.testing.assert_array_equal(run(est, sens[:half], force[:half], 25.0), fresh)
    copy = pickle.loads(pickle.dumps(est))
    tail = [(est.update(idx, sens[k:k + 1], force[k:k + 1], v),
             copy.update(idx, sens[k:k + 1], force[k:k + 1], v)) for k in range(half, half + 50)]
    for a, b in tail:
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("fit_shelf", [(0.0, 0.25), (2.0, 0.0), (2.0, 1.0), (60.0, 0.5),
                                       (float("nan"), 0.5), (2.0, float("inf")), (2.0,)])
def test_bad_fit_shelf_is_a_value_error(fit_shelf):
    with pytest.raises(ValueError, match="fit_shelf"):
        make_est(fit_shelf=fit_shelf)


def test_the_fit_shelf_weights_the_low_band_by_its_gain():
    """The fit's filter with a shelf is the band pass times the analytic first-order low
    shelf ``(s + g w_c) / (s + w_c)``: ``g`` well below the corner, 1 well above it."""
    from scipy.signal import sosfreqz

    from estimators.online import _fit_sections

    f = np.array([0.6, 1.0, 2.0, 5.0, 10.0, 18.0])
    band = _fit_sections((0.5, 20.0), None, DT)
    for corner, gain in ((2.0, 0.25), (3.0, 0.1)):
        shelved = _fit_sections((0.5, 20.0), (corner, gain), DT)
        assert shelved.shape[0] == band.shape[0] + 1
        ratio = (sosfreqz(shelved, worN=f, fs=1 / DT)[1]
                 / sosfreqz(band, worN=f, fs=1 / DT)[1])
        s = 2j * np.pi * f
        wc = 2 * np.pi * corner
        np.testing.assert_allclose(ratio, (s + gain * wc) / (s + wc), rtol=0.02)
    est = make_est(fit_shelf=(2, 0.25))
    assert est.options["fit_shelf"] == (2.0, 0.25)
    assert make_est().options["fit_shelf"] is None


def test_the_fit_shelf_changes_the_fit_only(passive):
    """The shelf filters the rows of the delay and candidate-lag fits, not the estimate's
    channels: before the first delay move (6 s: body_start + settle + delay_track) the
    outputs are the same; after the first delay fit (10 s) the estimates differ."""
    sens, force, _ = passive
    plain = run(make_est(), sens, force, 25.0)
    shelved = run(make_est(fit_shelf=(2.0, 0.25)), sens, force, 25.0)
    first_move, first_fit = round(6.0 / DT), round(10.0 / DT)
    np.testing.assert_array_equal(shelved[:first_move - 1], plain[:first_move - 1])
    assert np.abs(shelved[first_move - 1] - plain[first_move - 1]).max() > 0.0
    assert np.abs(shelved[first_fit + 100:, :2] - plain[first_fit + 100:, :2]).max() > 1e-5
