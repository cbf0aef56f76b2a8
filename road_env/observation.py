"""The observation of the half-car environments: its layout, scales, sensor noise and the
compiled code that writes it.

Every entry is a physical value divided by a fixed scale (of order one), clipped to
``+-OBS_BOUND``. :func:`observation_layout` is the one definition of the entries (the
environment's docstring table and the controllers read it).

Sensor noise at ``sensor_noise = 1``: white Gaussian noise added to each sample, with the
RMS per channel of :data:`NOMINAL_NOISE` (SENSOR_CHANNELS order), of the order of the sensor
classes a production active suspension carries. The measured speed is the true speed times
``(1 + b) (1 + speed_noise n)``, with ``b`` drawn per drive uniformly within
``+-speed_bias_range`` and ``n`` standard normal per control step. The registered id uses
``sensor_noise = 1``, ``speed_bias_range = 0.02`` and ``speed_noise = 0.005``
(:data:`road_env.config.REGISTERED_MEASUREMENT`):

| channel                | noise        | of the order of                                     |
|------------------------|--------------|-----------------------------------------------------|
| deflections            | 0.1 mm RMS   | a ride-height sensor, 12 bits over 0.4 m            |
| deflection rates       | 1 mm/s RMS   | that sensor differentiated and low-passed           |
| accelerations          | 0.05 m/s^2   | MEMS, 0.7 mg/sqrt(Hz) over 50 Hz (100 Hz data)      |
| speed, bias per drive  | +-2 %        | wheel-speed odometry: the rolling radius changes    |
|                        |              | by ~2 % between a new and a worn tread (8 mm to     |
|                        |              | 1.6 mm on a ~0.31 m radius), and with pressure/load |
| speed, noise per step  | 0.5 % RMS    | a wheel speed from tone-wheel edge times over one   |
|                        |              | 10 ms step (tooth-pitch error, wheel-speed ripple)  |

The speed rows are an ASSUMPTION of the order of magnitude, not a sensor's data sheet.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from road_env.dynamics import model_constants
from road_env.layout import (
    STATE_A,
    STATE_C,
    STATE_CMD,
    STATE_U,
    STATE_V,
    STATE_X,
    read_step_settings,
)
from road_env.simulation import SENSOR_CHANNELS, sensor_values

__all__ = [
    "OBSERVATION_MODES",
    "MODE_BLIND",
    "MODE_ORACLE",
    "MODE_ESTIMATED",
    "MODE_ORACLE_REAR",
    "PREVIEW_MODES",
    "OBS_BOUND",
    "DEFLECTION_SCALE",
    "RATE_SCALE",
    "BODY_ACC_SCALE",
    "WHEEL_ACC_SCALE",
    "ROAD_SCALE",
    "SPEED_SCALE",
    "SENSOR_SCALES",
    "NOMINAL_NOISE",
    "N_SENSORS",
    "N_BLIND",
    "FORCE_ENTRY",
    "SPEED_ENTRY",
    "N_COMMANDED",
    "observation_layout",
]

OBSERVATION_MODES = ("blind", "oracle", "estimated", "oracle_rear")
"""``"blind"``: what the car measures; ``"oracle"``: plus the true road preview of both
wheels; ``"estimated"``: plus the preview that the road estimator (``estimator=``) makes from
the car's own measurements; ``"oracle_rear"``: the estimated mode's entries from the true
road (what a perfect estimator would give: the rear preview and the front road now)."""
MODE_BLIND, MODE_ORACLE, MODE_ESTIMATED, MODE_ORACLE_REAR = (
    OBSERVATION_MODES.index(m) for m in ("blind", "oracle", "estimated", "oracle_rear"))
PREVIEW_MODES = ("oracle", "estimated", "oracle_rear")
"""The modes with a road preview."""

OBS_BOUND = 50.0
DEFLECTION_SCALE = 0.05  # [m]
RATE_SCALE = 0.5  # [m/s]
BODY_ACC_SCALE = 5.0  # [m/s^2], body mounts and seat
WHEEL_ACC_SCALE = 50.0  # [m/s^2]
ROAD_SCALE = 0.02  # [m]
SPEED_SCALE = 30.0  # [m/s]

N_SENSORS = len(SENSOR_CHANNELS)
SENSOR_SCALES = np.array(
    [DEFLECTION_SCALE] * 2 + [RATE_SCALE] * 2 + [BODY_ACC_SCALE] * 3 + [WHEEL_ACC_SCALE] * 2)
"""Scale of each sensor channel (SENSOR_CHANNELS order)."""
NOMINAL_NOISE = np.array([1e-4, 1e-4, 1e-3, 1e-3, 0.05, 0.05, 0.05, 0.05, 0.05])
"""Sensor noise RMS at ``sensor_noise = 1`` (SENSOR_CHANNELS order, physical units)."""
FORCE_ENTRY = N_SENSORS  # the two actuator forces over max_force (semi-active: coefficients)
SPEED_ENTRY = N_SENSORS + 2  # the measured speed
N_BLIND = N_SENSORS + 3
N_COMMANDED = 2  # semi-active: the commanded damper coefficients close the observation


def observation_layout(observation: str, preview_steps: int,
                       actuation: str = "active") -> list[tuple[str, str, float]]:
    """``[(name, unit, scale), ...]`` for each observation index (value = physical / scale;
    the forces' scale is ``max_force``, the semi-active damper coefficients' ``damper_max``,
    shown as NaN)."""
    if actuation == "semi_active":
        actuators = [("damper_coefficient_front", "N s/m", float("nan")),
                     ("damper_coefficient_rear", "N s/m", float("nan"))]
    else:
        actuators = [("actuator_force_front", "N", float("nan")),
                     ("actuator_force_rear", "N", float("nan"))]
    names = [
        ("suspension_deflection_front", "m", DEFLECTION_SCALE),
        ("suspension_deflection_rear", "m", DEFLECTION_SCALE),
        ("suspension_rate_front", "m/s", RATE_SCALE),
        ("suspension_rate_rear", "m/s", RATE_SCALE),
        ("body_acceleration_front", "m/s^2", BODY_ACC_SCALE),
        ("body_acceleration_rear", "m/s^2", BODY_ACC_SCALE),
        ("seat_acceleration", "m/s^2", BODY_ACC_SCALE),
        ("wheel_acceleration_front", "m/s^2", WHEEL_ACC_SCALE),
        ("wheel_acceleration_rear", "m/s^2", WHEEL_ACC_SCALE),
        *actuators,
        ("speed", "m/s", SPEED_SCALE),
    ]
    if observation in PREVIEW_MODES:
        names += [(f"rear_preview_{i}", "m", ROAD_SCALE) for i in range(1, preview_steps + 1)]
        names += [(f"rear_preview_valid_{i}", "1", 1.0) for i in range(1, preview_steps + 1)]
        names += [("front_road_now_minus_rear_road_now", "m", ROAD_SCALE)]
    if observation == "oracle":
        names += [(f"front_preview_{i}", "m", ROAD_SCALE) for i in range(1, preview_steps + 1)]
    if actuation == "semi_active":
        names += [("damper_coefficient_commanded_front", "N s/m", float("nan")),
                  ("damper_coefficient_commanded_rear", "N s/m", float("nan"))]
    return names


@njit(cache=True, nogil=True)
def observe_rows(rows, state, road, k, speed, n_valid, c, inv_scales, cfg, sensors, obs,
                 road_now):
    """Sensors (physical) and scaled observation of the members ``rows`` from their state
    and road (the estimated preview is written by :func:`write_estimate`), and the true road
    under their wheels now into ``road_now`` (front, rear). ``c`` is the vehicle's
    :class:`road_env.dynamics.ModelConstants`, ``cfg`` the step kernel's
    :class:`road_env.layout.StepSettings`. The loop over the members is here, not in the
    callers: a call per member would cost reference counting on every array argument."""
    for i in rows:
        road_now[i, 0] = road[i, k[i], 0]
        road_now[i, 1] = road[i, k[i], 1]
        # The state's entries are read by index (a view of the row would cost reference
        # counting in this per-member function).
        x, v, a = STATE_X, STATE_V, STATE_A
        vals = sensor_values(state[i, x + 1], state[i, x + 2], state[i, x + 3], state[i, x + 4],
                             state[i, v + 1], state[i, v + 2], state[i, v + 3], state[i, v + 4],
                             state[i, a], state[i, a + 1], state[i, a + 2], state[i, a + 3],
                             state[i, a + 4], c.l_1, c.l_2)
        for ch in range(N_SENSORS):
            sensors[i, ch] = vals[ch]
            obs[i, ch] = vals[ch] * inv_scales[ch]
        if cfg.semi:  # the damper coefficients acting now, then the commanded ones (the last
            inv_c = 1.0 / cfg.damper_max  # two entries), over damper_max
            obs[i, FORCE_ENTRY] = state[i, STATE_C] * inv_c
            obs[i, FORCE_ENTRY + 1] = state[i, STATE_C + 1] * inv_c
            last = obs.shape[1] - N_COMMANDED
            obs[i, last] = state[i, STATE_CMD] * inv_c
            obs[i, last + 1] = state[i, STATE_CMD + 1] * inv_c
        else:
            inv_f = 1.0 / cfg.max_force
            obs[i, FORCE_ENTRY] = state[i, STATE_U] * inv_f
            obs[i, FORCE_ENTRY + 1] = state[i, STATE_U + 1] * inv_f
        obs[i, SPEED_ENTRY] = speed[i] * (1.0 / SPEED_SCALE)
        mode = cfg.mode
        if mode != MODE_BLIND:
            nsub = cfg.nsub
            npv = cfg.preview_steps
            oracle = mode == MODE_ORACLE  # the front preview too
            truth = oracle or mode == MODE_ORACLE_REAR  # the estimated mode's entries, true
            rear_now = road[i, k[i], 1]  # preview and front entry are relative to it
            for m in range(npv):
                valid = m + 1 <= n_valid[i]
                j = k[i] + (m + 1) * nsub
                obs[i, N_BLIND + m] = (road[i, j, 1] - rear_now) * (1.0 / ROAD_SCALE) if (
                    truth and valid) else 0.0
                obs[i, N_BLIND + npv + m] = 1.0 if valid else 0.0
                if oracle:
                    obs[i, N_BLIND + 2 * npv + 1 + m] = (road[i, j, 0] - rear_now) * (
                        1.0 / ROAD_SCALE)
            obs[i, N_BLIND + 2 * npv] = (road[i, k[i], 0] - rear_now) * (
                1.0 / ROAD_SCALE) if truth else 0.0
        for ch in range(obs.shape[1]):
            if obs[i, ch] > OBS_BOUND:
                obs[i, ch] = OBS_BOUND
            elif obs[i, ch] < -OBS_BOUND:
                obs[i, ch] = -OBS_BOUND


@njit(cache=True)
def observe_members(idx, state, road, k, speed, n_valid, p, inv_scales, settings, sensors,
                    obs, road_now):
    """:func:`observe_rows` of the members idx (``p`` the vehicle's record
    ``VehicleParams.as_record()``, ``settings`` the ``record`` of the step settings)."""
    observe_rows(idx, state, road, k, speed, n_valid, model_constants(p), inv_scales,
                 read_step_settings(settings), sensors, obs, road_now)


@njit(cache=True, nogil=True)
def add_measurement_noise(idx, block, pos, rms, inv_scales, sensors, obs, speed_noise,
                          speed_biased, speed_measured):
    """Measurement noise of the members idx from their blocks of standard normals
    (``block`` (n, steps, width), ``pos`` (n,) each member's next row): the sensor noise
    (``rms`` > 0: the first N_SENSORS columns), then the speed noise (``speed_noise`` > 0:
    the last column, ``speed_measured = speed_biased (1 + speed_noise z)``). Rescales the
    observation; returns how many of the members have used their block up (they need a new
    one)."""
    noisy = False
    for c in range(N_SENSORS):  # not rms.max(): an array method costs reference counting
        noisy = noisy or rms[c] > 0.0
    spent = 0
    for i in idx:
        k = pos[i]
        if noisy:
            for c in range(N_SENSORS):
                sensors[i, c] += block[i, k, c] * rms[c]
                obs[i, c] = min(OBS_BOUND, max(-OBS_BOUND, sensors[i, c] * inv_scales[c]))
        if speed_noise > 0.0:
            speed_measured[i] = speed_biased[i] * (
                1.0 + speed_noise * block[i, k, block.shape[2] - 1])
            obs[i, SPEED_ENTRY] = min(OBS_BOUND, max(-OBS_BOUND,
                                                     speed_measured[i] * (1.0 / SPEED_SCALE)))
        pos[i] = k + 1
        if k + 1 >= block.shape[1]:
            spent += 1
    return spent


@njit(cache=True)
def write_estimate(idx, est, ready, n_valid, npv, obs, road_estimate):
    """Write the estimator's output into the estimated preview (validity rule of
    :class:`road_env.estimator.RoadEstimator`); returns False, writing nothing, if a value
    is not finite."""
    for r in range(idx.shape[0]):
        for c in range(est.shape[1]):
            if not np.isfinite(est[r, c]):
                return False
    inv = 1.0 / ROAD_SCALE
    for r in range(idx.shape[0]):
        i = idx[r]
        ok = ready[i]
        road_estimate[i, 0] = est[r, 0] if ok else 0.0
        road_estimate[i, 1] = est[r, 1] if ok else 0.0
        rear_now = est[r, 2]
        for m in range(npv):
            valid = ok and m + 1 <= n_valid[i]
            v = (est[r, 3 + m] - rear_now) * inv if valid else 0.0
            obs[i, N_BLIND + m] = min(OBS_BOUND, max(-OBS_BOUND, v))
            obs[i, N_BLIND + npv + m] = 1.0 if valid else 0.0
        v = (est[r, 0] - rear_now) * inv if ok else 0.0
        obs[i, N_BLIND + 2 * npv] = min(OBS_BOUND, max(-OBS_BOUND, v))
    return True
