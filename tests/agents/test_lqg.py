"""LQG: its discrete model against scipy's integrator, its filter's memory, its vehicle."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from agents.baselines import make_controller
from agents.evaluate import Protocol, rollout
from agents.lqg import KALMAN_ACCEL_NOISE, LQG, _discretise, relative_model
from agents.statistics import protocol_mean
from agents.training import ACTUATOR_LAG_25MS, vehicle_settings
from road_env.params import VehicleParams


@pytest.mark.parametrize("tau", [0.0, 0.025])
def test_discretisation_matches_the_integrated_model_with_the_actuator_lag(tau):
    """One control step of (Ad, Bf, Bu, Gd) against solve_ivp of s' = A s + B f + G h',
    f' = (u - f) / tau (f = u when tau = 0), with u and h' held over the step."""
    model = relative_model(VehicleParams.typical_passenger_car())
    dt = 0.01
    ad, bf, bu, gd = _discretise(model, dt, tau)
    rng = np.random.default_rng(3)
    s0 = rng.normal(scale=[0.01] * 5 + [0.1] * 5)
    f0, u, dh = np.array([300.0, -200.0]), np.array([-800.0, 500.0]), np.array([0.002, -0.001])

    def rhs(_, x):
        s, f = x[:10], x[10:]
        force = f if tau > 0 else u
        df = (u - f) / tau if tau > 0 else np.zeros(2)
        return np.concatenate([model.A @ s + model.B @ force + model.G @ (dh / dt), df])

    sol = solve_ivp(rhs, (0.0, dt), np.concatenate([s0, f0]), method="DOP853", rtol=1e-11,
                    atol=1e-14)
    np.testing.assert_allclose(ad @ s0 + bf @ f0 + bu @ u + gd @ dh, sol.y[:10, -1],
                               rtol=1e-7, atol=1e-12)
    if tau == 0.0:
        np.testing.assert_array_equal(bf, 0.0)


@pytest.mark.parametrize("vehicle", ["paper", "passenger_car_25ms"])
def test_the_kalman_filter_forgets_its_start_within_seconds(vehicle):
    """The default process noise on the velocities bounds the filter's slowest error mode;
    with the road velocity as the only process noise it lasts minutes."""
    lqg = LQG(params=vehicle_settings(vehicle)["params"])
    assert lqg.slowest_filter_mode() < 6.0
    assert LQG(params=lqg.params, kalman_accel_noise=0.0).slowest_filter_mode() > 60.0


def test_lqg_does_not_degrade_over_a_long_drive():
    """Seat a_w scored after 10 s and after 160 s of driving (training roads, class C at
    20 m/s, the lagged actuator, the default velocity process noise). Without it the
    filter's drift takes LQG from 0.047 to 0.198 m/s^2 on these roads."""
    settings = vehicle_settings("passenger_car_25ms")
    a_w = []
    for burn in (10.0, 160.0):
        protocol = Protocol(classes=("C",), speeds=(20.0,), events=("none",), episodes=2,
                            episode_seconds=10.0, burn_in_seconds=burn, env_kwargs=settings,
                            roads="training", vehicle="passenger_car_25ms")
        ctrl = make_controller("lqr", vehicle="passenger_car_25ms", w_seat=3.0, w_u=1.0,
                               kalman_accel_noise=KALMAN_ACCEL_NOISE)
        lqg = rollout(ctrl, protocol, keep_traces=False)
        a_w.append(protocol_mean(lqg, "seat_a_w", 1))
    assert a_w[1] < 1.3 * a_w[0]


def test_make_controller_builds_lqg_for_the_vehicle():
    ctrl = make_controller("lqr-preview", vehicle="passenger_car_25ms")
    assert ctrl.actuator_tau == ACTUATOR_LAG_25MS
    assert ctrl.params == VehicleParams.typical_passenger_car()
    assert make_controller("lqr", vehicle="paper").actuator_tau == 0.0
    assert make_controller("skyhook", vehicle="passenger_car_25ms").params == (
        VehicleParams.typical_passenger_car())


@pytest.mark.parametrize("key", ["kalman_accel_noise", "actuator_tau"])
@pytest.mark.parametrize("value", [-0.1, float("nan")])
def test_bad_lqg_settings_are_rejected(key, value):
    with pytest.raises(ValueError, match=key):
        LQG(**{key: value})


@pytest.mark.parametrize("vehicle", ["paper", "typical_passenger_car", "passenger_car_25ms"])
def test_the_gain_search_scores_only_filters_in_their_steady_state(vehicle):
    """Every velocity process noise of the LQR grid forgets the start within a quarter of
    the burn-in the search scores after (agents.tuning's docstring)."""
    from agents.evaluate import EVALUATION_BURN_IN_SECONDS
    from agents.tuning import GRIDS

    settings = vehicle_settings(vehicle)
    for q in GRIDS["lqr"]["kalman_accel_noise"]:
        lqg = LQG(params=settings["params"], actuator_tau=settings["actuator_tau"],
                  kalman_accel_noise=q)
        assert lqg.slowest_filter_mode() <= EVALUATION_BURN_IN_SECONDS / 4
