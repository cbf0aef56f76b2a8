"""LQG, and LQG with the rear-wheel road preview: the model-based classical controllers.

The linear model (:func:`relative_model`) is the tangent model of
:func:`road_env.dynamics.linear_state_space` in relative coordinates
``q = [z_d - z_s, dl_1, dl_2, z_w1 - h_1, z_w2 - h_2]`` with absolute velocities ``X'``,
driven by the road *velocity* ``h'``: the road no longer appears as a state (its absolute
level is neither controllable nor relevant), and for the ISO 8608 white-noise road
(``G_d(n) ~ n^-2``) the road velocity is white, which is what a Kalman filter assumes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from agents.controller import FORCE_COLUMNS, Controller
from road_env.config import resolve_observation
from road_env.dynamics import linear_state_space
from road_env.observation import (
    N_BLIND,
    NOMINAL_NOISE,
    PREVIEW_MODES,
    ROAD_SCALE,
)
from road_env.params import GRAVITY, VehicleParams
from road_env.road import N0, ROAD_CLASSES

__all__ = ["LQG", "LQGPreview", "LinearModel", "relative_model", "KALMAN_ACCEL_NOISE"]

KALMAN_ACCEL_NOISE = 0.01
"""White-acceleration intensity on the Kalman filter's velocity rows (m s^-1.5), default.

The sensors barely see the car's common vertical velocity: with the road velocity as the
only process noise, the filter's slowest error modes take 27 s and 122 s to decay, and its
estimate drifts over a drive. This intensity (model error on the accelerations) makes the
filter forget its past, its slowest error mode 4.3-4.4 s on the benchmark cars
(``docs/evaluation.md``, LQG over a long drive)."""


@dataclass(frozen=True)
class LinearModel:
    """Continuous linear half car in relative coordinates (see :func:`relative_model`).

    ``s = [q, X']`` (10,), ``s' = A s + B u + G h'``, measured ``y = C s + D u`` (9,) in
    SENSOR_CHANNELS order; ``static_load`` (2,) static tyre loads (N).
    """

    A: np.ndarray
    B: np.ndarray
    G: np.ndarray
    C: np.ndarray
    D: np.ndarray
    T: np.ndarray
    static_load: np.ndarray


def relative_model(params: VehicleParams) -> LinearModel:
    """The tangent model of :func:`road_env.dynamics.linear_state_space`, road as velocity.

    With ``q = T X - E h``, ``T`` the map to ``[z_d - z_s, dl_1, dl_2, z_w1, z_w2]`` and
    ``E`` subtracting the road from the wheel rows, every spring force is ``K_q q`` with
    ``K_q = K T^-1`` (the tyre input ``k_w h`` is absorbed), so

    .. math::

        q' = T X' - E h', \\qquad X'' = -M^{-1} K T^{-1} q - M^{-1} C X' + M^{-1} B_5 u.

    Parameters
    ----------
    params : VehicleParams

    Returns
    -------
    LinearModel
    """
    p = params
    a_full, b_full, _ = linear_state_space(p)
    t = np.array([
        [1.0, -1.0, p.l_s, 0.0, 0.0],
        [0.0, 1.0, -p.l_1, -1.0, 0.0],
        [0.0, 1.0, p.l_2, 0.0, -1.0],
        [0.0, 0.0, 0.0, 1.0, 0.0],
        [0.0, 0.0, 0.0, 0.0, 1.0],
    ])
    tinv = np.linalg.inv(t)
    e = np.zeros((5, 2))
    e[3, 0] = e[4, 1] = 1.0
    a = np.zeros((10, 10))
    a[:5, 5:] = t
    a[5:, :5] = a_full[5:, :5] @ tinv
    a[5:, 5:] = a_full[5:, 5:]
    b = np.zeros((10, 2))
    b[5:] = b_full[5:]
    g = np.zeros((10, 2))
    g[:5] = -e
    acc_a, acc_b = a[5:], b[5:]
    c = np.zeros((9, 10))
    d = np.zeros((9, 2))
    c[0, 1] = c[1, 2] = 1.0
    c[2:4, 5:] = t[1:3]
    mounts = np.array([[0, 1, -p.l_1, 0, 0], [0, 1, p.l_2, 0, 0], [1, 0, 0, 0, 0],
                       [0, 0, 0, 1, 0], [0, 0, 0, 0, 1]], float)
    c[4:9] = mounts @ acc_a
    d[4:9] = mounts @ acc_b
    return LinearModel(A=a, B=b, G=g, C=c, D=d, T=t,
                       static_load=np.array(p.static_tyre_loads(GRAVITY)))


def _discretise(model: LinearModel, dt: float, tau: float = 0.0
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Exact discretisation over a control step with the command ``u`` held.

    The actuator force ``f`` follows ``u`` through a first-order lag of time constant
    ``tau`` (``f' = (u - f) / tau``; ``tau = 0``: ``f = u``). Returns ``(Ad, Bf, Bu, Gd)``:

    .. math::

        s_{k+1} = A_d s_k + B_f f_k + B_u u_k + G_d \\Delta h_k

    with ``f_k`` the force at the step's start and ``Gd`` per road *increment* over the step
    (m). For an ideal actuator ``Bf = 0`` and ``Bu`` is the zero-order hold of ``B``.
    """
    from scipy.linalg import expm

    n = model.A.shape[0]
    m = np.zeros((n + 6, n + 6))  # [s, f, u, h'] with u and h' held
    m[:n, :n] = model.A
    m[:n, n + 2:n + 4] = model.G
    if tau > 0.0:
        m[:n, n:n + 2] = model.B
        m[n:n + 2, n:n + 2] = -np.eye(2) / tau
        m[n:n + 2, n + 4:n + 6] = np.eye(2) / tau
    else:
        m[:n, n + 4:n + 6] = model.B
    phi = expm(m * dt)
    return (phi[:n, :n], phi[:n, n:n + 2], phi[:n, n + 4:n + 6], phi[:n, n + 2:n + 4] / dt)


class LQG(Controller):
    """LQR state feedback on the linearised model with a steady-state Kalman filter (LQG).

    Observation: "blind" (12 values): the filter reads the nine sensors and the measured
    actuator forces, nothing else. The cost per control step is

    .. math::

        J = \\sum_k w_{seat} \\ddot z_d^2 + w_{travel} \\frac{dl_1^2 + dl_2^2}{r^2}
            + w_{tyre} \\sum_i \\left(\\frac{k_{wi} (z_{wi} - h_i)}{F_{si}}\\right)^2
            + w_u \\frac{u_1^2 + u_2^2}{u_{max}^2}

    (seat acceleration in m/s^2, ``r`` the rattle space), solved by the discrete algebraic
    Riccati equation on the zero-order-hold model of :func:`relative_model`. The Kalman
    filter takes the road velocity as white process noise of the ISO 8608 intensity
    ``2 pi^2 G_d(n0) n0^2 v`` of the reference road (``kalman_class`` at ``kalman_speed``)
    plus white accelerations of intensity ``kalman_accel_noise`` on the absolute velocities
    (:data:`KALMAN_ACCEL_NOISE`), and the sensors' nominal noise
    (``road_env.observation.NOMINAL_NOISE``) as measurement noise. With ``actuator_tau > 0``
    the model holds the actuators' first-order lag: the regulator's state adds the two
    forces (measured, in the observation) and the filter predicts with the force at the
    step's start and the command held over it (:func:`_discretise`).

    Parameters
    ----------
    w_seat, w_travel, w_tyre, w_u : float
        Cost weights (see above).
    rattle_space : float, default 0.1
        Travel normalisation r (m).
    kalman_class : str, default "C"
    kalman_speed : float, default 20.0
        Reference road of the Kalman filter.
    kalman_accel_noise : float, default KALMAN_ACCEL_NOISE
        White-acceleration intensity on the filter's velocity rows (m s^-1.5), >= 0.
    actuator_tau : float, default 0.0
        The actuators' lag time constant (s), the environment's ``actuator_tau``; 0: ideal.
    """

    name = "lqr"

    def __init__(self, w_seat: float = 1.0, w_travel: float = 1.0, w_tyre: float = 1.0,
                 w_u: float = 0.1, rattle_space: float = 0.1, kalman_class: str = "C",
                 kalman_speed: float = 20.0, kalman_accel_noise: float = KALMAN_ACCEL_NOISE,
                 actuator_tau: float = 0.0, observation: str = "blind",
                 **kwargs: Any) -> None:
        from scipy.linalg import solve_discrete_are

        super().__init__(observation, **kwargs)
        self.w_seat, self.w_travel, self.w_tyre, self.w_u = (float(w_seat), float(w_travel),
                                                            float(w_tyre), float(w_u))
        self.rattle_space = float(rattle_space)
        self.kalman_accel_noise = float(kalman_accel_noise)
        self.actuator_tau = float(actuator_tau)
        for key, value in (("kalman_accel_noise", self.kalman_accel_noise),
                           ("actuator_tau", self.actuator_tau)):
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{key} must be finite and >= 0, got {value!r}")
        model = relative_model(self.params)
        self.model = model
        dt = self.control_dt
        tau = self.actuator_tau
        ad, bf, bu, gd = _discretise(model, dt, tau)
        self._ad, self._bf, self._bu, self._gd = ad, bf, bu, gd
        p = self.params
        # The regulator's state: s, and with a lagged actuator its forces f (nz = 12).
        nz = 10 if tau == 0.0 else 12
        az, bz, gz = np.zeros((nz, nz)), np.zeros((nz, 2)), np.zeros((nz, 2))
        az[:10, :10], bz[:10], gz[:10] = ad, bu, gd
        if tau > 0.0:
            lag = math.exp(-dt / tau)
            az[:10, 10:] = bf
            az[10:, 10:] = lag * np.eye(2)
            bz[10:] = (1.0 - lag) * np.eye(2)
        self._az, self._bz, self._gz = az, bz, gz
        # Cost outputs z = Cz x + Dz u; the seat acceleration reads the force acting now.
        cz = np.zeros((7, nz))
        dz = np.zeros((7, 2))
        cz[0, :10] = model.C[6]
        if tau > 0.0:
            cz[0, 10:] = model.D[6]
        else:
            dz[0] = model.D[6]
        cz[1, 1] = cz[2, 2] = 1.0 / self.rattle_space
        cz[3, 3] = p.k_w1 / model.static_load[0]
        cz[4, 4] = p.k_w2 / model.static_load[1]
        dz[5, 0] = dz[6, 1] = 1.0 / self.max_force
        w = np.diag([self.w_seat, self.w_travel, self.w_travel, self.w_tyre, self.w_tyre,
                     self.w_u, self.w_u])
        q = cz.T @ w @ cz
        r = dz.T @ w @ dz
        nn = cz.T @ w @ dz
        pmat = solve_discrete_are(az, bz, q, r, s=nn)
        s_mat = r + bz.T @ pmat @ bz
        self._k = np.linalg.solve(s_mat, bz.T @ pmat @ az + nn.T)
        self._p, self._s = pmat, s_mat
        # Kalman filter (steady state, filter form) on s, the measured force a known input.
        # Process noise: the road velocity, and white accelerations on the velocity rows.
        intensity = 2.0 * math.pi**2 * ROAD_CLASSES[kalman_class] * N0**2 * kalman_speed
        qd = gd @ (np.eye(2) * intensity * dt) @ gd.T + 1e-12 * np.eye(10)
        qd[5:, 5:] += self.kalman_accel_noise**2 * dt * np.eye(5)
        rm = np.diag(NOMINAL_NOISE**2)
        pk = solve_discrete_are(ad.T, model.C.T, qd, rm)
        self._l = pk @ model.C.T @ np.linalg.inv(model.C @ pk @ model.C.T + rm)
        self._init_state(0)

    def _init_state(self, n: int) -> None:
        self._x = np.zeros((n, 10))
        self._u = np.zeros((n, 2))
        self._f = np.zeros((n, 2))

    def _reset_rows(self, rows: np.ndarray) -> None:
        self._x[rows] = 0.0
        self._u[rows] = 0.0
        self._f[rows] = 0.0

    def _estimate(self, obs: np.ndarray, known: np.ndarray | None = None) -> np.ndarray:
        """Kalman predict (with the last command, the force then and known road increments)
        and update; returns the regulator's state (the estimate, and the lagged forces)."""
        y = self.sensors(obs)
        force = obs[:, FORCE_COLUMNS] * self.max_force
        pred = self._x @ self._ad.T + self._f @ self._bf.T + self._u @ self._bu.T
        if known is not None:
            pred += known @ self._gd.T
        innovation = y - pred @ self.model.C.T - force @ self.model.D.T
        self._x = pred + innovation @ self._l.T
        self._f = force
        return self._x if self.actuator_tau == 0.0 else np.hstack([self._x, force])

    def _act(self, obs: np.ndarray) -> np.ndarray:
        x = self._estimate(obs)
        u = np.clip(-x @ self._k.T, -self.max_force, self.max_force)
        self._u = u
        return u / self.max_force

    def slowest_filter_mode(self) -> float:
        """Time constant (s) of the slowest eigenvalue of the Kalman filter's error dynamics
        ``(I - L C) A_d``: how long the filter takes to forget an error in its estimate."""
        e = np.linalg.eigvals((np.eye(10) - self._l @ self.model.C) @ self._ad)
        return float(np.max(-self.control_dt / np.log(np.abs(e))))

    def gains(self) -> dict[str, float]:
        return {"w_seat": self.w_seat, "w_travel": self.w_travel, "w_tyre": self.w_tyre,
                "w_u": self.w_u, "kalman_accel_noise": self.kalman_accel_noise}


class LQGPreview(LQG):
    """:class:`LQG` plus optimal feed-forward of the rear-wheel road preview.

    Observation: "oracle" or "estimated" (lengths from :func:`obs_dim`; "ica" is the
    estimated mode with the paper's ICA), chosen by ``observation`` (and ``estimator``).
    Only the *rear* preview (obs 12 .. 11+P) and its mask (12+P .. 11+2P) are read, which
    both modes hold (the other preview entries are ignored), so the
    controller uses the same information in both and differs only by the quality of the
    preview. With the rear road increments
    ``w_j = h_2(k+j+1) - h_2(k+j)`` over the valid preview, the command is

    .. math::

        u_k = -K \\hat s_k - S^{-1} B_d^T \\sum_{j \\ge 0} (A_d - B_d K)^{T j} P G_{d,2} w_j

    (the discrete-time preview LQR; the sum stops at the last valid entry, unknown
    increments count as zero), and the Kalman predictor adds the known increment
    ``G_{d,2} w_0``. The preview entries are ``h_2(k+j) - h_2(k)`` (relative to the rear
    wheel's road now), so the increments are their differences with ``h_2(k) - h_2(k) = 0``
    in front.
    """

    name = "lqr-preview"

    def __init__(self, observation: str = "oracle", **kwargs: Any) -> None:
        if resolve_observation(observation, kwargs.get("estimator"))[0] not in PREVIEW_MODES:
            raise ValueError(f"LQGPreview needs observation 'oracle', 'estimated' or 'ica', "
                             f"got {observation!r}")
        super().__init__(observation=observation, **kwargs)
        ac = self._az - self._bz @ self._k
        g2 = self._gz[:, 1]
        cols = []
        v = self._p @ g2
        for _ in range(self.preview_steps):
            cols.append(np.linalg.solve(self._s, self._bz.T @ v))
            v = ac.T @ v
        self._kw = np.stack(cols, axis=1)  # (2, P)
        self._last_inc = np.zeros(0)

    def _init_state(self, n: int) -> None:
        super()._init_state(n)
        self._last_inc = np.zeros(n)

    def _reset_rows(self, rows: np.ndarray) -> None:
        super()._reset_rows(rows)
        self._last_inc[rows] = 0.0

    def _act(self, obs: np.ndarray) -> np.ndarray:
        npv = self.preview_steps
        preview = obs[:, N_BLIND:N_BLIND + npv] * ROAD_SCALE
        valid = obs[:, N_BLIND + npv:N_BLIND + 2 * npv] > 0.5
        road = np.concatenate([np.zeros((obs.shape[0], 1)), preview], axis=1)
        ok = np.concatenate([np.ones((obs.shape[0], 1), bool), valid], axis=1)
        inc = np.where(ok[:, 1:] & ok[:, :-1], np.diff(road, axis=1), 0.0)  # (n, P)
        known = np.zeros((obs.shape[0], 2))
        known[:, 1] = self._last_inc
        x = self._estimate(obs, known)
        u = -x @ self._k.T - inc @ self._kw.T
        u = np.clip(u, -self.max_force, self.max_force)
        self._u = u
        self._last_inc = inc[:, 0].copy()
        return u / self.max_force


# ---------------------------------------------------------------------- registry
