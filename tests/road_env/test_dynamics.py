"""Physics against independent references: scipy's Radau, the generalized eigenproblem,
the analytic transfer function, and the energy of the undamped system."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy import linalg
from scipy.integrate import solve_ivp

from road_env import IntegratorSettings, NewtonConvergenceError, VehicleParams, simulate
from road_env.dynamics import (
    damping_matrix,
    entries,
    linear_state_space,
    mass_matrix,
    model_constants,
    nonlinear_force,
    nonlinear_jacobian,
    static_equilibrium,
    stiffness_matrix,
    upper,
)
from road_env.layout import (
    B_CONST,
    B_H1,
    B_H2,
    B_ITERS,
    B_LIVE,
    B_STATUS,
    B_U1,
    B_U2,
    B_X,
    BLOCK_ROWS,
    CAR_CONSTANTS,
    LANES,
    record,
)
from road_env.newmark import (
    car_constant_row,
    effective_stiffness,
    newmark_block,
    newmark_constants,
    newmark_substep,
    newmark_tuple,
)

# A strongly non-linear variant, so that the tests see the non-linear terms (with the paper's
# coefficients they change forces by well under 1 %).
STRONG = dataclasses.replace(VehicleParams.typical_passenger_car(), beta_1=5.0, beta_2=300.0,
                             beta_3=2.0)


def newton_forces(x: np.ndarray, v: np.ndarray, h: np.ndarray, hd: np.ndarray,
                  p: VehicleParams) -> np.ndarray:
    """Generalised forces from the force laws of Eq. 3-7 body by body (no matrices)."""
    z_d, z_b, phi, z_w1, z_w2 = x
    vd, vb, vphi, vw1, vw2 = v
    # Seat spring/damper between the driver and the seat mount z_s = z_b - l_s phi (Eq. 3).
    ds, dds = z_d - (z_b - p.l_s * phi), vd - (vb - p.l_s * vphi)
    f_seat = p.k_s * ds + p.b_s * dds  # pulls driver and mount together
    # Suspensions: dl_i = z_bi - z_wi (Eq. 1-2, 4-5).
    dl1, dl2 = z_b - p.l_1 * phi - z_w1, z_b + p.l_2 * phi - z_w2
    r1, r2 = vb - p.l_1 * vphi - vw1, vb + p.l_2 * vphi - vw2
    f1 = p.k_b1 * (dl1 + p.beta_1 * dl1**2 + p.beta_2 * dl1**3) + p.b_b1 * r1
    f2 = p.k_b2 * (dl2 + p.beta_1 * dl2**2 + p.beta_2 * dl2**3) + p.b_b2 * r2
    # Tyres (Eq. 6-7).
    t1, t2 = z_w1 - h[0], z_w2 - h[1]
    fw1 = p.k_w1 * (t1 + p.beta_3 * t1**2)
    fw2 = p.k_w2 * (t2 + p.beta_3 * t2**2)
    # Each spring force acts on both ends with opposite signs; the pitch moment of a vertical
    # force at x (forward positive) is -x * F with phi nose-up... mounts: z = z_b - x phi.
    return np.array([
        -f_seat,
        f_seat - f1 - f2,
        -p.l_s * f_seat + p.l_1 * f1 - p.l_2 * f2,
        f1 - fw1,
        f2 - fw2,
    ])


def reference_solution(p: VehicleParams, t: np.ndarray, road, road_rate, x0, v0):
    masses = np.array([p.m_d, p.m_b, p.J_b, p.m_w1, p.m_w2])

    def rhs(tt, y):
        x, v = y[:5], y[5:]
        return np.concatenate([v, newton_forces(x, v, road(tt), road_rate(tt), p) / masses])

    sol = solve_ivp(rhs, (t[0], t[-1]), np.concatenate([x0, v0]), method="Radau", t_eval=t,
                    rtol=1e-11, atol=1e-13)
    assert sol.success
    return sol.y[:5].T


def test_matrices_are_the_hessian_of_the_force_laws():
    p = VehicleParams()
    x0, v0, h = np.zeros(5), np.zeros(5), np.zeros(2)
    eps = 1e-7
    k_num = np.zeros((5, 5))
    c_num = np.zeros((5, 5))
    lin = dataclasses.replace(p, beta_1=0.0, beta_2=0.0, beta_3=0.0)
    for j in range(5):
        e = np.zeros(5)
        e[j] = eps
        k_num[:, j] = -(newton_forces(x0 + e, v0, h, h, lin) - newton_forces(x0 - e, v0, h, h,
                                                                              lin)) / (2 * eps)
        c_num[:, j] = -(newton_forces(x0, v0 + e, h, h, lin) - newton_forces(x0, v0 - e, h, h,
                                                                             lin)) / (2 * eps)
    np.testing.assert_allclose(stiffness_matrix(p), k_num, rtol=1e-6, atol=1e-3)
    np.testing.assert_allclose(damping_matrix(p), c_num, rtol=1e-6, atol=1e-6)
    assert np.allclose(mass_matrix(p), np.diag([90.0, 960.0, 500.0, 36.0, 36.0]))
    # docs/model.md entries, written out.
    k = stiffness_matrix(p)
    assert k[1, 2] == pytest.approx(-2000 * 0.3 - 16000 * 1.8 + 16000 * 0.8)
    assert k[2, 2] == pytest.approx(2000 * 0.09 + 16000 * 1.8**2 + 16000 * 0.8**2)
    assert k[3, 3] == pytest.approx(16000 + 1e5)


def test_nonlinear_force_and_jacobian_match_force_laws():
    rng = np.random.default_rng(1)
    x = rng.normal(scale=0.05, size=5)
    h = rng.normal(scale=0.02, size=2)
    lin = STRONG.linear()
    # F_NL = -(generalised force of the full laws) - K X + F(h) for the linear part.
    full = -newton_forces(x, np.zeros(5), h, h, STRONG)
    linear = -newton_forces(x, np.zeros(5), h, h, lin)
    np.testing.assert_allclose(nonlinear_force(x, h, STRONG), full - linear, rtol=1e-10,
                               atol=1e-9)
    eps = 1e-7
    jac = np.zeros((5, 5))
    for j in range(5):
        e = np.zeros(5)
        e[j] = eps
        jac[:, j] = (nonlinear_force(x + e, h, STRONG) - nonlinear_force(x - e, h, STRONG)) / (
            2 * eps)
    np.testing.assert_allclose(nonlinear_jacobian(x, h, STRONG), jac, rtol=1e-6, atol=1e-3)


def _smooth_road(amplitude=0.03, f1=1.3, f2=7.0):
    def road(t):
        base = amplitude * (np.sin(2 * np.pi * f1 * t) + 0.3 * np.sin(2 * np.pi * f2 * t))
        delayed = amplitude * (np.sin(2 * np.pi * f1 * (t - 0.13))
                               + 0.3 * np.sin(2 * np.pi * f2 * (t - 0.13)))
        return np.array([base, delayed])

    def rate(t):
        w1, w2 = 2 * np.pi * f1, 2 * np.pi * f2
        return amplitude * np.array([
            w1 * np.cos(w1 * t) + 0.3 * w2 * np.cos(w2 * t),
            w1 * np.cos(w1 * (t - 0.13)) + 0.3 * w2 * np.cos(w2 * (t - 0.13)),
        ])

    return road, rate


def _newmark(p, dt, duration, road):
    t = np.arange(round(duration / dt) + 1) * dt
    h = road(t)
    return t, simulate(h[0], h[1], dt, params=p, initial_state=(np.zeros(5), np.zeros(5)))


@pytest.fixture(scope="module")
def radau():
    """Radau reference of the strongly non-linear car on a smooth road, on a 0.5 ms grid."""
    road, rate = _smooth_road()
    t = np.arange(4001) * 5e-4
    return t, reference_solution(STRONG, t, road, rate, np.zeros(5), np.zeros(5))


def test_newmark_matches_radau_on_the_nonlinear_model(radau):
    t, ref = radau
    road, _ = _smooth_road()
    _, res = _newmark(STRONG, 5e-4, 2.0, road)
    err = np.abs(res.displacement - ref).max(axis=0)
    scale = np.abs(ref).max(axis=0)
    assert np.all(err <= 1e-3 * scale), (err, scale)
    # The non-linear terms matter in this case: the linear model is far off.
    _, lin = _newmark(STRONG.linear(), 5e-4, 2.0, road)
    assert np.abs(lin.displacement - ref).max() > 20 * err.max()


def test_newmark_is_second_order(radau):
    t, ref = radau
    road, _ = _smooth_road()
    errors = []
    for stride in (8, 4, 2):
        _, res = _newmark(STRONG, 5e-4 * stride, 2.0, road)
        errors.append(np.abs(res.displacement - ref[::stride]).max())
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all((ratios > 3.5) & (ratios < 4.5)), (errors, ratios)


def _energy(res, p):
    x, v = res.displacement, res.velocity
    m = np.array([p.m_d, p.m_b, p.J_b, p.m_w1, p.m_w2])
    kin = 0.5 * (m * v**2).sum(axis=1)
    ds = x[:, 0] - (x[:, 1] - p.l_s * x[:, 2])
    dl1 = x[:, 1] - p.l_1 * x[:, 2] - x[:, 3]
    dl2 = x[:, 1] + p.l_2 * x[:, 2] - x[:, 4]
    t1, t2 = x[:, 3] - res.road[:, 0], x[:, 4] - res.road[:, 1]

    def spring(k, d, b1, b2):
        return k * (d**2 / 2 + b1 * d**3 / 3 + b2 * d**4 / 4)

    pot = (0.5 * p.k_s * ds**2 + spring(p.k_b1, dl1, p.beta_1, p.beta_2)
           + spring(p.k_b2, dl2, p.beta_1, p.beta_2) + spring(p.k_w1, t1, p.beta_3, 0)
           + spring(p.k_w2, t2, p.beta_3, 0))
    return kin + pot


@pytest.mark.parametrize("nonlinear", [False, True])
def test_undamped_free_vibration_conserves_energy(nonlinear):
    base = dataclasses.replace(VehicleParams(), b_b1=0.0, b_b2=0.0, b_s=0.0)
    p = dataclasses.replace(STRONG, b_b1=0.0, b_b2=0.0, b_s=0.0) if nonlinear else base.linear()
    n = 20001
    x0 = np.array([0.02, 0.03, 0.01, -0.01, 0.015])
    res = simulate(np.zeros(n), np.zeros(n), 1e-3, params=p, initial_state=(x0, np.zeros(5)))
    e = _energy(res, p)
    drift = np.abs(e - e[0]).max() / e[0]
    # The trapezoidal rule conserves the energy of a linear system exactly; with the
    # non-linear springs the error stays small and bounded.
    assert drift < (1e-9 if not nonlinear else 2e-3), drift


def test_eigenfrequencies_of_free_vibration_match_eigh():
    p = dataclasses.replace(VehicleParams(), b_b1=0.0, b_b2=0.0, b_s=0.0).linear()
    w2, modes = linalg.eigh(stiffness_matrix(p), mass_matrix(p))
    f_eig = np.sqrt(w2) / (2 * np.pi)
    dt, n = 5e-4, 2**18
    x0 = modes @ np.ones(5) * 0.01  # every mode excited
    res = simulate(np.zeros(n), np.zeros(n), dt, params=p, initial_state=(x0, np.zeros(5)))
    sig = res.displacement @ np.linalg.inv(modes).T  # modal coordinates
    freqs = np.fft.rfftfreq(n, dt)
    for j, f in enumerate(f_eig):
        spec = np.abs(np.fft.rfft(sig[:, j] * np.hanning(n)))
        peak = freqs[np.argmax(spec)]
        # Newmark's period elongation at this dt is far below the frequency resolution.
        assert abs(peak - f) <= 2 * freqs[1] + 1e-3 * f, (j, peak, f)
    assert 0.5 < f_eig.min() < 1.5  # body/seat modes near 1 Hz, wheel hop near 9 Hz
    assert 8.0 < f_eig.max() < 10.5


def test_frequency_response_matches_analytic_transfer_function():
    p = VehicleParams.typical_passenger_car().linear()
    a, bu, bh = linear_state_space(p)
    dt = 5e-4
    for f in (0.7, 2.0, 6.0, 11.0):
        w = 2 * np.pi * f
        # Analytic: X = (K - w^2 M + j w C)^-1 F, road on the front wheel only.
        dyn = stiffness_matrix(p) - w**2 * mass_matrix(p) + 1j * w * damping_matrix(p)
        x_hat = np.linalg.solve(dyn, np.array([0, 0, 0, p.k_w1, 0.0]))
        acc_seat = -(w**2) * x_hat[0]
        duration = 40.0
        t = np.arange(round(duration / dt) + 1) * dt
        h = 0.005 * np.sin(w * t)
        res = simulate(h, np.zeros_like(h), dt, params=p)
        tail = t > duration - 10.0
        basis = np.stack([np.sin(w * t[tail]), np.cos(w * t[tail])], axis=1)
        coef, *_ = np.linalg.lstsq(basis, res.acceleration[tail, 0], rcond=None)
        amp = np.hypot(*coef)
        assert amp == pytest.approx(0.005 * abs(acc_seat), rel=5e-3), f
    # The state-space model gives the same analytic response: C (jw I - A)^-1 B.
    w = 2 * np.pi * 2.0
    resp = np.linalg.solve(1j * w * np.eye(10) - a, bh[:, 0])[0]
    dyn = stiffness_matrix(p) - w**2 * mass_matrix(p) + 1j * w * damping_matrix(p)
    assert resp == pytest.approx(np.linalg.solve(dyn, [0, 0, 0, p.k_w1, 0])[0], rel=1e-9)


def test_damping_ratios_stated_in_the_docstrings():
    def body_bounce_zeta(p):
        a, _, _ = linear_state_space(p)
        lam = np.linalg.eigvals(a)
        lam = lam[lam.imag > 0]
        f = np.abs(lam) / (2 * np.pi)
        zeta = -lam.real / np.abs(lam)
        # The body modes are the ones between 0.7 and 2 Hz that are not the seat.
        return zeta[(f > 0.7) & (f < 2.0)]

    assert np.all(np.abs(body_bounce_zeta(VehicleParams.paper()) - 0.02) < 0.01)
    typical = body_bounce_zeta(VehicleParams.typical_passenger_car())
    assert typical.max() > 0.2


def test_static_equilibrium_and_consistent_start():
    p = STRONG
    h = np.array([0.03, -0.02])
    x = static_equilibrium(h, p, u=np.array([200.0, -100.0]))
    from road_env.dynamics import input_force

    resid = stiffness_matrix(p) @ x + nonlinear_force(x, h, p) - input_force(h, [200, -100], p)
    assert np.abs(resid).max() < 1e-6
    n = 200
    res = simulate(np.full(n, h[0]), np.full(n, h[1]), 1e-3, params=p,
                   force=np.tile([200.0, -100.0], (n, 1)))
    # Started in equilibrium: nothing moves, and there is no spurious oscillation.
    assert np.abs(res.acceleration).max() < 1e-6
    assert np.abs(res.displacement - x).max() < 1e-10


def test_actuator_sign_convention():
    n = 3001
    force = np.zeros((n, 2))
    force[1:] = 500.0
    p = VehicleParams().linear()
    res = simulate(np.zeros(n), np.zeros(n), 1e-3, params=p, force=force)
    # Positive force pushes the body up and the wheels down.
    assert res.acceleration[1, 1] > 0 and res.acceleration[1, 3] < 0
    # Statically the force is internal: the springs carry it, the tyres do not.
    x = static_equilibrium(np.zeros(2), p, u=np.array([500.0, 500.0]))
    assert x[3] == pytest.approx(0.0, abs=1e-12) and x[4] == pytest.approx(0.0, abs=1e-12)
    assert x[1] - p.l_1 * x[2] - x[3] == pytest.approx(500.0 / p.k_b1, rel=1e-9)


def test_sensors_are_the_mount_kinematics():
    road, _ = _smooth_road()
    t, res = _newmark(VehicleParams(), 1e-3, 1.0, road)
    s = res.sensors()
    p = VehicleParams()
    x, a = res.displacement, res.acceleration
    np.testing.assert_allclose(s["suspension_deflection"][:, 0], x[:, 1] - p.l_1 * x[:, 2]
                               - x[:, 3])
    np.testing.assert_allclose(s["body_acceleration"][:, 1], a[:, 1] + p.l_2 * a[:, 2])
    np.testing.assert_allclose(s["seat_acceleration"], a[:, 0])
    np.testing.assert_allclose(s["wheel_acceleration"], a[:, 3:5])
    assert {k: v.shape for k, v in s.items()} == {
        "suspension_deflection": (t.size, 2), "suspension_rate": (t.size, 2),
        "body_acceleration": (t.size, 2), "seat_acceleration": (t.size,),
        "wheel_acceleration": (t.size, 2)}


def test_newton_failure_is_an_exception():
    road, _ = _smooth_road(amplitude=0.05)
    h = road(np.arange(2000) * 1e-3)
    # A tolerance below round-off cannot be met: the failure must be loud, not silent.
    with pytest.raises(NewtonConvergenceError, match="did not converge"):
        simulate(h[0], h[1], 1e-3, params=STRONG,
                 integrator=IntegratorSettings(max_iter=3, tol=1e-18))


def test_newton_iteration_count_is_reported():
    road, _ = _smooth_road(amplitude=0.05)
    _, lin = _newmark(STRONG.linear(), 1e-2, 2.0, road)
    _, res = _newmark(STRONG, 1e-2, 2.0, road)
    assert res.newton_iterations[0] == 0 and lin.newton_iterations[0] == 0
    # Linear: one correction solves the step exactly; non-linear: Newton needs more.
    assert np.all(lin.newton_iterations[1:] == 1)
    assert res.newton_iterations[1:].min() >= 2


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [("m_b", -1.0, "m_b must be positive"), ("k_w1", float("nan"), "k_w1 must be finite"),
     ("b_s", -0.1, "b_s must be non-negative"), ("l_s", 0.0, "l_s must be positive"),
     ("J_b", float("inf"), "J_b must be finite")],
)
def test_vehicle_params_validation(field, value, match):
    with pytest.raises(ValueError, match=match):
        VehicleParams(**{field: value})


def test_vehicle_params_frozen_and_typed():
    p = VehicleParams()
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.m_b = 1.0  # type: ignore[misc]
    with pytest.raises(TypeError, match="m_b"):
        VehicleParams(m_b="heavy")  # type: ignore[arg-type]
    assert VehicleParams.paper() == p and p.l_s == 0.3 and p.wheelbase == pytest.approx(2.6)
    assert set(VehicleParams.field_docs()) == {
        "m_d", "m_b", "J_b", "m_w1", "m_w2", "k_b1", "k_b2", "k_w1", "k_w2", "b_b1", "b_b2",
        "k_s", "b_s", "l_1", "l_2", "l_s", "beta_1", "beta_2", "beta_3"}


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [({"road_front": np.zeros(10), "road_rear": np.zeros(9)}, "same length"),
     ({"road_front": np.array([0.0, np.nan, 0.0]), "road_rear": np.zeros(3)},
      "road_front must be finite"),
     ({"dt": 0.0}, "dt must be positive"), ({"dt": -1e-3}, "dt must be positive"),
     ({"force": np.zeros((10, 3))}, "force must have shape"),
     ({"force": np.full((10, 2), np.nan)}, "force must be finite")],
)
def test_simulate_rejects_bad_input(kwargs, match):
    args = {"road_front": np.zeros(10), "road_rear": np.zeros(10), "dt": 1e-3, **kwargs}
    with pytest.raises(ValueError, match=match):
        simulate(**args)


@pytest.mark.parametrize(("kwargs", "match"), [({"gamma": 0.4}, "gamma"), ({"beta": 0.1}, "beta"),
                                               ({"tol": 0.0}, "tol"), ({"max_iter": 0},
                                                                         "max_iter")])
def test_integrator_settings_validation(kwargs, match):
    with pytest.raises(ValueError, match=match):
        IntegratorSettings(**kwargs)


@pytest.mark.parametrize("per_car", [False, True])
@pytest.mark.parametrize("n_live", [1, LANES // 2, LANES])
def test_newmark_block_equals_newmark_substep_bit_for_bit(n_live, per_car):
    """The LANES-wide step (the environments') is the one-vehicle step (simulate's), lane by
    lane, whichever path a lane takes: converged at once, after several Newton iterations,
    or failed (state kept); idle lanes are not touched. With per-car constants each lane
    is the one-vehicle step of its own vehicle."""
    p = STRONG
    pa = p.as_record()
    nm = newmark_constants(1e-3)
    mdiag = np.diag(mass_matrix(p)).copy()
    cmat = damping_matrix(p)
    kbar = effective_stiffness(p, nm)
    consts = (upper(kbar), entries(cmat), tuple(mdiag), model_constants(pa), nm)
    cars = [p] * LANES
    if per_car:
        cars = [dataclasses.replace(p, m_b=p.m_b * (1 + 0.05 * ln), k_w1=p.k_w1 * (1 - 0.03 * ln),
                                    b_b2=p.b_b2 * (1 + 0.1 * ln), m_d=p.m_d + ln)
                for ln in range(LANES)]
    rng = np.random.default_rng(3)
    blk = np.zeros(BLOCK_ROWS * LANES)
    rows = blk.reshape(BLOCK_ROWS, LANES)
    state = rng.normal(scale=[0.01] * 5 + [0.1] * 5 + [1.0] * 5, size=(LANES, 15))
    road = rng.normal(scale=0.01, size=(LANES, 2))
    force = rng.normal(scale=500.0, size=(LANES, 2))
    road[1] = (0.4, -0.3)  # a jump that needs several Newton iterations
    road[2, 0] = np.nan  # a non-finite input: the step fails and keeps the state
    rows[B_X:B_X + 15] = state.T
    rows[B_H1], rows[B_H2] = road.T
    rows[B_U1], rows[B_U2] = force.T
    rows[B_LIVE] = np.arange(LANES) < n_live
    if per_car:
        rows[B_CONST:B_CONST + CAR_CONSTANTS] = np.array([car_constant_row(q, nm)
                                                          for q in cars]).T
    max_iter = 4
    # per_car: None selects the shared constants (at compile time), anything else the rows.
    newmark_block(blk, *consts[:4], consts[4], 1e-10, max_iter, True if per_car else None)
    statuses = set()
    for ln in range(LANES):
        x, v, a = state[ln, :5].copy(), state[ln, 5:10].copy(), state[ln, 10:].copy()
        q = cars[ln]
        if ln < n_live:
            it, st = newmark_substep(x, v, a, road[ln, 0], road[ln, 1], force[ln, 0],
                                     force[ln, 1], q.as_record(), np.diag(mass_matrix(q)).copy(),
                                     damping_matrix(q), effective_stiffness(q, nm), record(nm),
                                     1e-10, max_iter)
            assert rows[B_ITERS, ln] == it and rows[B_STATUS, ln] == st
            statuses.add((min(it, 2), st))
        np.testing.assert_array_equal(rows[B_X:B_X + 15, ln], np.r_[x, v, a])
    if n_live == LANES:  # every path was taken
        assert {(1, 0), (2, 0)} <= statuses and any(st != 0 for _, st in statuses)


def test_the_records_of_the_compiled_code_carry_the_named_values():
    nm = newmark_constants(2e-3, 0.6, 0.3)
    assert newmark_tuple(record(nm)) == nm
    p = STRONG
    c = model_constants(p.as_record())
    assert (c.l_1, c.l_2, c.k_b1, c.k_b2, c.k_w1, c.k_w2) == (
        p.l_1, p.l_2, p.k_b1, p.k_b2, p.k_w1, p.k_w2)
    assert (c.beta_1, c.beta_2, c.q_1, c.q_2) == (
        p.beta_1, p.beta_2, p.k_w1 * p.beta_3, p.k_w2 * p.beta_3)


# ------------------------------------------------------------------ semi-active dampers
@pytest.mark.parametrize(("road_class", "speed"), [("A", 10.0), ("C", 20.0), ("E", 30.0)])
def test_semi_active_dampers_never_inject_energy(road_class, speed):
    from road_env.vector_env import HalfCarVectorEnv

    n, lo, hi = 4, 500.0, 4000.0
    venv = HalfCarVectorEnv(num_envs=n, actuation="semi_active", road_class=road_class,
                            speed=speed, damper_min=lo, damper_max=hi, actuator_tau=0.01)
    venv.reset(seed=7)
    rng = np.random.default_rng(1)
    powers = []
    for _ in range(300):
        _, _, te, _, info = venv.step(rng.uniform(-1.5, 1.5, (n, 2)))
        assert not te.any()
        powers.append(info["actuator_power"])
        coef = venv.core.damper_coefficient
        assert np.all((coef >= lo) & (coef <= hi))
    powers = np.array(powers)
    assert np.all(powers <= 0.0)
    assert np.all(powers.mean(axis=0) < 0.0)  # the dampers do work


def _semi_active_free_vibration(sim_dt, tau=0.0, steps=200):
    """Free vibration of the undamped linear car on a flat road with semi-active dampers
    under random commands: the energy (kinetic + springs, written here) at each control step
    and the damper work, the sum of the reported mean power times control_dt."""
    from gymnasium.utils import seeding

    from road_env.config import HalfCarConfig
    from road_env.core import HalfCarCore
    from road_env.simulation import consistent_acceleration

    p = dataclasses.replace(VehicleParams(), b_b1=0.0, b_b2=0.0, b_s=0.0).linear()
    cfg = HalfCarConfig(params=p, actuation="semi_active", episode_seconds=steps * 0.01,
                        sim_dt=sim_dt, actuator_tau=tau)
    core = HalfCarCore(cfg, 1)
    core.reset([0], [seeding.np_random(0)[0]], [core.check_options(None)])
    core.road[:] = 0.0
    x0 = np.array([0.02, 0.03, 0.01, -0.01, 0.015])
    core.displacement[0] = x0
    core.velocity[0] = 0.0
    core.acceleration[0] = consistent_acceleration(x0, np.zeros(5), np.zeros(2), np.zeros(2), p)
    m = np.array([p.m_d, p.m_b, p.J_b, p.m_w1, p.m_w2])

    def energy():
        x, v = core.displacement[0], core.velocity[0]
        ds = x[0] - (x[1] - p.l_s * x[2])
        dl1 = x[1] - p.l_1 * x[2] - x[3]
        dl2 = x[1] + p.l_2 * x[2] - x[4]
        return 0.5 * (m * v**2).sum() + 0.5 * (p.k_s * ds**2 + p.k_b1 * dl1**2
                                               + p.k_b2 * dl2**2 + p.k_w1 * x[3]**2
                                               + p.k_w2 * x[4]**2)

    rng = np.random.default_rng(0)
    e, w = [energy()], [0.0]
    for _ in range(steps):
        core.step(rng.uniform(-1, 1, (1, 2)), core.all_active)
        e.append(energy())
        w.append(w[-1] + core.power[0] * cfg.control_dt)
    return np.array(e), np.array(w)


def test_semi_active_energy_balance():
    # The energy only falls, and what the dampers dissipate is what it loses; the balance
    # error is that of the force held over each substep, first order in sim_dt.
    errors = []
    for dt in (1e-3, 5e-4):
        e, w = _semi_active_free_vibration(dt)
        assert np.all(np.diff(e) < 0.0)
        assert e[-1] < 0.1 * e[0]
        errors.append(np.abs(e - e[0] - w).max() / (e[0] - e[-1]))
    assert errors[0] < 0.04, errors
    assert 1.7 < errors[0] / errors[1] < 2.4, errors
    e, w = _semi_active_free_vibration(1e-3, tau=0.02)  # the lagged coefficient
    assert np.all(np.diff(e) < 0.0)
    assert np.abs(e - e[0] - w).max() / (e[0] - e[-1]) < 0.04


def test_the_layout_counts_match_what_they_count():
    from road_env import layout
    from road_env.dynamics import ModelConstants
    from road_env.reward import REWARD_TERMS

    assert layout.N_MODEL_CONSTANTS == len(ModelConstants._fields)
    assert layout.N_ACCUMULATED == len(REWARD_TERMS) - 1  # all but termination
    # The block's X, V, A rows line up with the state's columns (the step copies them).
    assert layout.B_X == layout.STATE_X == 0 and layout.B_A + layout.N_DOF == layout.STATE_U


def test_the_batch_forms_are_the_single_state_forms_row_by_row():
    """static_equilibrium, consistent_acceleration, nonlinear_force and input_force on k
    rows give, to the bit, what they give on each row alone (the reset solves a batch)."""
    from road_env.dynamics import input_force
    from road_env.simulation import consistent_acceleration

    p = VehicleParams()
    rng = np.random.default_rng(3)
    h = rng.normal(0.0, 0.05, (7, 2))
    u = rng.normal(0.0, 300.0, (7, 2))
    v = rng.normal(0.0, 0.1, (7, 5))
    x = static_equilibrium(h, p, u=u)
    acc = consistent_acceleration(x, v, h, u, p)
    assert x.shape == acc.shape == (7, 5)
    for r in range(7):
        np.testing.assert_array_equal(x[r], static_equilibrium(h[r], p, u=u[r]))
        np.testing.assert_array_equal(acc[r], consistent_acceleration(x[r], v[r], h[r], u[r], p))
        np.testing.assert_array_equal(nonlinear_force(x, h, p)[r], nonlinear_force(x[r], h[r], p))
        np.testing.assert_array_equal(input_force(h, u, p)[r], input_force(h[r], u[r], p))
    with pytest.raises(NewtonConvergenceError, match=r"h=\[nan, 0.0\], u=\[0.0, 0.0\]"):
        static_equilibrium(np.array([[0.0, 0.0], [np.nan, 0.0]]), p)  # names the bad row
