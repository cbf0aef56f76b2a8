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

__all__ = ["LQG", "LQGPreview", "LinearModel", "relative_model"]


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


def _discretise(model: LinearModel, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Zero-order-hold ``(Ad, Bd, Gd)`` with ``Gd`` per road *increment* over the step (m)."""
    from scipy.linalg import expm

    n = model.A.shape[0]
    m = np.zeros((n + 4, n + 4))
    m[:n, :n] = model.A
    m[:n, n:n + 2] = model.B
    m[:n, n + 2:] = model.G
    phi = expm(m * dt)
    return phi[:n, :n], phi[:n, n:n + 2], phi[:n, n + 2:] / dt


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
    and the sensors' nominal noise (``road_env.core.NOMINAL_NOISE``) as measurement noise.

    Parameters
    ----------
    w_seat, w_travel, w_tyre, w_u : float
        Cost weights (see above).
    rattle_space : float, default 0.1
        Travel normalisation r (m).
    kalman_class : str, default "C"
    kalman_speed : float, default 20.0
        Reference road of the Kalman filter.
    """

    name = "lqr"

    def __init__(self, w_seat: float = 1.0, w_travel: float = 1.0, w_tyre: float = 1.0,
                 w_u: float = 0.1, rattle_space: float = 0.1, kalman_class: str = "C",
                 kalman_speed: float = 20.0, observation: str = "blind", **kwargs: Any) -> None:
        from scipy.linalg import solve_discrete_are

        super().__init__(observation, **kwargs)
        self.w_seat, self.w_travel, self.w_tyre, self.w_u = (float(w_seat), float(w_travel),
                                                            float(w_tyre), float(w_u))
        self.rattle_space = float(rattle_space)
        model = relative_model(self.params)
        self.model = model
        dt = self.control_dt
        ad, bd, gd = _discretise(model, dt)
        self._ad, self._bd, self._gd = ad, bd, gd
        p = self.params
        # Cost outputs z = Cz s + Dz u.
        cz = np.zeros((7, 10))
        dz = np.zeros((7, 2))
        cz[0], dz[0] = model.C[6], model.D[6]
        cz[1, 1] = cz[2, 2] = 1.0 / self.rattle_space
        cz[3, 3] = p.k_w1 / model.static_load[0]
        cz[4, 4] = p.k_w2 / model.static_load[1]
        dz[5, 0] = dz[6, 1] = 1.0 / self.max_force
        w = np.diag([self.w_seat, self.w_travel, self.w_travel, self.w_tyre, self.w_tyre,
                     self.w_u, self.w_u])
        q = cz.T @ w @ cz
        r = dz.T @ w @ dz
        nn = cz.T @ w @ dz
        pmat = solve_discrete_are(ad, bd, q, r, s=nn)
        s_mat = r + bd.T @ pmat @ bd
        self._k = np.linalg.solve(s_mat, bd.T @ pmat @ ad + nn.T)
        self._p, self._s = pmat, s_mat
        # Kalman filter (steady state, filter form), process noise = road velocity.
        intensity = 2.0 * math.pi**2 * ROAD_CLASSES[kalman_class] * N0**2 * kalman_speed
        qd = gd @ (np.eye(2) * intensity * dt) @ gd.T + 1e-12 * np.eye(10)
        rm = np.diag(NOMINAL_NOISE**2)
        pk = solve_discrete_are(ad.T, model.C.T, qd, rm)
        self._l = pk @ model.C.T @ np.linalg.inv(model.C @ pk @ model.C.T + rm)
        self._x = np.zeros((0, 10))
        self._u = np.zeros((0, 2))

    def _init_state(self, n: int) -> None:
        self._x = np.zeros((n, 10))
        self._u = np.zeros((n, 2))

    def _reset_rows(self, rows: np.ndarray) -> None:
        self._x[rows] = 0.0
        self._u[rows] = 0.0

    def _estimate(self, obs: np.ndarray, known: np.ndarray | None = None) -> np.ndarray:
        """Kalman predict (with the last command and known road increments) and update."""
        y = self.sensors(obs)
        force = obs[:, FORCE_COLUMNS] * self.max_force
        pred = self._x @ self._ad.T + self._u @ self._bd.T
        if known is not None:
            pred += known @ self._gd.T
        innovation = y - pred @ self.model.C.T - force @ self.model.D.T
        self._x = pred + innovation @ self._l.T
        return self._x

    def _act(self, obs: np.ndarray) -> np.ndarray:
        x = self._estimate(obs)
        u = np.clip(-x @ self._k.T, -self.max_force, self.max_force)
        self._u = u
        return u / self.max_force

    def gains(self) -> dict[str, float]:
        return {"w_seat": self.w_seat, "w_travel": self.w_travel, "w_tyre": self.w_tyre,
                "w_u": self.w_u}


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
        ac = self._ad - self._bd @ self._k
        g2 = self._gd[:, 1]
        cols = []
        v = self._p @ g2
        for _ in range(self.preview_steps):
            cols.append(np.linalg.solve(self._s, self._bd.T @ v))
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
