"""Open-loop simulation of the half car over given road profiles, and the car's sensors."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from road_env.dynamics import (
    STATUS_NEWTON_FAILED,
    STATUS_OK,
    NewtonConvergenceError,
    as_rows,
    damping_matrix,
    entries,
    input_force,
    mass_matrix,
    model_constants,
    mounts,
    nonlinear_force,
    static_equilibrium,
    stiffness_matrix,
    tyre_force_rows,
    upper,
)
from road_env.layout import record
from road_env.newmark import (
    IntegratorSettings,
    effective_stiffness,
    newmark_constants,
    newmark_one,
    newmark_tuple,
)
from road_env.params import VehicleParams
from road_env.validation import check_positive, check_signal

__all__ = ["simulate", "SimulationResult", "SENSOR_CHANNELS", "sensor_row", "sensor_rows",
           "consistent_acceleration", "tyre_force"]

# Channels of sensor_row, in order (units: m, m/s, m/s^2).
SENSOR_CHANNELS = (
    "suspension_deflection_front",  # dl_1 = z_b1 - z_w1 (m), positive = extension
    "suspension_deflection_rear",  # dl_2 = z_b2 - z_w2 (m)
    "suspension_rate_front",  # d/dt dl_1 (m/s)
    "suspension_rate_rear",  # d/dt dl_2 (m/s)
    "body_acceleration_front",  # z_b1'' at the front mount (m/s^2)
    "body_acceleration_rear",  # z_b2'' at the rear mount (m/s^2)
    "seat_acceleration",  # z_d'' (m/s^2)
    "wheel_acceleration_front",  # z_w1'' (m/s^2)
    "wheel_acceleration_rear",  # z_w2'' (m/s^2)
)


@njit(inline="always")
def sensor_values(x1, x2, x3, x4, v1, v2, v3, v4, a0, a1, a2, a3, a4, l1, l2):
    """What the car measures (the channels of :data:`SENSOR_CHANNELS`, a 9-tuple) from the
    displacements ``x1..x4``, velocities ``v1..v4`` and accelerations ``a0..a4`` of one state
    (:data:`road_env.layout.DOF` order; Eq. 1-2 for the mounts)."""
    m1, m2 = mounts(x1, x2, l1, l2)
    r1, r2 = mounts(v1, v2, l1, l2)
    g1, g2 = mounts(a1, a2, l1, l2)
    return m1 - x3, m2 - x4, r1 - v3, r2 - v4, g1, g2, a0, a3, a4


@njit(cache=True)
def sensor_row(x, v, a, l1, l2, out):
    """:func:`sensor_values` of one state (x, v, a: (5,)), into out (9,)."""
    vals = sensor_values(x[1], x[2], x[3], x[4], v[1], v[2], v[3], v[4], a[0], a[1], a[2],
                         a[3], a[4], l1, l2)
    for c in range(len(vals)):
        out[c] = vals[c]


@njit(cache=True)
def sensor_rows(xs, vs, accs, l1, l2):
    """:func:`sensor_row` for every row of (n, 5) histories; returns (n, 9)."""
    n = xs.shape[0]
    out = np.empty((n, 9))
    for k in range(n):
        sensor_row(xs[k], vs[k], accs[k], l1, l2, out[k])
    return out


@njit(cache=True)
def _simulate_kernel(xs, vs, accs, road, force, p, mdiag, cmat, kbar, nm, tol, max_iter, iters):
    """Rows 1.. of xs, vs, accs from row 0 by the one-vehicle Newmark-Newton step (the step
    of :func:`road_env.newmark.newmark_substep`, its constants unpacked once)."""
    n = xs.shape[0]
    kt = upper(kbar)
    ct = entries(cmat)
    md = (mdiag[0], mdiag[1], mdiag[2], mdiag[3], mdiag[4])
    c = model_constants(p)
    nmt = newmark_tuple(nm)
    x = (xs[0, 0], xs[0, 1], xs[0, 2], xs[0, 3], xs[0, 4])
    v = (vs[0, 0], vs[0, 1], vs[0, 2], vs[0, 3], vs[0, 4])
    a = (accs[0, 0], accs[0, 1], accs[0, 2], accs[0, 3], accs[0, 4])
    for k in range(n - 1):
        x, v, a, it, status = newmark_one(x, v, a, road[k + 1, 0], road[k + 1, 1],
                                          force[k + 1, 0], force[k + 1, 1], kt, ct, md, c,
                                          nmt, tol, max_iter)
        iters[k + 1] = it
        if status != STATUS_OK:
            return status, k + 1
        for r in range(5):
            xs[k + 1, r] = x[r]
            vs[k + 1, r] = v[r]
            accs[k + 1, r] = a[r]
    return STATUS_OK, n


def consistent_acceleration(
    x: np.ndarray, v: np.ndarray, h: np.ndarray, u: np.ndarray, params: VehicleParams
) -> np.ndarray:
    """A = M^-1 (F(h, u) - C V - K X - F_NL(X, h)): the acceleration Eq. 9 gives at (X, V);
    shape (5,), or (k, 5) for k rows of x, v (k, 5) and h, u (k, 2)."""
    xs, single = as_rows(x, 5)
    vs = as_rows(v, 5, len(xs))[0]
    hs = as_rows(h, 2, len(xs))[0]
    cmat, kmat = damping_matrix(params), stiffness_matrix(params)
    # Row by row: each row's products are those of the one-row call, to the bit (a matrix
    # product of all rows at once sums in another order).
    cv = np.array([cmat @ row for row in vs]).reshape(-1, 5)
    kx = np.array([kmat @ row for row in xs]).reshape(-1, 5)
    rhs = input_force(hs, u, params) - cv - kx - nonlinear_force(xs, hs, params)
    acc = rhs / np.diag(mass_matrix(params))
    return acc[0] if single else acc


@dataclass(frozen=True)
class SimulationResult:
    """Result of :func:`simulate`.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Time (s), ``t[k] = k dt``.
    displacement, velocity, acceleration : ndarray, shape (n, 5)
        States in the order ``[z_d, z_b, phi_b, z_w1, z_w2]`` (m, rad and derivatives).
    road : ndarray, shape (n, 2)
        Road elevation under the front and rear wheel (m).
    force : ndarray, shape (n, 2)
        Actuator force (N).
    newton_iterations : ndarray, shape (n,)
        Newton corrections per step (0 for sample 0).
    params : VehicleParams
    dt : float
    """

    t: np.ndarray
    displacement: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    road: np.ndarray
    force: np.ndarray
    newton_iterations: np.ndarray
    params: VehicleParams
    dt: float

    def sensors(self) -> dict[str, np.ndarray]:
        """What a car can measure.

        Returns
        -------
        dict
            ``suspension_deflection`` (n, 2) m, ``z_bi - z_wi`` at the front and rear mount
            (positive = extension); ``suspension_rate`` (n, 2) m/s, its derivative;
            ``wheel_acceleration`` (n, 2) m/s^2; ``body_acceleration`` (n, 2) m/s^2, vertical,
            at the front and rear mounts; ``seat_acceleration`` (n,) m/s^2.
        """
        s = sensor_rows(
            self.displacement, self.velocity, self.acceleration, self.params.l_1, self.params.l_2
        )
        return {
            "suspension_deflection": s[:, 0:2].copy(),
            "suspension_rate": s[:, 2:4].copy(),
            "body_acceleration": s[:, 4:6].copy(),
            "seat_acceleration": s[:, 6].copy(),
            "wheel_acceleration": s[:, 7:9].copy(),
        }

    def tyre_force(self) -> np.ndarray:
        """Dynamic tyre force ``F_wi`` of Eq. 6-7 (N, compression positive), shape (n, 2)."""
        return tyre_force(self.displacement, self.road, self.params)


def tyre_force(displacement: np.ndarray, road: np.ndarray, params: VehicleParams
               ) -> np.ndarray:
    """Dynamic tyre force ``F_wi`` of Eq. 6-7 (N, compression positive), shape (n, 2).

    ``displacement`` (n, 5) states, ``road`` (n, 2) road under both wheels (m).
    """
    return tyre_force_rows(np.ascontiguousarray(displacement, dtype=np.float64),
                           np.ascontiguousarray(road, dtype=np.float64), params.as_record())


def simulate(
    road_front: np.ndarray,
    road_rear: np.ndarray,
    dt: float,
    params: VehicleParams | None = None,
    force: np.ndarray | None = None,
    integrator: IntegratorSettings | None = None,
    initial_state: tuple[np.ndarray, np.ndarray] | None = None,
) -> SimulationResult:
    """Simulate the half car open loop over given road profiles (Newmark-Newton, Eq. 10-14).

    The vehicle starts at the static equilibrium on the initial road elevations (under the
    initial actuator force) with zero velocity and the acceleration that Eq. 9 gives there,
    so the average-acceleration rule, which has no numerical damping, starts without a
    spurious oscillation. Sample 0 is that initial state.

    Parameters
    ----------
    road_front, road_rear : array_like, shape (n,)
        Road elevation (m) under the front and rear wheel at ``t = k dt``; build the rear one
        with :func:`road_env.road.rear_wheel_profile`.
    dt : float
        Time step (s), positive.
    params : VehicleParams, optional
        Vehicle; the paper's by default.
    force : array_like, shape (n, 2), optional
        Actuator force (N) at the front and rear suspension at each sample.
    integrator : IntegratorSettings, optional
        Newmark gamma/beta and Newton tolerance and cap.
    initial_state : (array_like, array_like), optional
        Initial displacement and velocity, each (5,), instead of the static equilibrium at
        rest (for free-vibration studies); the initial acceleration is still the consistent
        one.

    Returns
    -------
    SimulationResult

    Raises
    ------
    ValueError
        Bad arguments (shapes, NaN, dt).
    NewtonConvergenceError
        Newton-Raphson failed to converge, or the state became non-finite.
    """
    params = VehicleParams() if params is None else params
    if not isinstance(params, VehicleParams):
        raise TypeError(f"params must be a VehicleParams, got {type(params).__name__}")
    integrator = IntegratorSettings() if integrator is None else integrator
    dt = check_positive("dt", dt)
    front = check_signal("road_front", road_front)
    rear = check_signal("road_rear", road_rear)
    if front.shape != rear.shape:
        raise ValueError(
            f"road_front and road_rear must have the same length, got {front.shape[0]} and "
            f"{rear.shape[0]}"
        )
    n = front.shape[0]
    if n < 2:
        raise ValueError(f"road_front must have at least 2 samples, got {n}")
    if force is None:
        u = np.zeros((n, 2))
    else:
        u = np.asarray(force, dtype=np.float64)
        if u.shape != (n, 2):
            raise ValueError(f"force must have shape (n, 2) = ({n}, 2), got {u.shape}")
        if not np.all(np.isfinite(u)):
            raise ValueError("force must be finite, got NaN or inf")
    road = np.ascontiguousarray(np.stack([front, rear], axis=1))
    u = np.ascontiguousarray(u)
    nm = newmark_constants(dt, integrator.gamma, integrator.beta)
    xs = np.zeros((n, 5))
    vs = np.zeros((n, 5))
    accs = np.zeros((n, 5))
    if initial_state is None:
        xs[0] = static_equilibrium(road[0], params, u[0])
    else:
        if not isinstance(initial_state, (tuple, list)) or len(initial_state) != 2:
            raise ValueError("initial_state must be a pair (displacement, velocity)")
        for name, value, row in (("displacement", initial_state[0], xs),
                                 ("velocity", initial_state[1], vs)):
            arr = np.asarray(value, dtype=np.float64)
            if arr.shape != (5,) or not np.all(np.isfinite(arr)):
                raise ValueError(
                    f"initial_state {name} must be 5 finite values, got {arr.tolist()}")
            row[0] = arr
    accs[0] = consistent_acceleration(xs[0], vs[0], road[0], u[0], params)
    iters = np.zeros(n, dtype=np.int64)
    status, k = _simulate_kernel(
        xs, vs, accs, road, u, params.as_record(), np.diag(mass_matrix(params)).copy(),
        damping_matrix(params), effective_stiffness(params, nm), record(nm), integrator.tol,
        integrator.max_iter, iters,
    )
    if status != STATUS_OK:
        why = "did not converge" if status == STATUS_NEWTON_FAILED else "gave a non-finite state"
        raise NewtonConvergenceError(
            f"Newton-Raphson {why} at step {k} (t = {k * dt:.6g} s) within "
            f"{integrator.max_iter} iterations (tol={integrator.tol}); try a smaller dt"
        )
    return SimulationResult(
        t=np.arange(n) * dt, displacement=xs, velocity=vs, acceleration=accs, road=road,
        force=u, newton_iterations=iters, params=params, dt=dt,
    )
