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

from road_env.comfort import sos_step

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
def preview_from_history(hist, p, avail, lag, row):
    """Rear road at t + m dt, m = 0..P, into ``row[2:]``: the front estimate ``lag - m``
    samples ago from the ring ``hist`` (newest at ``p``, ``avail`` older samples), by
    4-point Lagrange interpolation (linear near the ends of the history); entries at or
    beyond the delay repeat ``row[0]``, the front estimate now. ``0 <= p < len(hist)`` and
    ``avail < len(hist)``."""
    length = hist.shape[0]
    for m in range(row.shape[0] - 2):
        back = lag - m
        if back <= 0.0:
            row[2 + m] = row[0]
            continue
        if back > avail:
            back = float(avail)
        b0 = int(math.floor(back))
        mu = back - b0
        e0 = hist[ring_row(p - b0, length)]
        if b0 + 1 > avail:
            row[2 + m] = e0
            continue
        e1 = hist[ring_row(p - b0 - 1, length)]
        if b0 < 1 or b0 + 2 > avail:
            row[2 + m] = (1.0 - mu) * e0 + mu * e1
            continue
        em = hist[ring_row(p - b0 + 1, length)]
        e2 = hist[ring_row(p - b0 - 2, length)]
        wm, w0, w1, w2 = lagrange4(mu)
        row[2 + m] = wm * em + w0 * e0 + w1 * e1 + w2 * e2


@njit(cache=True)
def blend_reference(row, lag, sos, z, enabled):
    """Correct the preview's reference ``row[2]`` (the front history read at ``lag``
    samples) with the rear corner's own estimate ``row[1]`` in its high band: ``row[2] +=
    w HP(row[1] - row[2])``, ``HP`` the high-pass ``sos`` (state ``z``, filtered every call so
    that it stays continuous), ``w = min(1, ALIAS_GAIN sin^2(pi mu))`` with ``mu`` the
    fraction of a sample in ``lag``. The front samples carry road content from above the
    Nyquist frequency, which a read between samples puts at the wrong phase (an error of
    ``ALIAS_GAIN sin^2(pi mu)`` times its power); the rear samples are taken where the rear
    wheel is, so they carry it right. The high-pass keeps the two corners' independent
    low-frequency errors out of the preview entries."""
    d = sos_step(sos, z, row[1] - row[2])
    if enabled:
        mu = lag - math.floor(lag)
        s = math.sin(math.pi * mu)
        row[2] += min(1.0, ALIAS_GAIN * s * s) * d
