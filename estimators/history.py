"""Ring-buffer histories of the online road estimators, and the rear-road preview read from
them.

Both :class:`estimators.online.OnlineRoadEstimator` and
:class:`estimators.paper_ica.PaperICAEstimator` keep each member's front-road estimates in a
ring (newest at a moving position) and hand out the rear road ahead as that history read at
the wheelbase delay (:func:`preview_from_history`); the default estimator also corrects the
preview's reference with the rear corner's own estimate (:func:`blend_reference`). Compiled
with numba, allocation free, callable from the estimators' kernels.
"""

from __future__ import annotations

import math

from numba import njit

from road_env.sos import sos_step_at

__all__ = ["ALIAS_GAIN", "blend_reference", "lagrange4", "preview_from_history", "ring_row"]

# Error of a read at the fraction mu of a sample in content aliased from above Nyquist, in
# power relative to that content: |1 - exp(2 pi i mu)|^2 = ALIAS_GAIN sin^2(pi mu).
ALIAS_GAIN = 4.0


@njit(inline="always")
def ring_row(q, length):
    """Ring row q, given within one ring length of [0, length)."""
    if q < 0:
        return q + length
    if q >= length:
        return q - length
    return q


@njit(inline="always")
def lagrange4(mu):
    """Weights of the 4-point Lagrange read at the fraction ``mu`` (0 <= mu < 1) of a sample
    past row ``b``: on rows ``b - 1, b, b + 1, b + 2`` (one sample newer to two older)."""
    return (-mu * (mu - 1.0) * (mu - 2.0) / 6.0,
            (mu + 1.0) * (mu - 1.0) * (mu - 2.0) / 2.0,
            -(mu + 1.0) * mu * (mu - 2.0) / 2.0,
            (mu + 1.0) * mu * (mu - 1.0) / 6.0)


@njit(cache=True)
def preview_from_history(hist, i, p, avail, lag, out, r):
    """Rear road at t + m dt, m = 0..P, into ``out[r, 2:]``: the front estimate ``lag - m``
    samples ago from member i's ring ``hist[i]`` (newest at ``p``, ``avail`` older samples),
    by 4-point Lagrange interpolation (linear near the ends of the history); entries at or
    beyond the delay repeat ``out[r, 0]``, the front estimate now. ``0 <= p < L`` and
    ``avail < L``, with ``L = hist.shape[1]``. The rows are indexed here, not passed as
    views (a view costs reference counting on every call)."""
    length = hist.shape[1]
    for m in range(out.shape[1] - 2):
        back = lag - m
        if back <= 0.0:
            out[r, 2 + m] = out[r, 0]
            continue
        if back > avail:
            back = float(avail)
        b0 = int(math.floor(back))
        mu = back - b0
        e0 = hist[i, ring_row(p - b0, length)]
        if b0 + 1 > avail:
            out[r, 2 + m] = e0
            continue
        e1 = hist[i, ring_row(p - b0 - 1, length)]
        if b0 < 1 or b0 + 2 > avail:
            out[r, 2 + m] = (1.0 - mu) * e0 + mu * e1
            continue
        em = hist[i, ring_row(p - b0 + 1, length)]
        e2 = hist[i, ring_row(p - b0 - 2, length)]
        wm, w0, w1, w2 = lagrange4(mu)
        out[r, 2 + m] = wm * em + w0 * e0 + w1 * e1 + w2 * e2


@njit(cache=True)
def blend_reference(out, r, lag, sos, z, i, enabled):
    """Correct the preview's reference ``out[r, 2]`` (the front history read at ``lag``
    samples) with the rear corner's own estimate ``out[r, 1]`` in its high band: ``out[r, 2]
    += w HP(out[r, 1] - out[r, 2])``, ``HP`` the high-pass ``sos`` (member i's state
    ``z[i]`` (n_sec, 2), filtered every call so that it stays continuous), ``w = min(1,
    ALIAS_GAIN sin^2(pi mu))`` with ``mu`` the fraction of a sample in ``lag``. The front
    samples carry road content from above the Nyquist frequency, which a read between
    samples puts at the wrong phase (an error of ``ALIAS_GAIN sin^2(pi mu)`` times its
    power); the rear samples are taken where the rear wheel is, so they carry it right. The
    high-pass keeps the two corners' independent low-frequency errors out of the preview
    entries."""
    d = sos_step_at(sos, z, i, out[r, 1] - out[r, 2])
    if enabled:
        mu = lag - math.floor(lag)
        s = math.sin(math.pi * mu)
        out[r, 2] += min(1.0, ALIAS_GAIN * s * s) * d
