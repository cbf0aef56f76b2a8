"""The physics: the paper's 5-DOF non-linear half car, its force laws and their Newton solve.

This is the only implementation of the model. The Newmark integrator that steps it
(:mod:`road_env.newmark`) and the static equilibrium here share one Newton-Raphson solve
of ``R = kmat X + F_NL(X, h) - f`` (:func:`_newton`; ``kmat`` is K for the equilibrium,
Kbar for a Newmark step), written on scalars and tuples in small always-inlined pieces.

Model (paper Eq. 1-9, matrices as read in ``docs/model.md``), state
``X = [z_d, z_b, phi_b, z_w1, z_w2]``::

    M X'' + C X' + K X + F_NL(X, h) = F(h, u)

* mounts: ``z_b1 = z_b - l_1 phi_b`` (Eq. 1), ``z_b2 = z_b + l_2 phi_b`` (Eq. 2), seat mount
  ``z_s = z_b - l_s phi_b`` (Eq. 3);
* suspension deflection ``dl_i = z_bi - z_wi``; spring ``F_bi = k_bi (dl_i + beta_1 dl_i^2 +
  beta_2 dl_i^3)`` (Eq. 4-5); tyre deflection ``dt_i = z_wi - h_i``, ``F_wi = k_wi (dt_i +
  beta_3 dt_i^2)`` (Eq. 6-7). K, C hold the linear parts; F_NL the rest;
* actuators (the project's extension): force u_i between body mount i and wheel i, positive
  pushes the body up and the wheel down, so ``F = [0, u_1 + u_2, -l_1 u_1 + l_2 u_2,
  k_w1 h_1 - u_1, k_w2 h_2 - u_2]``.

Coordinates are measured from the static equilibrium under gravity (gravity is balanced by
the static preload of the springs and drops out), as in the paper's Eq. 9.

Newton-Raphson (Eq. 13-14): correction ``dX = -(dR/dX)^-1 R`` by LDL^T of the symmetric
Jacobian; converged when ``max|R| <= tol * max(max|f|, 1 N)``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from road_env.layout import N_DOF
from road_env.params import VehicleParams, read_vehicle

__all__ = [
    "N_DOF",
    "STATE_NAMES",
    "mass_matrix",
    "damping_matrix",
    "stiffness_matrix",
    "nonlinear_force",
    "nonlinear_jacobian",
    "nonlinear_terms",
    "deflections",
    "kinematics",
    "mounts",
    "tyre_forces",
    "tyre_force_rows",
    "model_constants",
    "input_force",
    "as_rows",
    "upper",
    "entries",
    "ModelConstants",
    "static_equilibrium",
    "linear_state_space",
    "NewtonConvergenceError",
    "STATUS_OK",
    "STATUS_NEWTON_FAILED",
    "STATUS_NONFINITE",
]

STATE_NAMES = ("z_d", "z_b", "phi_b", "z_w1", "z_w2")

STATUS_OK = 0
STATUS_NEWTON_FAILED = 1
STATUS_NONFINITE = 2


class NewtonConvergenceError(RuntimeError):
    """Newton-Raphson did not converge within the iteration cap (or the state diverged)."""


# --------------------------------------------------------------------------- matrices


def mass_matrix(params: VehicleParams) -> np.ndarray:
    """M = diag(m_d, m_b, J_b, m_w1, m_w2) (Eq. 9), shape (5, 5)."""
    p = params
    return np.diag([p.m_d, p.m_b, p.J_b, p.m_w1, p.m_w2])


def _pattern(ks: float, k1: float, k2: float, kw1: float, kw2: float, p: VehicleParams):
    l1, l2, ls = p.l_1, p.l_2, p.l_s
    c = -ks * ls - k1 * l1 + k2 * l2
    return np.array(
        [
            [ks, -ks, ks * ls, 0.0, 0.0],
            [-ks, ks + k1 + k2, c, -k1, -k2],
            [ks * ls, c, ks * ls**2 + k1 * l1**2 + k2 * l2**2, k1 * l1, -k2 * l2],
            [0.0, -k1, k1 * l1, k1 + kw1, 0.0],
            [0.0, -k2, -k2 * l2, 0.0, k2 + kw2],
        ]
    )


def stiffness_matrix(params: VehicleParams) -> np.ndarray:
    """Linear stiffness matrix K (Eq. 9, as read in docs/model.md), shape (5, 5)."""
    p = params
    return _pattern(p.k_s, p.k_b1, p.k_b2, p.k_w1, p.k_w2, p)


def damping_matrix(params: VehicleParams) -> np.ndarray:
    """Damping matrix C: K's pattern with b_s, b_b1, b_b2 and no tyre damping, (5, 5)."""
    p = params
    return _pattern(p.b_s, p.b_b1, p.b_b2, 0.0, 0.0, p)


def input_force(h: np.ndarray, u: np.ndarray, params: VehicleParams) -> np.ndarray:
    """Right-hand side F(h, u) of Eq. 9 with the actuator forces, shape (5,), or (k, 5) for
    k rows of h and u.

    Parameters
    ----------
    h : array_like, shape (2,) or (k, 2)
        Road elevation under the front and rear wheel (m).
    u : array_like, shape (2,) or (k, 2)
        Actuator force at the front and rear suspension (N), positive pushes the body up.
    """
    p = params
    hs, single = as_rows(h, 2)
    us = as_rows(u, 2, len(hs))[0]
    out = np.zeros((hs.shape[0], 5))
    out[:, 1] = us[:, 0] + us[:, 1]
    out[:, 2] = -p.l_1 * us[:, 0] + p.l_2 * us[:, 1]
    out[:, 3] = p.k_w1 * hs[:, 0] - us[:, 0]
    out[:, 4] = p.k_w2 * hs[:, 1] - us[:, 1]
    return out[0] if single else out


def as_rows(a: np.ndarray, width: int, count: int | None = None) -> tuple[np.ndarray, bool]:
    """``a`` as C-contiguous float64 rows (k, width), one row repeated to ``count`` rows if
    given, and whether it was one row (width,): the batch form the dynamics' functions take."""
    arr = np.asarray(a, dtype=np.float64)
    rows = arr.reshape(-1, width)
    if count is not None:
        rows = np.broadcast_to(rows, (count, width))
    return np.ascontiguousarray(rows), arr.ndim == 1


# Scalars the compiled steps read, hoisted out of the parameter array so that the batch
# loop of road_env.newmark has no memory operand that could alias its block (which lets
# LLVM vectorize it).
class ModelConstants(NamedTuple):
    """The vehicle constants that the compiled steps read (paper Table 1, Eq. 1-9)."""

    l_1: float  # front axle to centre of gravity [m]
    l_2: float  # rear axle to centre of gravity [m]
    k_b1: float  # front suspension stiffness [N/m]
    k_b2: float  # rear suspension stiffness [N/m]
    beta_1: float  # quadratic spring coefficient [1/m]
    beta_2: float  # cubic spring coefficient [1/m^2]
    q_1: float  # front tyre quadratic stiffness k_w1 beta_3 [N/m^2]
    q_2: float  # rear tyre quadratic stiffness k_w2 beta_3 [N/m^2]
    k_w1: float  # front tyre stiffness [N/m]
    k_w2: float  # rear tyre stiffness [N/m]


@njit(cache=True)
def model_constants(p):
    """The :class:`ModelConstants` of the parameter record ``VehicleParams.as_record()``."""
    r = read_vehicle(p)
    return ModelConstants(r.l_1, r.l_2, r.k_b1, r.k_b2, r.beta_1, r.beta_2,
                          r.k_w1 * r.beta_3, r.k_w2 * r.beta_3, r.k_w1, r.k_w2)


@njit(inline="always")
def _force_terms(d1, d2, t1, t2, c):
    g1 = c.k_b1 * d1 * d1 * (c.beta_1 + c.beta_2 * d1)
    g2 = c.k_b2 * d2 * d2 * (c.beta_1 + c.beta_2 * d2)
    s1 = c.k_b1 * d1 * (2.0 * c.beta_1 + 3.0 * c.beta_2 * d1)
    s2 = c.k_b2 * d2 * (2.0 * c.beta_1 + 3.0 * c.beta_2 * d2)
    q1 = c.q_1
    q2 = c.q_2
    return g1, g2, q1 * t1 * t1, q2 * t2 * t2, s1, s2, 2.0 * q1 * t1, 2.0 * q2 * t2


@njit(cache=True)
def nonlinear_terms(d1, d2, t1, t2, p):
    """The non-linear parts of the force laws (Eq. 4-7) and their slopes.

    For suspension deflections d1, d2 and tyre deflections t1, t2 (m), returns
    ``(g1, g2, w1, w2, s1, s2, y1, y2)``: the spring forces beyond linear
    ``g_i = k_bi (beta_1 d_i^2 + beta_2 d_i^3)``, the tyre forces beyond linear
    ``w_i = k_wi beta_3 t_i^2``, and their derivatives s_i = dg_i/dd_i, y_i = dw_i/dt_i.
    """
    return _force_terms(d1, d2, t1, t2, model_constants(p))


@njit(inline="always")
def mounts(z_b, phi_b, l1, l2):
    """The body at the front and rear mount, z_b1 = z_b - l_1 phi_b and z_b2 = z_b + l_2 phi_b
    (Eq. 1-2); for displacements, velocities and accelerations alike."""
    return z_b - l1 * phi_b, z_b + l2 * phi_b


@njit(inline="always")
def kinematics(z_b, phi_b, z_w1, z_w2, h1, h2, c):
    """Suspension deflections dl_i = z_bi - z_wi (Eq. 1-2) and tyre deflections z_wi - h_i;
    c is :func:`model_constants`."""
    m1, m2 = mounts(z_b, phi_b, c.l_1, c.l_2)
    return m1 - z_w1, m2 - z_w2, z_w1 - h1, z_w2 - h2


@njit(inline="always")
def tyre_forces(t1, t2, c):
    """Dynamic tyre forces F_wi (N, compression positive) of tyre deflections t_i = z_wi - h_i
    (Eq. 6-7): ``-(k_wi t_i + k_wi beta_3 t_i^2)``."""
    return -(c.k_w1 * t1 + c.q_1 * t1 * t1), -(c.k_w2 * t2 + c.q_2 * t2 * t2)


@njit(cache=True)
def tyre_force_rows(x, h, p):
    """:func:`tyre_forces` of (n, 5) states ``x`` on (n, 2) roads ``h``; returns (n, 2)."""
    c = model_constants(p)
    out = np.empty((x.shape[0], 2))
    for k in range(x.shape[0]):
        out[k, 0], out[k, 1] = tyre_forces(x[k, 3] - h[k, 0], x[k, 4] - h[k, 1], c)
    return out


@njit(cache=True)
def deflections(x, h1, h2, p):
    """Suspension deflections dl_i = z_bi - z_wi (Eq. 1-2) and tyre deflections z_wi - h_i."""
    return kinematics(x[1], x[2], x[3], x[4], h1, h2, model_constants(p))


def nonlinear_jacobian(x: np.ndarray, h: np.ndarray, params: VehicleParams) -> np.ndarray:
    """dF_NL/dX at (X, h), shape (5, 5): two rank-one suspension terms along
    ``e1 = [0, 1, -l_1, -1, 0]`` and ``e2 = [0, 1, l_2, 0, -1]``, and the tyre terms."""
    p = params.as_record()
    x = np.asarray(x, dtype=np.float64)
    d1, d2, t1, t2 = deflections(x, float(h[0]), float(h[1]), p)
    *_, s1, s2, y1, y2 = nonlinear_terms(d1, d2, t1, t2, p)
    e1 = np.array([0.0, 1.0, -params.l_1, -1.0, 0.0])
    e2 = np.array([0.0, 1.0, params.l_2, 0.0, -1.0])
    return s1 * np.outer(e1, e1) + s2 * np.outer(e2, e2) + np.diag([0.0, 0.0, 0.0, y1, y2])


@njit(cache=True)
def _nonlinear_rows(x, h, p, out):
    """The spring and tyre forces beyond linear ``(g1, g2, w1, w2)`` of :func:`nonlinear_terms`
    for each row of states x (k, 5) on roads h (k, 2), into out (k, 4)."""
    for r in range(x.shape[0]):
        d1, d2, t1, t2 = deflections(x[r], h[r, 0], h[r, 1], p)
        g1, g2, w1, w2, _, _, _, _ = nonlinear_terms(d1, d2, t1, t2, p)
        out[r, 0] = g1
        out[r, 1] = g2
        out[r, 2] = w1
        out[r, 3] = w2


def nonlinear_force(x: np.ndarray, h: np.ndarray, params: VehicleParams) -> np.ndarray:
    """F_NL(X, h), shape (5,), or (k, 5) for k rows of x (k, 5) and h (k, 2): the non-linear
    spring and tyre terms of Eq. 4-7."""
    xs, single = as_rows(x, 5)
    hs = as_rows(h, 2, len(xs))[0]
    terms = np.empty((xs.shape[0], 4))
    _nonlinear_rows(xs, hs, params.as_record(), terms)
    g1, g2, w1, w2 = terms.T
    out = np.zeros((xs.shape[0], 5))
    out[:, 1] = g1 + g2
    out[:, 2] = -params.l_1 * g1 + params.l_2 * g2
    out[:, 3] = -g1 + w1
    out[:, 4] = -g2 + w2
    return out[0] if single else out


# ------------------------------------------------------------------ Newton-Raphson

@njit(cache=True)
def upper(kmat):
    """The 15 entries of a symmetric 5x5 matrix on and above the diagonal, row by row."""
    return (kmat[0, 0], kmat[0, 1], kmat[0, 2], kmat[0, 3], kmat[0, 4], kmat[1, 1],
            kmat[1, 2], kmat[1, 3], kmat[1, 4], kmat[2, 2], kmat[2, 3], kmat[2, 4],
            kmat[3, 3], kmat[3, 4], kmat[4, 4])


@njit(cache=True)
def entries(cmat):
    """The 25 entries of a 5x5 matrix, row by row."""
    return (cmat[0, 0], cmat[0, 1], cmat[0, 2], cmat[0, 3], cmat[0, 4],
            cmat[1, 0], cmat[1, 1], cmat[1, 2], cmat[1, 3], cmat[1, 4],
            cmat[2, 0], cmat[2, 1], cmat[2, 2], cmat[2, 3], cmat[2, 4],
            cmat[3, 0], cmat[3, 1], cmat[3, 2], cmat[3, 3], cmat[3, 4],
            cmat[4, 0], cmat[4, 1], cmat[4, 2], cmat[4, 3], cmat[4, 4])


@njit(inline="always")
def _residual(kt, f, x, h1, h2, c):
    """R = kmat X + F_NL(X, h) - f (Eq. 10 with Eq. 4-7), max|R| and the slopes of F_NL."""
    k00, k01, k02, k03, k04, k11, k12, k13, k14, k22, k23, k24, k33, k34, k44 = kt
    x0, x1, x2, x3, x4 = x
    l1 = c.l_1
    l2 = c.l_2
    d1, d2, t1, t2 = kinematics(x1, x2, x3, x4, h1, h2, c)
    g1, g2, w1, w2, s1, s2, y1, y2 = _force_terms(d1, d2, t1, t2, c)
    r0 = k00 * x0 + k01 * x1 + k02 * x2 + k03 * x3 + k04 * x4 - f[0]
    r1 = k01 * x0 + k11 * x1 + k12 * x2 + k13 * x3 + k14 * x4 + g1 + g2 - f[1]
    r2 = k02 * x0 + k12 * x1 + k22 * x2 + k23 * x3 + k24 * x4 - l1 * g1 + l2 * g2 - f[2]
    r3 = k03 * x0 + k13 * x1 + k23 * x2 + k33 * x3 + k34 * x4 - g1 + w1 - f[3]
    r4 = k04 * x0 + k14 * x1 + k24 * x2 + k34 * x3 + k44 * x4 - g2 + w2 - f[4]
    rmax = max(abs(r0), abs(r1), abs(r2), abs(r3), abs(r4))
    return (r0, r1, r2, r3, r4), rmax, s1, s2, y1, y2


@njit(inline="always")
def _correction(kt, r, s1, s2, y1, y2, c):
    """dX = -J^-1 R with J = kmat + dF_NL/dX (Eq. 13), by LDL^T of the symmetric J.

    dF_NL/dX is as :func:`nonlinear_jacobian`: rank-one terms along e1, e2 and the tyre
    terms. Returns (dX, ok); ok is False unless every pivot is positive (then dX is void).
    """
    k00, k01, k02, k03, k04, k11, k12, k13, k14, k22, k23, k24, k33, k34, k44 = kt
    l1 = c.l_1
    l2 = c.l_2
    j11 = k11 + s1 + s2
    j12 = k12 - l1 * s1 + l2 * s2
    j13 = k13 - s1
    j14 = k14 - s2
    j22 = k22 + l1 * l1 * s1 + l2 * l2 * s2
    j23 = k23 + l1 * s1
    j24 = k24 - l2 * s2
    j33 = k33 + s1 + y1
    j44 = k44 + s2 + y2
    e0 = k00
    m10 = k01 / e0
    m20 = k02 / e0
    m30 = k03 / e0
    m40 = k04 / e0
    e1 = j11 - m10 * m10 * e0
    m21 = (j12 - m20 * m10 * e0) / e1
    m31 = (j13 - m30 * m10 * e0) / e1
    m41 = (j14 - m40 * m10 * e0) / e1
    e2 = j22 - m20 * m20 * e0 - m21 * m21 * e1
    m32 = (j23 - m30 * m20 * e0 - m31 * m21 * e1) / e2
    m42 = (j24 - m40 * m20 * e0 - m41 * m21 * e1) / e2
    e3 = j33 - m30 * m30 * e0 - m31 * m31 * e1 - m32 * m32 * e2
    m43 = (k34 - m40 * m30 * e0 - m41 * m31 * e1 - m42 * m32 * e2) / e3
    e4 = j44 - m40 * m40 * e0 - m41 * m41 * e1 - m42 * m42 * e2 - m43 * m43 * e3
    ok = (e0 > 0.0) & (e1 > 0.0) & (e2 > 0.0) & (e3 > 0.0) & (e4 > 0.0)
    q0 = -r[0]
    q1 = -r[1] - m10 * q0
    q2 = -r[2] - m20 * q0 - m21 * q1
    q3 = -r[3] - m30 * q0 - m31 * q1 - m32 * q2
    q4 = -r[4] - m40 * q0 - m41 * q1 - m42 * q2 - m43 * q3
    z4 = q4 / e4
    z3 = q3 / e3 - m43 * z4
    z2 = q2 / e2 - m32 * z3 - m42 * z4
    z1 = q1 / e1 - m21 * z2 - m31 * z3 - m41 * z4
    z0 = q0 / e0 - m10 * z1 - m20 * z2 - m30 * z3 - m40 * z4
    return (z0, z1, z2, z3, z4), ok


@njit(inline="always")
def _add(x, z):
    return (x[0] + z[0], x[1] + z[1], x[2] + z[2], x[3] + z[3], x[4] + z[4])


@njit(inline="always")
def _limit(tol, f):
    """Newton's convergence bound: tol * max(max|f|, 1 N)."""
    return tol * max(1.0, abs(f[0]), abs(f[1]), abs(f[2]), abs(f[3]), abs(f[4]))


@njit(cache=True, error_model="numpy")
def _newton(kt, f, x, h1, h2, c, tol, max_iter):
    """Newton-Raphson on R(X) = kmat X + F_NL(X, h) - f (Eq. 10, 13-14) from X = x.

    Converged when max|R| <= tol * max(max|f|, 1 N). Returns (X, corrections, status).
    """
    limit = _limit(tol, f)
    it = 0
    while True:
        r, rmax, s1, s2, y1, y2 = _residual(kt, f, x, h1, h2, c)
        if not np.isfinite(rmax):
            return x, it, STATUS_NONFINITE
        if rmax <= limit:
            return x, it, STATUS_OK
        if it >= max_iter:
            return x, it, STATUS_NEWTON_FAILED
        z, ok = _correction(kt, r, s1, s2, y1, y2, c)
        if not ok:
            return x, it, STATUS_NEWTON_FAILED
        x = _add(x, z)
        it += 1


@njit(inline="always")
def _input_force(h1, h2, u1, u2, c):
    """F(h, u), the right-hand side of Eq. 9 with the actuator forces (as input_force)."""
    return (0.0, u1 + u2, -c.l_1 * u1 + c.l_2 * u2, c.k_w1 * h1 - u1, c.k_w2 * h2 - u2)


# ------------------------------------------------------------- static equilibrium

@njit(cache=True, error_model="numpy")
def _static_equilibrium_kernel(h1, h2, u1, u2, p, kmat, tol, max_iter, x):
    """Solve K X + F_NL(X, h) = F(h, u) for X by Newton; X starts as given. Returns status."""
    c = model_constants(p)
    f = _input_force(h1, h2, u1, u2, c)
    xn, _, status = _newton(upper(kmat), f, (x[0], x[1], x[2], x[3], x[4]), h1, h2, c, tol,
                            max_iter)
    for r in range(5):
        x[r] = xn[r]
    return status


@njit(cache=True, error_model="numpy")
def _static_equilibrium_rows(h, u, p, kmat, tol, max_iter, x):
    """:func:`_static_equilibrium_kernel` of every row (h, u (k, 2), x (k, 5) the starts and
    the solutions); returns the first row that failed, or -1."""
    for r in range(h.shape[0]):
        if _static_equilibrium_kernel(h[r, 0], h[r, 1], u[r, 0], u[r, 1], p, kmat, tol,
                                      max_iter, x[r]) != STATUS_OK:
            return r
    return -1


def static_equilibrium(
    h: np.ndarray, params: VehicleParams, u: np.ndarray | None = None
) -> np.ndarray:
    """Static equilibrium X on road elevations h (m) under constant actuator force u (N):
    shape (5,) for h (2,), or (k, 5) for k rows h (k, 2) (u (2,) or (k, 2)).

    Solves ``K X + F_NL(X, h) = F(h, u)`` by Newton-Raphson, starting from the rigid
    translation ``X = [h_1, h_1, 0, h_1, h_2]`` (exact when h_1 = h_2 and u = 0).

    Raises
    ------
    NewtonConvergenceError
        If Newton does not converge (for example a force that tears the springs apart).
    """
    hs, single = as_rows(h, 2)
    us = as_rows(np.zeros(2) if u is None else u, 2, len(hs))[0]
    # Start from the rigid pose through both tyre contact points (body along the chord).
    phi = (hs[:, 1] - hs[:, 0]) / params.wheelbase
    z_b = hs[:, 0] + params.l_1 * phi
    x = np.column_stack([z_b - params.l_s * phi, z_b, phi, hs[:, 0], hs[:, 1]])
    bad = _static_equilibrium_rows(hs, us, params.as_record(), stiffness_matrix(params),
                                   1e-12, 50, x)
    if bad >= 0:
        raise NewtonConvergenceError(
            f"static equilibrium did not converge for h={hs[bad].tolist()}, "
            f"u={us[bad].tolist()}"
        )
    return x[0] if single else x


def linear_state_space(params: VehicleParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Linearised model about the static equilibrium as ``s' = A s + B_u u + B_h h``.

    State ``s = [X, X']`` (10,), input u (2,) actuator forces (N), h (2,) road (m).
    The non-linear terms F_NL have zero value and zero slope at zero deflection, so this is
    exact for beta_1 = beta_2 = beta_3 = 0 and the tangent model otherwise.

    Returns
    -------
    A : ndarray, shape (10, 10)
    B_u : ndarray, shape (10, 2)
    B_h : ndarray, shape (10, 2)
    """
    m = mass_matrix(params)
    minv = np.linalg.inv(m)
    a = np.zeros((10, 10))
    a[:5, 5:] = np.eye(5)
    a[5:, :5] = -minv @ stiffness_matrix(params)
    a[5:, 5:] = -minv @ damping_matrix(params)
    p = params
    bu = np.zeros((10, 2))
    bu[5:, :] = minv @ np.array([[0, 0], [1, 1], [-p.l_1, p.l_2], [-1, 0], [0, -1]], float)
    bh = np.zeros((10, 2))
    bh[5:, :] = minv @ np.array([[0, 0], [0, 0], [0, 0], [p.k_w1, 0], [0, p.k_w2]], float)
    return a, bu, bh
