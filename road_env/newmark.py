"""The Newmark-Newton integrator of the half car (paper Eq. 10-14), one car or eight at once.

The open-loop :func:`road_env.simulate` steps one vehicle through :func:`newmark_one` (the
step of :func:`newmark_substep`, on tuples); the single and the native vector environment
step vehicles LANES at a time through :func:`newmark_block`. Both are built from the same
inlined pieces (the Newmark right-hand side and update here, the residual and Newton
correction of :mod:`road_env.dynamics`) and agree bit for bit.

Implicit Newmark (Eq. 10-14) with the standard constants ``a_0 .. a_5``: at each step
Newton-Raphson solves ``Kbar X + F_NL(X) = Fbar`` (Eq. 10-12) from the constant-acceleration
predictor, and the acceleration and velocity follow from X (Eq. 11).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from road_env.dynamics import (
    STATUS_OK,
    ModelConstants,
    _add,
    _correction,
    _input_force,
    _limit,
    _newton,
    _residual,
    damping_matrix,
    entries,
    mass_matrix,
    model_constants,
    stiffness_matrix,
    upper,
)
from road_env.layout import (
    B_A,
    B_CONST,
    B_FALLBACK,
    B_H1,
    B_H2,
    B_ITERS,
    B_LIVE,
    B_STATUS,
    B_U1,
    B_U2,
    B_V,
    B_X,
    CAR_CONSTANTS,
    K_C,
    K_KBAR,
    K_M,
    K_MODEL,
    LANES,
    record_reader,
)
from road_env.params import VehicleParams

__all__ = [
    "IntegratorSettings",
    "NewmarkConstants",
    "newmark_constants",
    "newmark_tuple",
    "effective_stiffness",
    "newmark_one",
    "newmark_substep",
    "newmark_block",
    "lane_constants",
    "car_constant_row",
    "LANES",
]


class IntegratorSettings:
    """Newmark-Newton settings, validated.

    Parameters
    ----------
    gamma, beta : float
        Newmark parameters; the default average-acceleration rule (1/2, 1/4) is
        unconditionally stable and has no numerical damping. Requires
        ``gamma >= 1/2`` and ``beta >= (gamma + 1/2)^2 / 4`` (unconditional stability).
    tol : float
        Relative residual tolerance of Newton-Raphson, in (0, 1e-3].
    max_iter : int
        Newton iteration cap per time step, >= 1.
    """

    __slots__ = ("gamma", "beta", "tol", "max_iter")

    def __init__(
        self, gamma: float = 0.5, beta: float = 0.25, tol: float = 1e-10, max_iter: int = 20
    ) -> None:
        for name, value in (("gamma", gamma), ("beta", beta), ("tol", tol)):
            if not isinstance(value, (int, float)) or isinstance(value, bool):
                raise TypeError(f"{name} must be a real number, got {value!r}")
            if not np.isfinite(value):
                raise ValueError(f"{name} must be finite, got {value!r}")
        if gamma < 0.5:
            raise ValueError(f"gamma must be >= 0.5 (no negative damping), got {gamma!r}")
        if beta < (gamma + 0.5) ** 2 / 4.0 - 1e-12:
            raise ValueError(
                f"beta must be >= (gamma + 1/2)^2 / 4 = {(gamma + 0.5) ** 2 / 4:.6g} for "
                f"unconditional stability, got {beta!r}"
            )
        if not 0.0 < tol <= 1e-3:
            raise ValueError(f"tol must be in (0, 1e-3], got {tol!r}")
        if isinstance(max_iter, bool) or not isinstance(max_iter, (int, np.integer)):
            raise TypeError(f"max_iter must be an int, got {max_iter!r}")
        if max_iter < 1:
            raise ValueError(f"max_iter must be >= 1, got {max_iter!r}")
        self.gamma = float(gamma)
        self.beta = float(beta)
        self.tol = float(tol)
        self.max_iter = int(max_iter)

    def __repr__(self) -> str:
        return (
            f"IntegratorSettings(gamma={self.gamma}, beta={self.beta}, tol={self.tol}, "
            f"max_iter={self.max_iter})"
        )

    def __eq__(self, other: object) -> bool:
        return isinstance(other, IntegratorSettings) and all(
            getattr(self, s) == getattr(other, s) for s in self.__slots__
        )

    def __getstate__(self) -> dict:
        return {s: getattr(self, s) for s in self.__slots__}

    def __setstate__(self, state: dict) -> None:
        for s in self.__slots__:
            setattr(self, s, state[s])


# ------------------------------------------------------------------------ constants


class NewmarkConstants(NamedTuple):
    """The constants of the Newmark scheme (Eq. 11-12) that the compiled steps read."""

    a_0: float  # 1 / (beta dt^2)
    a_1: float  # gamma / (beta dt)
    a_2: float  # 1 / (beta dt)
    a_3: float  # 1 / (2 beta) - 1
    a_4: float  # gamma / beta - 1
    a_5: float  # dt / 2 (gamma / beta - 2)
    dt: float  # [s]
    gamma: float


_read_newmark = record_reader(NewmarkConstants)


def newmark_constants(dt: float, gamma: float = 0.5, beta: float = 0.25) -> NewmarkConstants:
    """The Newmark constants (Eq. 11-12) of step ``dt`` (s) and parameters gamma, beta."""
    a0 = 1.0 / (beta * dt * dt)
    a1 = gamma / (beta * dt)
    a2 = 1.0 / (beta * dt)
    a3 = 1.0 / (2.0 * beta) - 1.0
    a4 = gamma / beta - 1.0
    a5 = dt / 2.0 * (gamma / beta - 2.0)
    return NewmarkConstants(a0, a1, a2, a3, a4, a5, float(dt), float(gamma))


@njit(cache=True)
def newmark_tuple(rec):
    """The :class:`NewmarkConstants` of ``record(newmark_constants(...))``, in compiled code."""
    return _read_newmark(rec)


def effective_stiffness(params: VehicleParams, nm: NewmarkConstants) -> np.ndarray:
    """Kbar = K + a_0 M + a_1 C (Eq. 11), shape (5, 5)."""
    return stiffness_matrix(params) + nm.a_0 * mass_matrix(params) + nm.a_1 * damping_matrix(
        params
    )


# ----------------------------------------------------------------------------- step

# The step is written on scalars and tuples (values, not memory), in small always-inlined
# pieces: the one-vehicle step (newmark_substep) and the LANES-vehicle step (newmark_block)
# are the same code, so they agree bit for bit.


@njit(inline="always")
def _newmark_rhs(x, v, a, h1, h2, u1, u2, nm, md, ct, c):
    """Fbar = F(h, u) + M (a0 X + a2 V + a3 A) + C (a1 X + a4 V + a5 A) (Eq. 12), and the
    predictor X + dt V + dt^2/2 A (constant acceleration over the step)."""
    a0, a1, a2, a3, a4, a5, dt = nm.a_0, nm.a_1, nm.a_2, nm.a_3, nm.a_4, nm.a_5, nm.dt
    x0, x1, x2, x3, x4 = x
    v0, v1, v2, v3, v4 = v
    q0, q1, q2, q3, q4 = a
    fi = _input_force(h1, h2, u1, u2, c)
    d0 = a1 * x0 + a4 * v0 + a5 * q0
    d1 = a1 * x1 + a4 * v1 + a5 * q1
    d2 = a1 * x2 + a4 * v2 + a5 * q2
    d3 = a1 * x3 + a4 * v3 + a5 * q3
    d4 = a1 * x4 + a4 * v4 + a5 * q4
    f0 = (md[0] * (a0 * x0 + a2 * v0 + a3 * q0) + ct[0] * d0 + ct[1] * d1 + ct[2] * d2
          + ct[3] * d3 + ct[4] * d4)
    f1 = (md[1] * (a0 * x1 + a2 * v1 + a3 * q1) + ct[5] * d0 + ct[6] * d1 + ct[7] * d2
          + ct[8] * d3 + ct[9] * d4 + fi[1])
    f2 = (md[2] * (a0 * x2 + a2 * v2 + a3 * q2) + ct[10] * d0 + ct[11] * d1 + ct[12] * d2
          + ct[13] * d3 + ct[14] * d4 + fi[2])
    f3 = (md[3] * (a0 * x3 + a2 * v3 + a3 * q3) + ct[15] * d0 + ct[16] * d1 + ct[17] * d2
          + ct[18] * d3 + ct[19] * d4 + fi[3])
    f4 = (md[4] * (a0 * x4 + a2 * v4 + a3 * q4) + ct[20] * d0 + ct[21] * d1 + ct[22] * d2
          + ct[23] * d3 + ct[24] * d4 + fi[4])
    hdt = 0.5 * dt * dt
    xp = (x0 + dt * v0 + hdt * q0, x1 + dt * v1 + hdt * q1, x2 + dt * v2 + hdt * q2,
          x3 + dt * v3 + hdt * q3, x4 + dt * v4 + hdt * q4)
    return (f0, f1, f2, f3, f4), xp


@njit(inline="always")
def _newmark_update(x, v, a, xn, nm):
    """A and V at t_{i+1} from X at t_{i+1} (Eq. 11)."""
    a0, a2, a3, dt, gamma = nm.a_0, nm.a_2, nm.a_3, nm.dt, nm.gamma
    an = (a0 * (xn[0] - x[0]) - a2 * v[0] - a3 * a[0],
          a0 * (xn[1] - x[1]) - a2 * v[1] - a3 * a[1],
          a0 * (xn[2] - x[2]) - a2 * v[2] - a3 * a[2],
          a0 * (xn[3] - x[3]) - a2 * v[3] - a3 * a[3],
          a0 * (xn[4] - x[4]) - a2 * v[4] - a3 * a[4])
    b = 1.0 - gamma
    vn = (v[0] + dt * (b * a[0] + gamma * an[0]), v[1] + dt * (b * a[1] + gamma * an[1]),
          v[2] + dt * (b * a[2] + gamma * an[2]), v[3] + dt * (b * a[3] + gamma * an[3]),
          v[4] + dt * (b * a[4] + gamma * an[4]))
    return vn, an


@njit(cache=True, error_model="numpy")
def newmark_one(x, v, a, h1, h2, u1, u2, kt, ct, md, c, nm, tol, max_iter):
    """One Newmark-Newton step of one vehicle on tuples: (X, V, A, iterations, status)."""
    f, xp = _newmark_rhs(x, v, a, h1, h2, u1, u2, nm, md, ct, c)
    xn, it, status = _newton(kt, f, xp, h1, h2, c, tol, max_iter)
    if status != STATUS_OK:
        return x, v, a, it, status
    vn, an = _newmark_update(x, v, a, xn, nm)
    return xn, vn, an, it, STATUS_OK


@njit(cache=True)
def newmark_substep(x, v, a, h1, h2, u1, u2, p, mdiag, cmat, kbar, nm, tol, max_iter):
    """Advance one vehicle by one Newmark step (Eq. 10-14), in place.

    Parameters
    ----------
    x, v, a : ndarray, shape (5,)
        Displacement, velocity and acceleration at t_i; overwritten with t_{i+1}.
    h1, h2 : float
        Road elevation under the front and rear wheel at t_{i+1} (m).
    u1, u2 : float
        Actuator forces at t_{i+1} (N).
    p : ndarray
        ``VehicleParams.as_record()``.
    mdiag, cmat, kbar : ndarray
        diag(M) (5,), C (5, 5) and Kbar = K + a_0 M + a_1 C (5, 5).
    nm : ndarray
        ``record(newmark_constants(...))``.
    tol, max_iter :
        Newton tolerance (relative residual) and iteration cap.

    Returns
    -------
    (iterations, status) : (int, int)
        Newton corrections applied, and STATUS_OK / STATUS_NEWTON_FAILED / STATUS_NONFINITE.
        On failure x, v, a are left at t_i.
    """
    xt = (x[0], x[1], x[2], x[3], x[4])
    vt = (v[0], v[1], v[2], v[3], v[4])
    at = (a[0], a[1], a[2], a[3], a[4])
    md = (mdiag[0], mdiag[1], mdiag[2], mdiag[3], mdiag[4])
    xn, vn, an, it, status = newmark_one(xt, vt, at, h1, h2, u1, u2, upper(kbar),
                                          entries(cmat), md, model_constants(p),
                                          newmark_tuple(nm), tol, max_iter)
    for r in range(5):
        x[r] = xn[r]
        v[r] = vn[r]
        a[r] = an[r]
    return it, status


# ------------------------------------------------------------------ batches of vehicles

def car_constant_row(params: VehicleParams, nm: NewmarkConstants) -> np.ndarray:
    """The step's constants of one vehicle, ``K_KBAR .. K_INV_STATIC`` of
    :mod:`road_env.layout` (the inverse static tyre loads left 0: the reward's)."""
    row = np.zeros(CAR_CONSTANTS)
    row[K_KBAR:K_C] = upper(effective_stiffness(params, nm))
    row[K_C:K_M] = damping_matrix(params).ravel()
    row[K_M:K_MODEL] = np.diag(mass_matrix(params))
    row[K_MODEL:K_MODEL + 10] = model_constants(params.as_record())
    return row


@njit(inline="always")
def lane_constants(blk, ln):
    """(kt, ct, md, c) of lane ln from the block's rows of per-car constants (rows
    ``B_CONST + K_*`` of :mod:`road_env.layout`), the tuples :func:`newmark_one` takes."""
    o = (B_CONST + K_KBAR) * LANES + ln
    kt = (blk[o], blk[o + LANES], blk[o + 2 * LANES], blk[o + 3 * LANES], blk[o + 4 * LANES],
          blk[o + 5 * LANES], blk[o + 6 * LANES], blk[o + 7 * LANES], blk[o + 8 * LANES],
          blk[o + 9 * LANES], blk[o + 10 * LANES], blk[o + 11 * LANES], blk[o + 12 * LANES],
          blk[o + 13 * LANES], blk[o + 14 * LANES])
    o = (B_CONST + K_C) * LANES + ln
    ct = (blk[o], blk[o + LANES], blk[o + 2 * LANES], blk[o + 3 * LANES], blk[o + 4 * LANES],
          blk[o + 5 * LANES], blk[o + 6 * LANES], blk[o + 7 * LANES], blk[o + 8 * LANES],
          blk[o + 9 * LANES], blk[o + 10 * LANES], blk[o + 11 * LANES], blk[o + 12 * LANES],
          blk[o + 13 * LANES], blk[o + 14 * LANES], blk[o + 15 * LANES],
          blk[o + 16 * LANES], blk[o + 17 * LANES], blk[o + 18 * LANES],
          blk[o + 19 * LANES], blk[o + 20 * LANES], blk[o + 21 * LANES],
          blk[o + 22 * LANES], blk[o + 23 * LANES], blk[o + 24 * LANES])
    o = (B_CONST + K_M) * LANES + ln
    md = (blk[o], blk[o + LANES], blk[o + 2 * LANES], blk[o + 3 * LANES], blk[o + 4 * LANES])
    o = (B_CONST + K_MODEL) * LANES + ln
    c = ModelConstants(blk[o], blk[o + LANES], blk[o + 2 * LANES], blk[o + 3 * LANES],
                       blk[o + 4 * LANES], blk[o + 5 * LANES], blk[o + 6 * LANES],
                       blk[o + 7 * LANES], blk[o + 8 * LANES], blk[o + 9 * LANES])
    return kt, ct, md, c


@njit(inline="always")
def _lane_state(blk, ln):
    """(X, V, A) of lane ln of a block, as tuples."""
    return ((blk[B_X * LANES + ln], blk[(B_X + 1) * LANES + ln],
             blk[(B_X + 2) * LANES + ln], blk[(B_X + 3) * LANES + ln],
             blk[(B_X + 4) * LANES + ln]),
            (blk[B_V * LANES + ln], blk[(B_V + 1) * LANES + ln],
             blk[(B_V + 2) * LANES + ln], blk[(B_V + 3) * LANES + ln],
             blk[(B_V + 4) * LANES + ln]),
            (blk[B_A * LANES + ln], blk[(B_A + 1) * LANES + ln],
             blk[(B_A + 2) * LANES + ln], blk[(B_A + 3) * LANES + ln],
             blk[(B_A + 4) * LANES + ln]))


@njit(cache=True, error_model="numpy")
def _lanes(blk, kt, ct, md, c, nm, tol, max_iter, per_car):
    """The common case of a step for every lane at once, branch-free so that it vectorizes:
    Newton converged at the predictor or after one correction. Lanes that need more (or
    fail) are marked B_FALLBACK and left unchanged; :func:`newmark_block` redoes them."""
    for ln in range(LANES):
        if per_car is not None:  # None (shared constants) is resolved at compile time
            kt, ct, md, c = lane_constants(blk, ln)
        x, v, a = _lane_state(blk, ln)
        h1 = blk[B_H1 * LANES + ln]
        h2 = blk[B_H2 * LANES + ln]
        live = blk[B_LIVE * LANES + ln] > 0.0
        f, xp = _newmark_rhs(x, v, a, h1, h2, blk[B_U1 * LANES + ln],
                             blk[B_U2 * LANES + ln], nm, md, ct, c)
        limit = _limit(tol, f)
        r, rmax, s1, s2, y1, y2 = _residual(kt, f, xp, h1, h2, c)
        done0 = rmax <= limit
        z, ok = _correction(kt, r, s1, s2, y1, y2, c)
        x1 = _add(xp, z)
        _, rmax1, _, _, _, _ = _residual(kt, f, x1, h1, h2, c)
        done1 = ok & (rmax1 <= limit) & (max_iter >= 1)
        xn = (xp[0] if done0 else x1[0], xp[1] if done0 else x1[1],
              xp[2] if done0 else x1[2], xp[3] if done0 else x1[3],
              xp[4] if done0 else x1[4])
        vn, an = _newmark_update(x, v, a, xn, nm)
        good = live & (done0 | done1)
        xs = xn if good else x
        vs = vn if good else v
        as_ = an if good else a
        blk[ln], blk[LANES + ln], blk[2 * LANES + ln] = xs[0], xs[1], xs[2]
        blk[3 * LANES + ln], blk[4 * LANES + ln] = xs[3], xs[4]
        blk[5 * LANES + ln], blk[6 * LANES + ln], blk[7 * LANES + ln] = vs[0], vs[1], vs[2]
        blk[8 * LANES + ln], blk[9 * LANES + ln] = vs[3], vs[4]
        blk[10 * LANES + ln], blk[11 * LANES + ln] = as_[0], as_[1]
        blk[12 * LANES + ln], blk[13 * LANES + ln] = as_[2], as_[3]
        blk[14 * LANES + ln] = as_[4]
        blk[B_ITERS * LANES + ln] = 0.0 if done0 else 1.0
        blk[B_STATUS * LANES + ln] = 0.0
        blk[B_FALLBACK * LANES + ln] = 1.0 if (live & ~good) else 0.0


@njit(cache=True, error_model="numpy")
def newmark_block(blk, kt, ct, md, c, nm, tol, max_iter, per_car):
    """Advance the live lanes of a block by one Newmark step (Eq. 10-14), in place.

    ``blk`` is a flat buffer of ``rows * LANES`` values (rows B_*): X, V, A, the road
    (B_H1, B_H2) and forces (B_U1, B_U2) at t_{i+1}, and B_LIVE (> 0 for the lanes to
    step). Writes B_ITERS and B_STATUS; a lane that fails keeps its state at t_i. The
    constants are ``upper(kbar)``, ``entries(cmat)``, diag(M) as a tuple,
    ``model_constants(p)`` and :func:`newmark_constants`, shared by the lanes; or, when
    ``per_car`` is not None, each lane's own from the block's rows of per-car constants
    (:func:`lane_constants`; the shared ones are then ignored). Every lane's result equals
    :func:`newmark_substep` on it, bit for bit: the vectorized common case is the same
    code, and the others are redone by the one-vehicle step.
    """
    n_live = 0
    for ln in range(LANES):
        n_live += blk[B_LIVE * LANES + ln] > 0.0
    # A block with few live lanes (the single environment) is cheaper lane by lane.
    if n_live > LANES // 4:
        _lanes(blk, kt, ct, md, c, nm, tol, max_iter, per_car)
    else:
        for ln in range(LANES):
            live = blk[B_LIVE * LANES + ln] > 0.0
            blk[B_FALLBACK * LANES + ln] = 1.0 if live else 0.0
    for ln in range(LANES):
        if blk[B_FALLBACK * LANES + ln] > 0.0:
            if per_car is not None:
                kt, ct, md, c = lane_constants(blk, ln)
            x, v, a = _lane_state(blk, ln)
            xn, vn, an, it, status = newmark_one(
                x, v, a, blk[B_H1 * LANES + ln], blk[B_H2 * LANES + ln],
                blk[B_U1 * LANES + ln], blk[B_U2 * LANES + ln], kt, ct, md, c, nm, tol,
                max_iter)
            for r in range(5):
                blk[(B_X + r) * LANES + ln] = xn[r]
                blk[(B_V + r) * LANES + ln] = vn[r]
                blk[(B_A + r) * LANES + ln] = an[r]
            blk[B_ITERS * LANES + ln] = it
            blk[B_STATUS * LANES + ln] = status
