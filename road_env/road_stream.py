"""Roads of a batch of cars generated as they drive: one continuing ISO 8608 road per car.

:func:`road_env.road.iso8608_profile` generates a whole record at once. The environments
need the road of each car piece by piece, for as long as its drive lasts (an episode is a
window of a continuing drive), without holding the whole drive in memory. A
:class:`RoadStream` produces exactly the road of :func:`~road_env.road.iso8608_profile` for
the same generator, speed and time step, in pieces, for many cars at once:

* ``"white_noise"``: the Ornstein-Uhlenbeck grid (Eq. 15 with the low cut) is drawn in
  order from each car's generator, ahead of need; each piece of grid is low-passed by the
  zero-phase contact-patch filter over the piece plus :data:`road_env.road.MARGIN` metres of
  grid on either side, so that the filter's end transients stay below round-off in the
  piece, and read at the sample distances. The pieces equal the one-shot profile (tested
  to the bit): the same normals in the same order, the same arithmetic. A compiled kernel
  does the recursion, the filter (eight cars side by side), the reading and the rear-wheel
  delay for a batch of cars; only the normals are drawn car by car (each car has its own
  generator).
* ``"harmonic"``: the periodic grid of one base period
  (:data:`road_env.road.HARMONIC_BASE_POINTS` points) is kept per car and read
  periodically (a drive longer than one period repeats it).

The rear wheel reads the front road ``wheelbase / speed`` later, by the rule of
:func:`road_env.road.rear_wheel_profile` (linear interpolation in time, a flat approach at
the drive's first elevation before the front wheel's first sample).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numba import njit

from road_env.road import (
    _MARGIN_POINTS,
    _SOS,
    FILTER_LANES,
    HARMONIC_BASE_POINTS,
    ROAD_CLASSES,
    SPATIAL_STEP,
    _harmonic_grid,
    ar1,
    ou_constants,
    read_grid,
    rear_delay,
    rear_samples,
    zero_phase_lanes,
)

__all__ = ["RoadStream", "shift_windows"]

_TAIL = 2 * _MARGIN_POINTS + 8  # raw grid kept between pieces (the next piece's margin)
_BATCH = 64  # cars whose normals are staged at once
_NO_EVENT = np.zeros(0)


@njit(cache=True, nogil=True)
def _white_noise_pieces(rows, counts, starts, speed, dt, emitted, tail, tail_len, q_last,
                        ar_a, ar_c, normals, n_normals, sos, margin, m_delay, frac_delay,
                        first, hist, hist_len, event, road, dest):
    """The next ``counts[r]`` samples of the cars ``rows[r]``: front and rear road written
    to ``road[rows[r], dest[r]:, 0 / 1]``. ``normals[r, :n_normals[r]]`` are the car's new
    draws; ``tail`` holds each car's raw grid from its next piece's margin on; ``event``
    (empty for none) is added to the front road from the drive's first sample on.

    Each car's window of raw grid (its piece plus ``margin`` points either side) is
    filtered by :func:`road_env.road.zero_phase_lanes`, ``FILTER_LANES`` cars of similar
    window length at a time, each window ending at the last row of the array with zeros
    before it (a filter at rest stays at rest on zeros, so each car's result is the one of
    its window alone)."""
    n = rows.size
    lo_of = np.empty(n, dtype=np.int64)
    length = np.empty(n, dtype=np.int64)
    for r in range(n):
        step = speed[rows[r]] * dt
        lo_of[r] = int(math.floor(step * float(emitted[rows[r]]) / SPATIAL_STEP))
        hi = int(math.ceil(step * float(emitted[rows[r]] + counts[r] - 1) / SPATIAL_STEP)) + 2
        length[r] = hi - lo_of[r] + 2 * margin
    order = np.argsort(length)
    for g in range(0, n, FILTER_LANES):
        group = order[g:g + FILTER_LANES]
        m = length[group].max()
        w = np.zeros((m, FILTER_LANES))
        for ln in range(group.size):
            r = group[ln]
            i = rows[r]
            step = speed[i] * dt
            # The raw grid from the kept tail on, then the new draws (Eq. 15, AR(1)).
            raw = np.empty(tail_len[i] + n_normals[r])
            for j in range(tail_len[i]):
                raw[j] = tail[i, j]
            q_last[i] = ar1(q_last[i], ar_a[i], ar_c[i], normals[r, :n_normals[r]],
                            raw[tail_len[i]:])
            grid_lo = starts[i]  # grid index of raw[0]
            a = lo_of[r] - margin - grid_lo
            for j in range(length[r]):
                w[m - length[r] + j, ln] = raw[a + j]
            # Keep the raw grid that the next piece filters over (from its lo - margin).
            nxt = int(math.floor(step * float(emitted[i] + counts[r]) / SPATIAL_STEP)) - margin
            keep_from = max(0, nxt - grid_lo)
            tail_len[i] = raw.size - keep_from
            for j in range(tail_len[i]):
                tail[i, j] = raw[keep_from + j]
            starts[i] = grid_lo + keep_from
        zero_phase_lanes(w, sos)
        for ln in range(group.size):
            r = group[ln]
            i = rows[r]
            cnt = counts[r]
            step = speed[i] * dt
            s = np.empty(cnt)
            for k in range(cnt):
                s[k] = step * float(emitted[i] + k)
            front = np.empty(cnt)
            read_grid(w[:, ln], m - length[r], length[r], lo_of[r], margin, s, front)
            for k in range(cnt):
                j = emitted[i] + k
                if j < event.size:
                    front[k] = front[k] + event[j]
            rear = np.empty(cnt)
            if emitted[i] == 0:
                first[i] = front[0]
            hist_len[i] = rear_samples(front, emitted[i], m_delay[i], frac_delay[i], first[i],
                                       hist[i], hist_len[i], rear)
            for k in range(cnt):
                road[i, dest[r] + k, 0] = front[k]
                road[i, dest[r] + k, 1] = rear[k]
            emitted[i] += cnt


class RoadStream:
    """The roads of ``n`` cars, each a continuing drive produced piece by piece.

    Parameters
    ----------
    n : int
        Number of cars.
    dt : float
        Sample step of the road (s): the simulation step.
    wheelbase : float
        ``l_1 + l_2`` (m).
    method : {"white_noise", "harmonic"}
        Road generation method, as in :func:`road_env.road.iso8608_profile`.
    """

    def __init__(self, n: int, dt: float, wheelbase: float, method: str) -> None:
        self.n = n
        self.dt = dt
        self.wheelbase = wheelbase
        self.method = method
        self._rngs: list[np.random.Generator | None] = [None] * n
        self._events: list[np.ndarray | None] = [None] * n
        self._periodic: list[np.ndarray | None] = [None] * n
        self.speed = np.ones(n)
        self.emitted = np.zeros(n, dtype=np.int64)
        self._started = np.zeros(n, dtype=np.bool_)
        self._m = np.zeros(n, dtype=np.int64)  # the rear delay: whole samples ...
        self._frac = np.zeros(n)  # ... and the fraction of one
        self._first = np.zeros(n)
        self._hist = np.zeros((n, 4))
        self._hist_len = np.zeros(n, dtype=np.int64)
        # White noise: the raw grid kept between pieces, from grid index _starts on.
        self._tail = np.zeros((n, _TAIL)) if method == "white_noise" else np.zeros((n, 0))
        self._tail_len = np.zeros(n, dtype=np.int64)
        self._starts = np.zeros(n, dtype=np.int64)
        self._q_last = np.zeros(n)
        self._ar_a = np.zeros(n)
        self._ar_c = np.zeros(n)

    def start(self, i: int, rng: np.random.Generator, road_class: str, speed: float,
              event: np.ndarray | None = None) -> None:
        """Begin a new drive for car ``i``: its road is drawn from ``rng`` from now on.

        ``event``, if given, is a deterministic profile (m) sampled at the road's time step
        from the drive's first sample on (a bump or a pothole), added to the front road; the
        rear wheel meets it ``wheelbase / speed`` later."""
        gd = ROAD_CLASSES[road_class]
        self._rngs[i] = rng
        self._events[i] = event
        self.speed[i] = speed
        self.emitted[i] = 0
        self._started[i] = True
        self._m[i], self._frac[i] = rear_delay(self.wheelbase / speed / self.dt)
        if self._m[i] + 2 > self._hist.shape[1]:
            grown = np.zeros((self.n, int(self._m[i]) + 2))
            grown[:, :self._hist.shape[1]] = self._hist
            self._hist = grown
        self._hist_len[i] = 0
        if self.method == "white_noise":
            sd, self._ar_a[i], self._ar_c[i] = ou_constants(gd)
            q0 = sd * rng.standard_normal()  # stationary initial draw
            self._tail[i, 0] = q0
            self._tail_len[i] = 1
            self._starts[i] = -_MARGIN_POINTS
            self._q_last[i] = q0
        else:
            self._periodic[i] = _harmonic_grid(gd, HARMONIC_BASE_POINTS, rng)

    def fill(self, rows: Sequence[int], counts: Sequence[int], road: np.ndarray,
             dest: Sequence[int]) -> None:
        """Write the next ``counts[r]`` samples of car ``rows[r]``'s road, front and rear,
        into ``road[rows[r], dest[r]:dest[r] + counts[r], 0 / 1]`` (road: (n, L, 2))."""
        rows = np.asarray(rows, dtype=np.int64)
        counts = np.asarray(counts, dtype=np.int64)
        dest = np.asarray(dest, dtype=np.int64)
        if not self._started[rows].all():
            bad = rows[~self._started[rows]].tolist()
            raise RuntimeError(f"cars {bad} have no drive: call start() first")
        if self.method == "harmonic":
            for i, cnt, d in zip(rows.tolist(), counts.tolist(), dest.tolist(), strict=True):
                self._harmonic(i, cnt, road, d)
            return
        # Cars with a road event one at a time (their profile goes into the kernel).
        plain = np.array([self._events[i] is None for i in rows.tolist()], dtype=np.bool_)
        for r in np.flatnonzero(~plain):
            self._white_noise(rows[r:r + 1], counts[r:r + 1], road, dest[r:r + 1],
                              self._events[int(rows[r])])
        rows, counts, dest = rows[plain], counts[plain], dest[plain]
        for lo in range(0, rows.size, _BATCH):
            sl = slice(lo, lo + _BATCH)
            self._white_noise(rows[sl], counts[sl], road, dest[sl], _NO_EVENT)

    def _white_noise(self, rows: np.ndarray, counts: np.ndarray, road: np.ndarray,
                     dest: np.ndarray, event: np.ndarray) -> None:
        step = self.speed[rows] * self.dt
        last = step * (self.emitted[rows] + counts - 1).astype(np.float64)
        hi = np.ceil(last / SPATIAL_STEP).astype(np.int64) + 2
        need = hi + _MARGIN_POINTS - (self._starts[rows] + self._tail_len[rows])
        need = np.maximum(need, 0)
        normals = np.empty((rows.size, int(need.max(initial=0))))
        for r, i in enumerate(rows.tolist()):
            if need[r]:
                self._rngs[i].standard_normal(out=normals[r, :need[r]])
        _white_noise_pieces(rows, counts, self._starts, self.speed, self.dt, self.emitted,
                            self._tail, self._tail_len, self._q_last, self._ar_a, self._ar_c,
                            normals, need, _SOS, _MARGIN_POINTS, self._m, self._frac,
                            self._first, self._hist, self._hist_len, event, road, dest)

    def _harmonic(self, i: int, cnt: int, road: np.ndarray, d: int) -> None:
        k = np.arange(self.emitted[i], self.emitted[i] + cnt, dtype=np.float64)
        s = (self.speed[i] * self.dt) * k
        p = self._periodic[i]
        period = p.size * SPATIAL_STEP
        front = np.interp(np.mod(s, period), np.arange(p.size + 1) * SPATIAL_STEP,
                          np.append(p, p[0]))
        ev = self._events[i]
        if ev is not None and self.emitted[i] < ev.size:
            start = int(self.emitted[i])
            m = min(cnt, ev.size - start)
            front[:m] = front[:m] + ev[start:start + m]
        if self.emitted[i] == 0:
            self._first[i] = front[0]
        rear = np.empty(cnt)
        self._hist_len[i] = rear_samples(front, int(self.emitted[i]), int(self._m[i]),
                                  float(self._frac[i]), float(self._first[i]), self._hist[i],
                                  int(self._hist_len[i]), rear)
        road[i, d:d + cnt, 0] = front
        road[i, d:d + cnt, 1] = rear
        self.emitted[i] += cnt


@njit(cache=True, nogil=True)
def shift_windows(road, rows, shifts):
    """Move the samples of ``road[rows[r]]`` ``shifts[r]`` places towards the start (the
    freed end is refilled by :meth:`RoadStream.fill`)."""
    n = road.shape[1]
    for r in range(rows.size):
        i = rows[r]
        sh = shifts[r]
        for k in range(n - sh):
            road[i, k, 0] = road[i, k + sh, 0]
            road[i, k, 1] = road[i, k + sh, 1]
