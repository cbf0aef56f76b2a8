"""The compiled kernel of :class:`estimators.online.OnlineRoadEstimator`: its settings
record, the per-member state structure, the small solves of the body, delay and
candidate-lag fits, and :func:`_update_kernel`, T samples per member over a batch.

The method (what each fit solves and why) is described in :mod:`estimators.online`; this
module holds only what runs compiled. Allocation free per sample; every array is the
estimator's own, passed as one numba structure (:data:`_STATE_FIELDS`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit
from numba.experimental import structref
from numpy.typing import NDArray
from scipy.signal import bilinear

from road_env.layout import ArrayStructType, record_reader
from road_env.sos import sos_section, sos_step_at

from ._checks import check_batch
from .history import blend_reference, lagrange4, preview_from_history, ring_row

N_SENSORS = 9
N_BODY = 11  # body-fit regressors: dl1, dl2, r1, r2, u1, u2, seat, dl1^2, dl2^2, dl1^3, dl2^3
N_CORNER = 5  # corner channels: z_w, wheel acc, deflection, rate, force
N_FREE = 2 * (N_CORNER - 1)  # unknowns of the delay fit
# Rows of the biquad coefficient table.
_F_HP, _F_LP, _F_INT = 0, 1, 2


class Settings(NamedTuple):
    """The scalar settings the update kernel reads (passed as ``layout.record(...)``, read
    back by ``_read_settings``);
    counts of control steps are held as floats, as the kernel compares them with floats."""

    lam_body: float  # forgetting factor of the body fit, exp(-dt / memory)
    lam_delay: float  # forgetting factor of the delay fit
    refit_every: float  # [steps] between refits
    body_start: float  # [steps] first body fit
    delay_start: float  # [steps] first delay-fit row
    warmup: float  # [steps] first delay fit; ready from then on
    ridge: float  # ridge of the normal equations
    dt: float  # control step [s]
    lead: float  # half-length of the fractional-delay FIR [samples]
    iv_guard: float  # weak-instrument guard of the IV fit
    lam_candidates: float  # forgetting factor of the candidate-lag fits
    track_start: float  # [steps] first delay move
    delay_reset: float  # relative delay move that restarts the fit
    fine_spacing: float  # [samples] spacing of the candidate lags once the coarse ones settle
    min_rows: float  # rows the delay fit needs since its last restart
    force_rows: float  # forced rows the body fit needs before its model is used under force
    rear_blend: float  # 1: the rear-now reference takes the rear estimate's high band; 0: not
    entry_pole: float  # pole of the entries' first-order high-pass, exp(-2 pi preview_hp dt);
    # 1 when preview_hp is 0 (off)


_read_settings = record_reader(Settings)

# Per-member delay state (dstate columns): the lag in use [samples], the lag the delay-fit
# rows were started with, rows since then, the centre of the candidate lags, rows of the
# candidate fits, the spacing of the candidate lags [samples].
_D_LAG, _D_LAG_ROWS, _D_ROWS, _D_CENTRE, _D_CAND_ROWS, _D_SPACING = range(6)
_N_DSTATE = 6
# Candidate fits at lags centre - spacing, centre, centre + spacing: per candidate the packed
# normal equations [A^T A (upper triangle, row-major), A^T y, y^T y] of the least-squares
# delay relation.
N_CAND = 3
_N_TRI = N_FREE * (N_FREE + 1) // 2
_N_PACK = _N_TRI + N_FREE + 1
_STENCIL = np.array([-1.0, 16.0, -30.0, 16.0, -1.0])  # 12 dt^2 x'' (5-point, 4th order)
# The fits' rows are accumulated into their normal equations in batches, before each solve
# (or once ROW_BUFFER steps are pending), each member's rows in time order: the same
# arithmetic in the same order as row by row, with each member's normal equations in the
# cache over the batch instead of being streamed through it at every step. A pending step
# keeps its body-fit row (the 11 high-passed regressors and the two high-passed mount
# accelerations); its candidate and delay rows are read from the rings, which hold
# ROW_BUFFER rows more than the reads need. The rings take each step's corner channels as
# they are; the fit-band and instrument-band filters run over the pending rows first, in
# time order, when they are accumulated.
ROW_BUFFER = 64
_N_BODY_ROW = N_BODY + 2


def _sections(f_hp: float, dt: float) -> NDArray[np.float64]:
    """Biquads (3, 6) [b0 b1 b2 a0 a1 a2]: high-pass L, low-pass L/s^2, L/s (bilinear)."""
    w = 2.0 * math.pi * f_hp
    den = [1.0, math.sqrt(2.0) * w, w * w]
    out = np.zeros((3, 6))
    for row, num in ((_F_HP, [1.0, 0.0, 0.0]), (_F_LP, [1.0]), (_F_INT, [1.0, 0.0])):
        b, a = bilinear(num, den, fs=1.0 / dt)
        out[row, 3 - len(b):3] = b / a[0]
        out[row, 3:] = a / a[0]
    return out


@njit(cache=True)
def _i0(x):
    """Modified Bessel function I0 by its power series (x <= 6 here: 30 terms suffice)."""
    term = 1.0
    total = 1.0
    q = 0.25 * x * x
    for k in range(1, 30):
        term *= q / (k * k)
        total += term
    return total


@njit(cache=True)
def _fd_taps(delay, taps):
    """Kaiser-windowed sinc taps (in place, length 2 half) for ``x(n - delay)`` from
    ``x[n - k0 - o]``, o = -half+1..half; returns k0."""
    half = taps.shape[0] // 2
    k0 = int(math.floor(delay))
    mu = delay - k0
    norm = 1.0 / _i0(6.0)
    total = 0.0
    for j in range(2 * half):
        pos = mu - (j - half + 1)
        t = pos / (half + 0.5)
        win = _i0(6.0 * math.sqrt(max(1.0 - t * t, 0.0))) * norm
        sinc = 1.0 if pos == 0.0 else math.sin(math.pi * pos) / (math.pi * pos)
        taps[j] = sinc * win
        total += taps[j]
    for j in range(2 * half):
        taps[j] /= total
    return k0


@njit(cache=True)
def _set_lag(i, lag, lead, taps, k0, dstate):
    """Member i's wheelbase delay [samples]: the lag of the preview and the fit rows' taps."""
    dstate[i, _D_LAG] = lag
    k0[i] = _fd_taps(lag + lead, taps[i])


@njit(inline="always")
def _bq(c, k, z, i, j, x):
    """Row k of a biquad table c (n, 6), state ``z[i, j]`` (2,):
    :func:`road_env.sos.sos_section`. The arrays are indexed here, not passed as views
    of their rows: a view costs reference counting on every call."""
    y, z[i, j, 0], z[i, j, 1] = sos_section(c[k, 0], c[k, 1], c[k, 2], c[k, 4], c[k, 5], x,
                                            z[i, j, 0], z[i, j, 1])
    return y


@njit(cache=True)
def _solve(mat, rhs, ridge, out):
    """Solve mat x = rhs (n x n, n x m) after diagonal scaling, zero columns -> 0; True if ok."""
    n = mat.shape[0]
    m = rhs.shape[1]
    rs = np.empty(n)
    cs = np.empty(n)
    big = 0.0
    for i in range(n):
        big = max(big, abs(mat[i, i]))
    if big == 0.0:
        return False
    for i in range(n):
        d = abs(mat[i, i])
        rs[i] = 1.0 / math.sqrt(d) if d > 1e-14 * big else 0.0
        cs[i] = rs[i]
    a = np.empty((n, n + m))
    for i in range(n):
        for j in range(n):
            a[i, j] = mat[i, j] * rs[i] * cs[j]
        for j in range(m):
            a[i, n + j] = rhs[i, j] * rs[i]
        if rs[i] == 0.0:
            for j in range(n + m):
                a[i, j] = 0.0
            a[i, i] = 1.0
        a[i, i] += ridge
    for k in range(n):
        p = k
        for i in range(k + 1, n):
            if abs(a[i, k]) > abs(a[p, k]):
                p = i
        if a[p, k] == 0.0:
            return False
        if p != k:
            for j in range(n + m):
                a[k, j], a[p, j] = a[p, j], a[k, j]
        for i in range(k + 1, n):
            f = a[i, k] / a[k, k]
            if f != 0.0:
                for j in range(k, n + m):
                    a[i, j] -= f * a[k, j]
    for j in range(m):
        for i in range(n - 1, -1, -1):
            acc = a[i, n + j]
            for q in range(i + 1, n):
                acc -= a[i, q] * out[q, j]
            out[i, j] = acc / a[i, i]
    for i in range(n):
        for j in range(m):
            out[i, j] *= cs[i]
            if not math.isfinite(out[i, j]):
                return False
    return True


@njit(cache=True)
def _residual(aa, ay, yy, theta):
    """Sum of squared residuals y - A theta from the normal equations."""
    n = theta.shape[0]
    r = yy
    for i in range(n):
        r -= 2.0 * theta[i] * ay[i]
        for j in range(n):
            r += theta[i] * aa[i, j] * theta[j]
    return r


@njit(inline="always")
def _mirror_upper(a):
    """Copy the upper triangle of the square matrix ``a`` onto its lower one. The update
    kernel accumulates only the upper triangle of a symmetric system (the products are
    commutative, so the lower one would hold the same numbers); a solve mirrors it first."""
    for j in range(a.shape[0]):
        for q in range(j):
            a[j, q] = a[q, j]


@njit(cache=True)
def _refit_body(i, ridge, b_aa, b_ay, gain, body_ok):
    """Solve member i's body-relation system; keep the old gains if it is singular (then
    return False)."""
    g = np.empty((N_BODY, 2))
    _mirror_upper(b_aa[i])
    if not _solve(b_aa[i], b_ay[i], ridge, g):
        return False
    gain[i] = g
    body_ok[i] = True
    return True


@njit(cache=True)
def _admissible(iv, ols):
    """Whether an IV solution is consistent with the wheel's equation of motion.

    Per corner, a_1 = m_w/k_w > 0, a_2 = -k_b/k_w < 0 and a_4 = 1/k_w >= 0 (0: no force
    data), whatever the parameter values; and a_1 at least the least-squares a_1, which
    errors in the wheel-acceleration regressor (aliasing, noise) shrink (attenuation
    bias). A weak instrument breaks these; the least-squares solution is used then."""
    h = N_CORNER - 1
    for c in range(2):
        b = c * h
        if not (iv[b] > 0.0 and iv[b + 1] < 0.0 and iv[b + 3] >= 0.0 and iv[b] >= ols[b]):
            return False
    return True


@njit(cache=True)
def _refit_delay(i, ridge, guard, d_za, d_zy, d_aa, d_ay, d_yy, coef, ready):
    """Solve member i's delay-relation system (IV, least squares as the weak-instrument guard)."""
    if d_yy[i] <= 0.0:
        return
    ols = np.empty((N_FREE, 1))
    iv = np.empty((N_FREE, 1))
    rhs = np.empty((N_FREE, 1))
    rhs[:, 0] = d_ay[i]
    _mirror_upper(d_aa[i])
    if not _solve(d_aa[i], rhs, ridge, ols):
        return
    theta = ols[:, 0]
    rhs[:, 0] = d_zy[i]
    if _solve(d_za[i], rhs, ridge, iv):
        r_iv = _residual(d_aa[i], d_ay[i], d_yy[i], iv[:, 0])
        r_ols = _residual(d_aa[i], d_ay[i], d_yy[i], theta)
        if r_iv <= guard * max(r_ols, 0.0) and _admissible(iv[:, 0], theta):
            theta = iv[:, 0]
    h = N_CORNER - 1
    for j in range(h):
        coef[i, 1, 1 + j] = theta[j]
        coef[i, 0, 1 + j] = theta[h + j]
    ready[i] = True


@njit(cache=True)
def _candidate_residual(pack):
    """Least-squares residual of one packed candidate system (inf if singular)."""
    aa = np.empty((N_FREE, N_FREE))
    ay = np.empty((N_FREE, 1))
    q = 0
    for j in range(N_FREE):
        for m in range(j, N_FREE):
            aa[j, m] = pack[q]
            aa[m, j] = pack[q]
            q += 1
        ay[j, 0] = pack[_N_TRI + j]
    theta = np.empty((N_FREE, 1))
    if not _solve(aa, ay, 1e-9, theta):
        return math.inf
    r = pack[_N_PACK - 1]
    for j in range(N_FREE):
        r -= theta[j, 0] * ay[j, 0]
    return r


@njit(cache=True)
def _track_delay(i, cfg, taps, k0, dstate, cand, d_za, d_zy, d_aa, d_ay, d_yy, max_lag):
    """Move member i's lag to the minimum of the candidate fits' residuals.

    Each candidate fits the delay relation at one lag (centre - s, centre, centre + s
    samples, s the spacing) with its own coefficients, so a lag error is not absorbed by
    coefficients fitted at that lag. The lag is the vertex of the parabola through the
    three residuals, at most s from the centre. The coarse candidates (s = 1, integer
    lags) re-centre on the nearest integer lag while the vertex is more than 0.75 s off;
    once it is within, they are replaced by fine ones (``fine_spacing``) centred on the
    vertex, which re-centre on the vertex whenever it is more than 0.75 s off. (Under a
    feedback force the residual's minimum is sharp and its sides flat beyond half a
    sample, so a parabola through lags a sample apart places it towards the centre.)
    Every re-centring starts the candidate fits again. The delay-fit normal equations
    restart when the lag has moved by more than the reset tolerance since their rows
    began."""
    res = np.empty(N_CAND)
    for c in range(N_CAND):
        res[c] = _candidate_residual(cand[i, c])
    if not (math.isfinite(res[0]) and math.isfinite(res[1]) and math.isfinite(res[2])):
        return
    centre = dstate[i, _D_CENTRE]
    spacing = dstate[i, _D_SPACING]
    den = res[0] - 2.0 * res[1] + res[2]
    if den > 0.0:
        frac = min(1.0, max(-1.0, 0.5 * (res[0] - res[2]) / den))
    else:  # no minimum between the candidates: towards the better side
        frac = -1.0 if res[0] < res[2] else 1.0
    lag = centre + spacing * frac
    coarse = spacing > cfg.fine_spacing
    settled = abs(frac) <= 0.75
    if coarse or not settled:  # turn fine around the vertex, or re-centre
        new = float(round(lag)) if coarse and not settled else lag
        if 1.0 + cfg.fine_spacing <= new <= max_lag:  # the reads' rows stay in the ring
            dstate[i, _D_CENTRE] = new
            if settled:
                dstate[i, _D_SPACING] = cfg.fine_spacing
            dstate[i, _D_CAND_ROWS] = 0.0
            cand[i] = 0.0
    if abs(lag - dstate[i, _D_LAG]) > 1e-9:
        _set_lag(i, lag, int(cfg.lead), taps, k0, dstate)
    if abs(lag - dstate[i, _D_LAG_ROWS]) > cfg.delay_reset * dstate[i, _D_LAG_ROWS]:
        dstate[i, _D_LAG_ROWS] = lag
        dstate[i, _D_ROWS] = 0.0
        d_za[i] = 0.0
        d_zy[i] = 0.0
        d_aa[i] = 0.0
        d_ay[i] = 0.0
        d_yy[i] = 0.0


@njit(inline="always")
def high_pass_entries(out, r, eh, i, a):
    """The entries of row ``r`` of ``out`` (the differences from the reference ``out[r, 2]``:
    ``out[r, 0] - out[r, 2]``, the front entry, and ``out[r, 2 + m] - out[r, 2]``, the
    preview entries) through a first-order high-pass of pole ``a``, ``y_n = a (y_{n-1} + x_n -
    x_{n-1})``, written back as reference plus output. ``eh[i, m]`` holds entry m's last
    input and output (m = 0: the front entry)."""
    n_entries = out.shape[1] - 2
    for m in range(n_entries):
        c = 0 if m == 0 else 2 + m
        x_n = out[r, c] - out[r, 2]
        y_n = a * (eh[i, m, 1] + x_n - eh[i, m, 0])
        eh[i, m, 0] = x_n
        eh[i, m, 1] = y_n
        out[r, c] = out[r, 2] + y_n


# The update kernel's constants and per-member state, passed as one numba structure
# (road_env.layout.ArrayStructType). Its fields are the estimator's own arrays, in this order.
_STATE_FIELDS = (
    "started", "settings", "bq", "fit_sos", "ins_sos", "ref_sos", "taps", "k0", "dstate",
    "cand", "steps", "zf", "zb", "zi", "zr", "ring", "iring", "ering", "pos", "count", "b_aa",
    "b_ay", "gain", "body_ok", "frows", "d_za", "d_zy", "d_aa", "d_ay", "d_yy", "coef",
    "ready", "road_est", "eh", "hbuf", "pend")


@structref.register
class _KernelStateType(ArrayStructType):
    """The numba type of a :class:`_KernelState`."""


class _KernelState(structref.StructRefProxy):
    """The arrays of :data:`_STATE_FIELDS`, as one argument of :func:`_update_kernel`."""


structref.define_proxy(_KernelState, _KernelStateType, list(_STATE_FIELDS))


@njit(cache=True, nogil=True)
def _accumulate(i, cfg, length, lead, half, dt, hbuf, pend, steps, pos, ring, iring, taps,
                k0, dstate, cand, b_aa, b_ay, d_za, d_zy, d_aa, d_ay, d_yy, arow, zrow, fv,
                fit_sos, zb_at, ins_sos, zi_at):
    """Accumulate member i's pending rows (``pend[i]`` steps, oldest first) into the
    body-fit, candidate-lag and delay-fit normal equations, as each step would have; the
    steps' counters in ``dstate`` were advanced when they ran. First the pending steps'
    ring rows are passed through the fit-band and instrument-band filters (in time order;
    the rings hold them unfiltered until then)."""
    n = pend[i]
    lam_b = cfg.lam_body
    lam_d = cfg.lam_delay
    lam_x = cfg.lam_candidates
    for j in range(n):
        p = (pos[i] - n + j) % length
        for c in range(2):
            for m in range(N_CORNER):
                ring[i, p, c, m] = sos_step_at(fit_sos, zb_at, (2 * i + c) * N_CORNER + m,
                                               ring[i, p, c, m])
            iring[i, p, c] = sos_step_at(ins_sos, zi_at, 2 * i + c, iring[i, p, c])
    for j in range(n):
        for a in range(N_BODY):
            ha = hbuf[i, j, a]
            for q in range(a, N_BODY):
                b_aa[i, a, q] = lam_b * b_aa[i, a, q] + ha * hbuf[i, j, q]
            b_ay[i, a, 0] = lam_b * b_ay[i, a, 0] + ha * hbuf[i, j, N_BODY]
            b_ay[i, a, 1] = lam_b * b_ay[i, a, 1] + ha * hbuf[i, j, N_BODY + 1]
        k = steps[i] - n + 1 + j
        if k <= cfg.delay_start:
            continue
        p = (pos[i] - n + j) % length  # the ring row the step wrote
        # Candidate fits: the delay relation by least squares, rear now against the front
        # `centre + (c - 1) spacing` samples ago (4-point Lagrange reads, which at the
        # coarse candidates' integer lags are the samples themselves).
        for c in range(N_CAND):
            back = dstate[i, _D_CENTRE] + (c - 1) * dstate[i, _D_SPACING]
            b0 = int(math.floor(back))
            wm, w0, w1, w2 = lagrange4(back - b0)
            qm = ring_row(p - b0 + 1, length)
            q0 = ring_row(p - b0, length)
            q1 = ring_row(q0 - 1, length)
            q2 = ring_row(q0 - 2, length)
            for m in range(N_CORNER):
                fv[m] = (wm * ring[i, qm, 0, m] + w0 * ring[i, q0, 0, m]
                         + w1 * ring[i, q1, 0, m] + w2 * ring[i, q2, 0, m])
            y = fv[0] - ring[i, p, 1, 0]
            for m in range(N_CORNER - 1):
                arow[m] = ring[i, p, 1, m + 1]
                arow[N_CORNER - 1 + m] = -fv[m + 1]
            t = 0
            for a in range(N_FREE):
                aa = arow[a]
                for m in range(a, N_FREE):
                    cand[i, c, t] = lam_x * cand[i, c, t] + aa * arow[m]
                    t += 1
                cand[i, c, _N_TRI + a] = lam_x * cand[i, c, _N_TRI + a] + aa * y
            cand[i, c, _N_PACK - 1] = lam_x * cand[i, c, _N_PACK - 1] + y * y
        # Delay-relation row at time t - lead (rear) vs t - lead - tau (front); unknowns
        # [rear a_w, dl, rate, u, front a_w, dl, rate, u]. The front corner is read
        # through the fractional-delay taps, tap o at ring row ``front - o``.
        rear = (p - lead) % length
        front = (p - k0[i] + half - 1) % length
        for m in range(N_CORNER):
            fv[m] = 0.0
        q = front
        for o in range(2 * half):
            tap = taps[i, o]
            for m in range(N_CORNER):
                fv[m] += tap * ring[i, q, 0, m]
            q = ring_row(q - 1, length)
        y = fv[0] - ring[i, rear, 1, 0]
        for m in range(1, N_CORNER):
            v = ring[i, rear, 1, m]
            arow[m - 1] = v
            zrow[m - 1] = v
            arow[N_CORNER - 1 + m - 1] = -fv[m]
            zrow[N_CORNER - 1 + m - 1] = -fv[m]
        # Instrument of the wheel-acceleration columns: 5-point second difference of
        # the instrument-band wheel displacement around the same instants.
        w_rear = 0.0
        w_front = 0.0
        for st in range(5):
            w_rear += _STENCIL[st] * iring[i, ring_row(rear + 2 - st, length), 1]
            v = 0.0
            q = ring_row(front + 2 - st, length)
            for o in range(2 * half):
                v += taps[i, o] * iring[i, q, 0]
                q = ring_row(q - 1, length)
            w_front += _STENCIL[st] * v
        zrow[0] = w_rear / (12.0 * dt * dt)
        zrow[N_CORNER - 1] = -w_front / (12.0 * dt * dt)
        for a in range(N_FREE):
            d_ay[i, a] = lam_d * d_ay[i, a] + arow[a] * y
            d_zy[i, a] = lam_d * d_zy[i, a] + zrow[a] * y
            for m in range(N_FREE):
                d_za[i, a, m] = lam_d * d_za[i, a, m] + zrow[a] * arow[m]
            for m in range(a, N_FREE):
                d_aa[i, a, m] = lam_d * d_aa[i, a, m] + arow[a] * arow[m]
        d_yy[i] = lam_d * d_yy[i] + y * y
    pend[i] = 0


@njit(cache=True)
def _kernel_state(arrays):
    """A :class:`_KernelState` of the arrays (a tuple in the order of :data:`_STATE_FIELDS`);
    compiled and cached here, as the proxy's own constructor is compiled anew per process."""
    return _KernelState(*arrays)


@njit(cache=True, nogil=True)
def _update_kernel(idx, sensors, force, speed, min_speed, st, out):
    """T samples per member, in time order: filters, fit rows, periodic refit, estimates
    and preview. ``sensors`` (k, T, 9), ``force`` (k, T, 2), ``speed`` (k, T) (an update:
    T = 1); ``out`` (k, P + 3) holds the estimates after each member's last sample. The
    members are independent, so a member's T samples run one after the other (its state
    stays in the cache), which gives what T calls of one sample each give.

    ``st`` is the estimator's :class:`_KernelState`; its arrays are read into locals of the
    same names first. Returns 0, or the error code of
    :func:`estimators._checks.check_batch` (then nothing is changed).

    zf (N, 27, 2): single-biquad states: 0..12 high-pass of [body regressors (11), mount
    accelerations (2)], 13..14 L/s^2 of the mount accelerations, 15..16 L/s of the forces,
    17..26 the corner channels' high-passes. zb (N, 2, 5, n_fit, 2) the fit filter's
    states (its n_fit sections); zi (N, 2, n_ins, 2) the instrument band's; zr (N, 1, 2)
    the reference high-pass (``ref_sos``) of :func:`blend_reference`; ring (N, L, 2, 5)
    the corner channels, fit-band filtered up to the pending steps' rows (which hold them
    unfiltered); iring (N, L, 2) the instrument stencil's input, likewise; ering (N, L)
    front-estimate history; hbuf (N, ROW_BUFFER, 13) the pending steps' body-fit rows and
    pend (N,) their number (:func:`_accumulate`); cand (N, 3, _N_PACK) the candidate-lag
    fits; dstate (N, 6) the delay state (``_D_*`` columns); frows (N, 2) the rows with a
    non-zero force, forgotten as the body fit's rows (column 0), and their count at the
    body fit's last solve (column 1); eh (N, P + 1, 2) the entries' high-pass
    (:func:`high_pass_entries`): per entry (0 the front entry, m the preview entry m) its
    last input and output.
    """
    (started, settings, bq, fit_sos, ins_sos, ref_sos, taps, k0, dstate, cand, steps,
     zf, zb, zi, zr, ring, iring, ering, pos, count, b_aa, b_ay, gain, body_ok, frows,
     d_za, d_zy, d_aa, d_ay, d_yy, coef, ready, road_est, eh, hbuf, pend) = (
        st.started, st.settings, st.bq, st.fit_sos, st.ins_sos, st.ref_sos, st.taps,
        st.k0, st.dstate, st.cand, st.steps, st.zf, st.zb, st.zi, st.zr, st.ring,
        st.iring, st.ering, st.pos, st.count, st.b_aa, st.b_ay, st.gain, st.body_ok,
        st.frows, st.d_za, st.d_zy, st.d_aa, st.d_ay, st.d_yy, st.coef, st.ready,
        st.road_est, st.eh, st.hbuf, st.pend)
    code = check_batch(idx, sensors, force, speed, min_speed, steps.shape[0], started)
    if code != 0:
        return code
    cfg = _read_settings(settings)
    length = ring.shape[1]
    reach = length - hbuf.shape[1]  # the ring rows the reads of one step may reach
    lead = int(cfg.lead)
    half = taps.shape[1] // 2
    dt = cfg.dt
    lam_b = cfg.lam_body
    refit = int(cfg.refit_every)
    reg = np.empty(N_BODY)
    hreg = np.empty(N_BODY)
    x = np.empty((2, N_CORNER))
    arow = np.empty(N_FREE)
    zrow = np.empty(N_FREE)
    fv = np.empty(N_CORNER)
    # The fit-band and instrument-band states as stacks of filter states, one per member,
    # corner (and channel), for sos_step_at.
    zb_at = zb.reshape(zb.shape[0] * 2 * N_CORNER, zb.shape[3], 2)
    zi_at = zi.reshape(zi.shape[0] * 2, zi.shape[2], 2)
    for r in range(idx.shape[0]):
        i = idx[r]
        for ts in range(sensors.shape[1]):  # the member's samples in time order
            u1 = force[r, ts, 0]
            u2 = force[r, ts, 1]
            reg[0] = sensors[r, ts, 0]
            reg[1] = sensors[r, ts, 1]
            reg[2] = sensors[r, ts, 2]
            reg[3] = sensors[r, ts, 3]
            reg[4] = u1
            reg[5] = u2
            reg[6] = sensors[r, ts, 6]
            reg[7] = sensors[r, ts, 0] * sensors[r, ts, 0]
            reg[8] = sensors[r, ts, 1] * sensors[r, ts, 1]
            reg[9] = sensors[r, ts, 0] * sensors[r, ts, 0] * sensors[r, ts, 0]
            reg[10] = sensors[r, ts, 1] * sensors[r, ts, 1] * sensors[r, ts, 1]
            # Body relation on high-passed rows (L); every corner channel below is filtered by
            # L twice (L^2), the same on all of them, so the corner relation still holds.
            for j in range(N_BODY):
                hreg[j] = _bq(bq, _F_HP, zf, i, j, reg[j])
            hs1 = _bq(bq, _F_HP, zf, i, 11, sensors[r, ts, 4])
            hs2 = _bq(bq, _F_HP, zf, i, 12, sensors[r, ts, 5])
            row = pend[i]  # the body-fit row, accumulated with the step's other rows
            for j in range(N_BODY):
                hbuf[i, row, j] = hreg[j]
            hbuf[i, row, N_BODY] = hs1
            hbuf[i, row, N_BODY + 1] = hs2
            pend[i] = row + 1
            # Mount accelerations: the fitted body model (denoised) or the measured ones, before
            # the first body fit and while a force acts that the fit was solved on too few rows
            # of (its force gains are unknown); double-integrated by L/s^2 (the gains and the
            # choice change only the input, so neither causes a step in the displacement).
            forced = u1 != 0.0 or u2 != 0.0
            frows[i, 0] = lam_b * frows[i, 0] + (1.0 if forced else 0.0)
            model = body_ok[i] and (not forced or frows[i, 1] >= cfg.force_rows)
            if model:
                acc1 = 0.0
                acc2 = 0.0
                for j in range(N_BODY):
                    acc1 += gain[i, j, 0] * hreg[j]
                    acc2 += gain[i, j, 1] * hreg[j]
            else:
                acc1 = hs1
                acc2 = hs2
            zb1 = _bq(bq, _F_LP, zf, i, 13, acc1)
            zb2 = _bq(bq, _F_LP, zf, i, 14, acc2)
            # Zero-order-hold force: exact minus bilinear double integral = (dt/2) L/s.
            iu1 = 0.5 * dt * _bq(bq, _F_INT, zf, i, 15, hreg[4])
            iu2 = 0.5 * dt * _bq(bq, _F_INT, zf, i, 16, hreg[5])
            if model:
                zb1 += gain[i, 4, 0] * iu1 + gain[i, 5, 0] * iu2
                zb2 += gain[i, 4, 1] * iu1 + gain[i, 5, 1] * iu2
            # Corner channels (L^2) [z_w, wheel acc, deflection, rate, force].
            for c in range(2):
                hh = _bq(bq, _F_HP, zf, i, 17 + c, sensors[r, ts, 7 + c])
                x[c, 1] = _bq(bq, _F_HP, zf, i, 19 + c, hh)
                x[c, 2] = _bq(bq, _F_HP, zf, i, 21 + c, hreg[c])
                x[c, 3] = _bq(bq, _F_HP, zf, i, 23 + c, hreg[2 + c])
                x[c, 4] = _bq(bq, _F_HP, zf, i, 25 + c, hreg[4 + c])
            x[0, 0] = zb1 - x[0, 2]
            x[1, 0] = zb2 - x[1, 2]
            p = pos[i]
            for c in range(2):
                est = 0.0
                for j in range(N_CORNER):
                    est += coef[i, c, j] * x[c, j]
                    ring[i, p, c, j] = x[c, j]  # filtered when the rows are accumulated
                iring[i, p, c] = x[c, 0]
                out[r, c] = est
            ering[i, p] = out[r, 0]
            pos[i] = (p + 1) % length
            if count[i] < length:
                count[i] += 1
            steps[i] += 1
            k = steps[i]
            if k > cfg.delay_start:  # the step's candidate and delay rows, pending
                dstate[i, _D_CAND_ROWS] += 1.0
                dstate[i, _D_ROWS] += 1.0
            body_due = k >= cfg.body_start and (k - int(cfg.body_start)) % refit == 0
            track_due = k >= cfg.track_start and (k - int(cfg.track_start)) % refit == 0
            delay_due = k >= cfg.warmup and (k - int(cfg.warmup)) % refit == 0
            if body_due or track_due or delay_due or pend[i] == hbuf.shape[1]:
                # Every row up to this step is in before any solve reads the sums.
                _accumulate(i, cfg, length, lead, half, dt, hbuf, pend, steps, pos, ring,
                            iring, taps, k0, dstate, cand, b_aa, b_ay, d_za, d_zy, d_aa,
                            d_ay, d_yy, arow, zrow, fv, fit_sos, zb_at, ins_sos, zi_at)
            if body_due:
                if _refit_body(i, cfg.ridge, b_aa, b_ay, gain, body_ok):
                    frows[i, 1] = frows[i, 0]
            if track_due and dstate[i, _D_CAND_ROWS] >= cfg.track_start - cfg.delay_start:
                _track_delay(i, cfg, taps, k0, dstate, cand, d_za, d_zy, d_aa, d_ay, d_yy,
                             reach - 2.0 * lead - 8.0)
            if delay_due and (dstate[i, _D_ROWS] >= cfg.min_rows
                              or (not ready[i] and dstate[i, _D_ROWS] >= 0.25 * cfg.min_rows)):
                _refit_delay(i, cfg.ridge, cfg.iv_guard, d_za, d_zy, d_aa, d_ay, d_yy, coef,
                             ready)
            preview_from_history(ering, i, p, count[i] - 1, dstate[i, _D_LAG], out, r)
            blend_reference(out, r, dstate[i, _D_LAG], ref_sos, zr, i, cfg.rear_blend > 0.0)
            for c in range(out.shape[1]):  # never hand out a non-finite value
                if not math.isfinite(out[r, c]):
                    out[r, c] = 0.0
            if cfg.entry_pole < 1.0:
                high_pass_entries(out, r, eh, i, cfg.entry_pole)
            road_est[i, 0] = out[r, 0]
            road_est[i, 1] = out[r, 1]
    return 0
