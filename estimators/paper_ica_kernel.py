"""The compiled kernels of :class:`estimators.paper_ica.PaperICAEstimator`: the per-sample
update (store, demix, preview, list the members due for a solve), the gathering of the due
members' windows, and the per-member solve (RobustICA's iterations of the real two-channel
case, the ambiguity rule, the delay estimate by band-passed cross-correlation).

The method is described in :mod:`estimators.paper_ica`; this module holds only what runs
compiled, with the constants the kernels and the class share.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ._checks import check_batch
from .history import preview_from_history

N_SENSORS = 9
# Sensor channels read (road_env.simulation.SENSOR_CHANNELS).
_S_DEFL_F, _S_DEFL_R, _S_WACC_F, _S_WACC_R = 0, 1, 7, 8
# Columns of the window ring: the two deflections, then the two wheel accelerations.
_W_DEFL_F, _W_DEFL_R, _W_WACC_F, _W_WACC_R = 0, 1, 2, 3
_N_WIN = 4
# Corners: the columns of the centred deflections, of the demixing's rows and inputs, of
# the outputs' road now (the preview follows) and of the front-rear delay's estimates.
_FRONT, _REAR = 0, 1
# RobustICA's settings (the defaults of estimators.robustica.RobustICA).
_ICA_TOL = 1e-3
_ICA_MAX_ITER = 1000
# The delay estimate's band-pass (the defaults of estimators.identification.estimate_delay
# and of estimators.metrics.bandpass) and search.
_DELAY_BAND = (0.5, 20.0)
_DELAY_ORDER = 4
_DELAY_SPAN = 1.5  # largest delay searched, in priors
_EPS = np.finfo(float).eps
# Per-member results of a solve.
_SOLVED, _RANK_DEFICIENT, _NOT_FINITE = 0, 1, 2


@njit(cache=True)
def _update_kernel(idx, sensors, force, speed, min_speed, started, wheelbase, dt, refit,
                   ring, pos, steps, demix, mean, lag, prior, ering, out, due):
    """One sample per member: store it, apply the current demixing, read the rear preview.

    The first sample after a reset sets the delay prior from the measured speed. Members
    whose solve is due after this sample are written to ``due``. Returns (0, number due),
    or (the :func:`estimators._checks.check_batch` code, 0) and changes nothing.
    """
    k = idx.shape[0]
    code = check_batch(idx, sensors.reshape((k, 1, sensors.shape[1])),
                       force.reshape((k, 1, force.shape[1])), speed.reshape((k, 1)), min_speed,
                       steps.shape[0], started)
    if code != 0:
        return code, 0
    length = ring.shape[1]
    hlen = ering.shape[1]
    n_due = 0
    for r in range(idx.shape[0]):
        i = idx[r]
        if steps[i] == 0:
            prior[i] = wheelbase / (speed[r] * dt)
            lag[i] = prior[i]
        p = pos[i]
        ring[i, p, _W_DEFL_F] = sensors[r, _S_DEFL_F]
        ring[i, p, _W_DEFL_R] = sensors[r, _S_DEFL_R]
        ring[i, p, _W_WACC_F] = sensors[r, _S_WACC_F]
        ring[i, p, _W_WACC_R] = sensors[r, _S_WACC_R]
        pos[i] = (p + 1) % length
        x_f = sensors[r, _S_DEFL_F] - mean[i, _FRONT]
        x_r = sensors[r, _S_DEFL_R] - mean[i, _REAR]
        for c in (_FRONT, _REAR):
            out[r, c] = demix[i, c, _FRONT] * x_f + demix[i, c, _REAR] * x_r
        q = steps[i] % hlen
        ering[i, q] = out[r, _FRONT]
        preview_from_history(ering, i, q, min(steps[i], hlen - 1), lag[i], out, r)
        for c in range(out.shape[1]):
            if not math.isfinite(out[r, c]):
                out[r, c] = 0.0
        steps[i] += 1
        if steps[i] >= length and (steps[i] - length) % refit == 0:
            due[n_due] = i
            n_due += 1
    return 0, n_due


@njit(cache=True)
def _gather_kernel(members, ring, pos, xc, means):
    """Each member's window of deflections, oldest sample first, centred, into ``xc[m]``,
    and its mean into ``means[m]``."""
    length = ring.shape[1]
    for m in range(members.shape[0]):
        i = members[m]
        p = pos[i]
        for c in (_FRONT, _REAR):
            acc = 0.0
            for t in range(length):
                acc += ring[i, (p + t) % length, _W_DEFL_F + c]
            means[m, c] = acc / length
        for t in range(length):
            for c in (_FRONT, _REAR):
                xc[m, t, c] = ring[i, (p + t) % length, _W_DEFL_F + c] - means[m, c]


@njit(cache=True)
def _trim(c, n):
    """Length of ``c[:n]`` without its trailing exact zeros (at least 1)."""
    while n > 1 and c[n - 1] == 0.0:
        n -= 1
    return n


@njit(cache=True)
def _polymul(a, na, b, nb, out):
    """``out`` = product of the trimmed series ``a[:na]``, ``b[:nb]``; its trimmed length."""
    na = _trim(a, na)
    nb = _trim(b, nb)
    for k in range(na + nb - 1):
        acc = 0.0
        for j in range(max(0, k - nb + 1), min(k, na - 1) + 1):
            acc += a[j] * b[k - j]
        out[k] = acc
    return _trim(out, na + nb - 1)


@njit(cache=True)
def _polyder(c, n, out):
    """``out`` = derivative of the series ``c[:n]``; its length."""
    if n < 2:
        out[0] = 0.0 * c[0]
        return 1
    for j in range(1, n):
        out[j - 1] = j * c[j]
    return n - 1


@njit(cache=True)
def _polyval(x, c, n):
    """The series ``c[:n]`` at ``x`` (Horner, highest power first)."""
    v = c[n - 1]
    for j in range(n - 2, -1, -1):
        v = c[j] + v * x
    return v


@njit(cache=True)
def _gradient(z, w, g):
    """Kurtosis gradient (:func:`estimators.robustica.kurtosis_gradient`, real data) of
    ``y = z @ w`` into ``g``."""
    n = z.shape[0]
    s2 = 0.0
    s4 = 0.0
    for t in range(n):
        y = z[t, 0] * w[0] + z[t, 1] * w[1]
        s2 += y * y
        s4 += y * y * y * y
    q = s2 / n
    if q <= 0.0:
        g[0] = 0.0
        g[1] = 0.0
        return
    num = s4 / n - q * q
    y3x0 = 0.0
    y3x1 = 0.0
    yx0 = 0.0
    yx1 = 0.0
    for t in range(n):
        y = z[t, 0] * w[0] + z[t, 1] * w[1]
        y3 = y * y * y
        y3x0 += z[t, 0] * y3
        y3x1 += z[t, 1] * y3
        yx0 += z[t, 0] * y
        yx1 += z[t, 1] * y
    q3 = q * q * q
    g[0] = 4.0 * ((y3x0 / n - yx0 / n * q) * q - num * (yx0 / n)) / q3
    g[1] = 4.0 * ((y3x1 / n - yx1 / n * q) * q - num * (yx1 / n)) / q3


@njit(cache=True)
def _optimal_step(z, w, g):
    """Step of :func:`estimators.robustica.optimal_step_size` (real data, sign 0): the root
    of the line's quartic whose contrast has the largest ``|K|``; 0 if none."""
    n = z.shape[0]
    s_aa = s_ab = s_bb = s_ac = s_bc = s_cc = s_a = s_b = s_c = s_yg = 0.0
    for t in range(n):
        y = z[t, 0] * w[0] + z[t, 1] * w[1]
        gy = z[t, 0] * g[0] + z[t, 1] * g[1]
        a = y * y
        b = 2.0 * (y * gy)
        c = gy * gy
        s_aa += a * a
        s_ab += a * b
        s_bb += b * b
        s_ac += a * c
        s_bc += b * c
        s_cc += c * c
        s_a += a
        s_b += b
        s_c += c
        s_yg += y * gy
    e2 = np.empty(3)
    e2[0] = s_a / n
    e2[1] = 2.0 * (s_yg / n)
    e2[2] = s_c / n
    den = np.empty(3)
    den[0] = s_a / n
    den[1] = s_b / n
    den[2] = s_c / n
    sq = np.empty(5)
    _polymul(e2, 3, e2, 3, sq)
    num = np.empty(5)
    num[0] = s_aa / n - sq[0]
    num[1] = 2.0 * (s_ab / n) - sq[1]
    num[2] = s_bb / n + 2.0 * (s_ac / n) - sq[2]
    num[3] = 2.0 * (s_bc / n) - sq[3]
    num[4] = s_cc / n - sq[4]
    # N' Q - 2 Q' N: the degree-5 terms cancel.
    d = np.empty(4)
    nd = _polyder(num, 5, d)
    term = np.empty(6)
    n_term = _polymul(d, nd, den, 3, term)
    nd = _polyder(den, 3, d)
    other = np.empty(6)
    n_other = _polymul(d, nd, num, 5, other)
    for j in range(n_other):
        other[j] *= 2.0
    n_other = _trim(other, n_other)
    dnum = np.empty(6)
    n_dnum = max(n_term, n_other)
    for j in range(n_dnum):
        dnum[j] = (term[j] if j < n_term else 0.0) - (other[j] if j < n_other else 0.0)
    n_dnum = min(_trim(dnum, n_dnum), 5)
    big = 0.0
    for j in range(n_term):
        big = max(big, abs(term[j]))
    tol = 1e3 * _EPS * big
    last = -1
    for j in range(n_dnum):
        if abs(dnum[j]) > tol:
            last = j
    n_dnum = last + 1
    if n_dnum < 2:
        return 0.0
    deg = n_dnum - 1
    roots = np.empty(4)
    if deg == 1:
        roots[0] = -dnum[0] / dnum[1]
    else:
        comp = np.zeros((deg, deg), dtype=np.complex128)
        for j in range(deg - 1):
            comp[j + 1, j] = 1.0
        for j in range(deg):
            comp[j, deg - 1] -= dnum[j] / dnum[deg]
        ev = np.linalg.eigvals(comp)
        for j in range(deg):
            roots[j] = ev[j].real
        roots[:deg].sort()
    best = 0.0
    best_score = -1.0
    found = False
    abs_den = np.abs(den)
    for j in range(deg):
        mu = roots[j]
        q = _polyval(mu, den, 3)
        if not q > _EPS * _polyval(abs(mu), abs_den, 3):
            continue
        score = abs(_polyval(mu, num, 5) / q ** 2 - 2.0)
        if not found or score > best_score:
            best = mu
            best_score = score
            found = True
    return best


@njit(cache=True)
def _project(proj, v, out):
    out[0] = proj[0, 0] * v[0] + proj[0, 1] * v[1]
    out[1] = proj[1, 0] * v[0] + proj[1, 1] * v[1]


@njit(cache=True)
def _extract(z, w0, proj, max_iter, tol_w, tol_g, w):
    """RobustICA's iteration for one source (:func:`estimators.robustica._extract_one`,
    real data, sign 0) from ``w0`` into ``w``; whether the termination test was met."""
    g = np.empty(2)
    pg = np.empty(2)
    step = np.empty(2)
    wn = np.empty(2)
    _project(proj, w0, w)
    nw = math.sqrt(w[0] * w[0] + w[1] * w[1])
    w[0] /= nw
    w[1] /= nw
    for _ in range(max_iter):
        _gradient(z, w, g)
        _project(proj, g, pg)
        norm_g = math.sqrt(pg[0] * pg[0] + pg[1] * pg[1])
        if norm_g > _EPS:
            pg[0] /= norm_g
            pg[1] /= norm_g
            mu = _optimal_step(z, w, pg)
        else:
            mu = 0.0
        step[0] = w[0] + mu * pg[0]
        step[1] = w[1] + mu * pg[1]
        _project(proj, step, wn)
        nw = math.sqrt(wn[0] * wn[0] + wn[1] * wn[1])
        wn[0] /= nw
        wn[1] /= nw
        change = abs(1.0 - abs(wn[0] * w[0] + wn[1] * w[1]))
        w[0] = wn[0]
        w[1] = wn[1]
        if change < tol_w or norm_g < tol_g or mu == 0.0:
            return True
    return False


@njit(cache=True)
def _sosfilt(sos, zi, scale, x, y):
    """``y`` = ``x`` filtered by the sections ``sos`` from the state ``zi * scale``
    (direct form II transposed, as :func:`scipy.signal.sosfilt`)."""
    n_sec = sos.shape[0]
    z0 = np.empty(n_sec)
    z1 = np.empty(n_sec)
    for s in range(n_sec):
        z0[s] = zi[s, 0] * scale
        z1[s] = zi[s, 1] * scale
    for t in range(x.shape[0]):
        cur = x[t]
        for s in range(n_sec):
            new = sos[s, 0] * cur + z0[s]
            z0[s] = sos[s, 1] * cur - sos[s, 4] * new + z1[s]
            z1[s] = sos[s, 2] * cur - sos[s, 5] * new
            cur = new
        y[t] = cur


@njit(cache=True)
def _filtfilt(sos, zi, edge, x, ext, tmp, out):
    """Zero-phase band-pass of ``x`` into ``out``, as :func:`scipy.signal.sosfiltfilt`
    with its default odd extension of ``edge`` samples at each end."""
    n = x.shape[0]
    for j in range(edge):
        ext[j] = 2.0 * x[0] - x[edge - j]
        ext[edge + n + j] = 2.0 * x[n - 1] - x[n - 2 - j]
    ext[edge:edge + n] = x
    _sosfilt(sos, zi, ext[0], ext, tmp)
    m = tmp.shape[0]
    for j in range(m):
        ext[j] = tmp[m - 1 - j]
    _sosfilt(sos, zi, ext[0], ext, tmp)
    for j in range(n):
        out[j] = tmp[m - 1 - edge - j]


@njit(cache=True)
def _delay_lag(est, sos, zi, edge, max_lag, work_ext, work_tmp, f, r):
    """Delay of the rear estimate behind the front one (columns of ``est``) in samples,
    by the method of :func:`estimators.identification.estimate_delay`: the peak over lags
    0..``max_lag`` of their band-passed cross-correlation, refined by a parabola."""
    n = est.shape[0]
    _filtfilt(sos, zi, edge, est[:, _FRONT].copy(), work_ext, work_tmp, f)
    _filtfilt(sos, zi, edge, est[:, _REAR].copy(), work_ext, work_tmp, r)
    kmax = int(min(n - 2, max(2, max_lag)))
    xc = np.empty(kmax + 1)
    for k in range(kmax + 1):
        acc = 0.0
        for t in range(n - k):
            acc += f[t] * r[t + k]
        xc[k] = acc
    k = int(np.argmax(xc))
    if 0 < k < kmax:
        y0 = xc[k - 1]
        y1 = xc[k]
        y2 = xc[k + 1]
        denom = y0 - 2.0 * y1 + y2
        frac = 0.5 * (y0 - y2) / denom if denom != 0.0 else 0.0
        return k + min(max(frac, -0.5), 0.5)
    return float(k)


@njit(cache=True)
def _solve_kernel(members, ring, pos, xc, means, sv, vh, w_init, sos, zi, edge, dt,
                  demix, mean, lag, prior, ready, status, converged):
    """RobustICA, the blind ambiguity rule and the delay estimate of each member given the
    SVD (``sv``, ``vh``) of its centred window ``xc[m]``; writes its demixing, mean, delay
    and readiness, and its :data:`_SOLVED` / :data:`_RANK_DEFICIENT` / :data:`_NOT_FINITE`
    status (the latter two keep the previous solution)."""
    length = xc.shape[1]
    z = np.empty((length, 2))
    est = np.empty((length, 2))
    f = np.empty(length)
    r = np.empty(length)
    work_ext = np.empty(length + 2 * edge)
    work_tmp = np.empty(length + 2 * edge)
    wh = np.empty((2, 2))
    unmix = np.empty((2, 2))
    comp = np.empty((2, 2))
    mix = np.empty((2, 2))
    src = np.empty(2)
    acc = np.empty(2)
    dots = np.empty((2, 2))
    corr = np.empty((2, 2))
    d = np.empty((2, 2))
    w = np.empty(2)
    tol_g = _ICA_TOL / math.sqrt(length)
    tol_w = tol_g ** 2 / 2.0
    for m in range(members.shape[0]):
        i = members[m]
        x = xc[m]
        # PCA whitening, as RobustICA.fit (rank check, then z = x @ wh.T).
        rank_tol = sv[m, 0] * max(length, 2) * _EPS
        if sv[m, 0] == 0.0 or sv[m, 1] <= rank_tol:
            status[m] = _RANK_DEFICIENT
            continue
        for k in range(2):
            scale = math.sqrt(length) / sv[m, k]
            for c in (_FRONT, _REAR):
                wh[k, c] = scale * vh[m, k, c]
        for t in range(length):
            for k in range(2):
                z[t, k] = x[t, _FRONT] * wh[k, _FRONT] + x[t, _REAR] * wh[k, _REAR]
        # Deflation by orthogonalisation: the second vector is projected off the first.
        proj = np.eye(2)
        ok = True
        for k in range(2):
            ok &= _extract(z, w_init[:, k].copy(), proj, _ICA_MAX_ITER, tol_w, tol_g, w)
            unmix[0, k] = w[0]
            unmix[1, k] = w[1]
            proj[0, 0] = 1.0 - unmix[0, 0] * unmix[0, 0]
            proj[0, 1] = -unmix[0, 0] * unmix[1, 0]
            proj[1, 0] = -unmix[1, 0] * unmix[0, 0]
            proj[1, 1] = 1.0 - unmix[1, 0] * unmix[1, 0]
        converged[m] = ok
        for k in range(2):
            for c in (_FRONT, _REAR):
                comp[k, c] = unmix[0, k] * wh[0, c] + unmix[1, k] * wh[1, c]
        det = comp[0, 0] * comp[1, 1] - comp[0, 1] * comp[1, 0]
        mix[0, 0] = comp[1, 1] / det
        mix[0, 1] = -comp[0, 1] / det
        mix[1, 0] = -comp[1, 0] / det
        mix[1, 1] = comp[0, 0] / det
        # Ambiguity rule (resolve_ambiguity): order by |correlation| with the wheel
        # accelerations, sign and scale by back-projection onto the own deflection.
        p = pos[i]
        for c in (_FRONT, _REAR):
            total = 0.0
            for t in range(length):
                total += ring[i, (p + t) % length, _W_WACC_F + c]
            acc[c] = total / length
        dots[:] = 0.0
        ss = np.zeros(2)
        aa = np.zeros(2)
        for t in range(length):
            for j in range(2):
                src[j] = x[t, _FRONT] * comp[j, _FRONT] + x[t, _REAR] * comp[j, _REAR]
                ss[j] += src[j] * src[j]
            for c in (_FRONT, _REAR):
                a = ring[i, (p + t) % length, _W_WACC_F + c] - acc[c]
                aa[c] += a * a
                for j in range(2):
                    dots[j, c] += src[j] * a
        for j in range(2):
            for c in (_FRONT, _REAR):
                norm = math.sqrt(ss[j]) * math.sqrt(aa[c])
                corr[j, c] = abs(dots[j, c]) / (norm if norm > 0.0 else 1.0)
        # The larger total |correlation| of the two assignments; a tie keeps source c
        # at corner c (as linear_sum_assignment).
        swap = corr[0, _REAR] + corr[1, _FRONT] > corr[0, _FRONT] + corr[1, _REAR]
        finite = True
        for c in (_FRONT, _REAR):
            j = 1 - c if swap else c
            for q in (_FRONT, _REAR):
                d[c, q] = -mix[c, j] * comp[j, q]
                finite &= math.isfinite(d[c, q])
        if not finite:
            status[m] = _NOT_FINITE
            continue
        status[m] = _SOLVED
        for c in (_FRONT, _REAR):
            mean[i, c] = means[m, c]
            for q in (_FRONT, _REAR):
                demix[i, c, q] = d[c, q]
        # Delay: only when an estimate varies over the window.
        varies = False
        for c in (_FRONT, _REAR):
            total = 0.0
            for t in range(length):
                est[t, c] = d[c, _FRONT] * x[t, _FRONT] + d[c, _REAR] * x[t, _REAR]
                total += est[t, c]
            avg = total / length
            dev = 0.0
            for t in range(length):
                dev += (est[t, c] - avg) ** 2
            varies |= dev > 0.0
        if varies:  # the lag in seconds and back, as estimate_delay / control_dt
            max_lag = np.rint(_DELAY_SPAN * prior[i] * dt / dt)
            lag[i] = (_delay_lag(est, sos, zi, edge, max_lag, work_ext, work_tmp, f, r)
                      * dt / dt)
        ready[i] = True
