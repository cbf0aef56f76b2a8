"""The paper's road identification as a streaming, batched road estimator (``"paper_ica"``).

:class:`PaperICAEstimator` runs the source paper's method in the environment: RobustICA
with the kurtosis contrast (:class:`estimators.robustica.RobustICA`, Eq. 19) on the two
suspension deflections (the paper's inputs X1, X2), over a sliding window of the last
``window`` seconds, re-solved every ``refit_every`` seconds. It implements the
:class:`road_env.estimator.RoadEstimator` protocol, and ``observation="ica"`` of the
environment runs it. Its quality is poor, as the paper's
method is offline (``docs/estimation.md``): a deflection is a dynamic, not an
instantaneous, mixture of the roads, which are neither independent nor non-Gaussian.

ICA returns sources in no order, sign or scale. They are resolved **blindly**, from the
window of measured signals only (:func:`resolve_ambiguity`; the road is never an input):

* **order**: source j is the front road when its absolute correlation with the front wheel
  acceleration, plus that of the other source with the rear wheel acceleration, is the
  larger of the two assignments (the wheel acceleration is the channel a corner's road
  drives first);
* **sign and scale**: the source is back-projected onto its own corner's deflection and the
  sign flipped, ``h_c = -A[c, j] s_j`` with ``A`` the mixing matrix: a road rising under a
  wheel shortens that corner's suspension. This is the deflection's scale, not the road's.

Between solves, the latest demixing is applied to each new sample (one compiled kernel over
the batch). The rear preview is read from the history of the front estimate with the
wheelbase delay estimated at each solve by cross-correlation of the two estimates over the
window (:func:`estimators.identification.estimate_delay`), searched up to 1.5 times the
prior ``wheelbase / measured speed``; the true speed or delay is never read.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import linear_sum_assignment

from road_env.validation import check_positive

from ._checks import check_count, check_indices
from .identification import estimate_delay
from .online import preview_from_history
from .robustica import RobustICA

__all__ = ["PaperICAEstimator", "resolve_ambiguity"]

N_SENSORS = 9
# Window channels: the two suspension deflections, then the two wheel accelerations.
_CHANNELS = (0, 1, 7, 8)


def resolve_ambiguity(components: NDArray, mixing: NDArray, window: NDArray) -> NDArray:
    """Demixing (2, 2) that maps centred deflections to [front, rear] road estimates.

    Parameters
    ----------
    components : ndarray, shape (2, 2)
        ICA demixing of the centred deflections (``S = X @ components.T``).
    mixing : ndarray, shape (2, 2)
        Its mixing matrix (``X ~ S @ mixing.T``).
    window : ndarray, shape (n, 4)
        The measured window: deflections front, rear, wheel accelerations front, rear.

    Returns
    -------
    ndarray, shape (2, 2)
        Row c gives the corner-c estimate ``-mixing[c, j] components[j] . (x - mean)`` of the
        source j assigned to corner c (order by correlation with the wheel accelerations).
    """
    x = window[:, :2] - window[:, :2].mean(axis=0)
    src = x @ components.T
    acc = window[:, 2:] - window[:, 2:].mean(axis=0)
    norm = np.linalg.norm(src, axis=0)[:, None] * np.linalg.norm(acc, axis=0)[None, :]
    corr = np.abs(src.T @ acc) / np.where(norm > 0.0, norm, 1.0)  # (source, corner)
    sources, corners = linear_sum_assignment(corr, maximize=True)
    out = np.zeros((2, 2))
    for j, c in zip(sources, corners, strict=True):
        out[c] = -mixing[c, j] * components[j]
    return out


@njit(cache=True)
def _update_kernel(idx, sensors, ring, pos, count, steps, demix, mean, lag, ering, out):
    """Store one sample per member, apply its current demixing, read the rear preview."""
    length = ring.shape[1]
    hlen = ering.shape[1]
    for r in range(idx.shape[0]):
        i = idx[r]
        p = pos[i]
        ring[i, p, 0] = sensors[r, 0]
        ring[i, p, 1] = sensors[r, 1]
        ring[i, p, 2] = sensors[r, 7]
        ring[i, p, 3] = sensors[r, 8]
        pos[i] = (p + 1) % length
        if count[i] < length:
            count[i] += 1
        x0 = sensors[r, 0] - mean[i, 0]
        x1 = sensors[r, 1] - mean[i, 1]
        for c in range(2):
            out[r, c] = demix[i, c, 0] * x0 + demix[i, c, 1] * x1
        q = steps[i] % hlen
        ering[i, q] = out[r, 0]
        preview_from_history(ering[i], q, min(steps[i], hlen - 1), lag[i], out[r])
        for c in range(out.shape[1]):
            if not math.isfinite(out[r, c]):
                out[r, c] = 0.0


class PaperICAEstimator:
    """RobustICA on the two deflections over a sliding window (a ``RoadEstimator``).

    Parameters
    ----------
    n_envs, sim_dt, control_dt, params, preview_steps
        As the protocol: batch size, simulation step (validated only), sample step [s],
        vehicle (only ``params.wheelbase`` [m] is used), preview columns.
    window : float, default 10.0
        Length of the sliding window ICA is solved on [s].
    refit_every : float, default 5.0
        Cadence of the solves [s]; the first is at ``window`` seconds, when ``ready`` turns
        True.
    min_speed : float, default 2.0
        Lowest measured speed accepted [m/s] (sets the history length).
    random_state : int, default 0
        Seed of RobustICA's initial vectors (one per solve, so runs are reproducible).

    Attributes
    ----------
    ready : ndarray of bool, shape (n_envs,)
    demixing : ndarray, shape (n_envs, 2, 2)
        Current map from the centred deflections to [front, rear] estimates.
    delay : ndarray, shape (n_envs,)
        Current wheelbase-delay estimate [s].
    """

    def __init__(self, n_envs: int, sim_dt: float, control_dt: float, params: Any,
                 preview_steps: int, *, window: float = 10.0, refit_every: float = 5.0,
                 min_speed: float = 2.0, random_state: int = 0) -> None:
        self.n_envs = check_count("n_envs", n_envs)
        self.preview_steps = check_count("preview_steps", preview_steps)
        check_positive("sim_dt", sim_dt)
        dt = self.control_dt = check_positive("control_dt", control_dt)
        for name, value in (("window", window), ("refit_every", refit_every),
                            ("min_speed", min_speed)):
            check_positive(name, value)
        self.wheelbase = check_positive("params.wheelbase", float(params.wheelbase))
        self.min_speed = float(min_speed)
        self.random_state = int(random_state)
        self._win = max(8, int(round(window / dt)))
        self._refit = max(1, int(round(refit_every / dt)))
        n = self.n_envs
        self._hlen = int(math.ceil(1.5 * self.wheelbase / (self.min_speed * dt))) + 4
        self._ring = np.zeros((n, self._win, 4))
        self._pos = np.zeros(n, dtype=np.int64)
        self._count = np.zeros(n, dtype=np.int64)
        self._steps = np.zeros(n, dtype=np.int64)
        self._mean = np.zeros((n, 2))
        self._lag = np.zeros(n)
        self._prior = np.zeros(n)
        self._ering = np.zeros((n, self._hlen))
        self.demixing = np.zeros((n, 2, 2))
        self.ready = np.zeros(n, dtype=bool)
        self._started = np.zeros(n, dtype=bool)

    @property
    def delay(self) -> NDArray[np.float64]:
        """(n_envs,) the wheelbase delay each member uses now [s] (its own estimate)."""
        return self._lag * self.control_dt

    def _check_indices(self, indices: ArrayLike) -> NDArray[np.int64]:
        return check_indices(indices, self.n_envs)

    def reset(self, indices: ArrayLike) -> None:
        """Start new drives for members ``indices``; the delay prior comes with the next
        :meth:`update`."""
        idx = self._check_indices(indices)
        for arr in (self._ring, self._mean, self._lag, self._prior, self._ering,
                    self.demixing):
            arr[idx] = 0.0
        self._pos[idx] = 0
        self._count[idx] = 0
        self._steps[idx] = 0
        self.ready[idx] = False
        self._started[idx] = True

    def _window(self, i: int) -> NDArray:
        """Member i's window, oldest sample first."""
        return np.roll(self._ring[i], -self._pos[i], axis=0)

    def _solve(self, i: int) -> None:
        """RobustICA on member i's window, the blind ambiguity rule, the delay estimate."""
        win = self._window(i)
        ica = RobustICA(random_state=self.random_state)
        try:
            ica.fit(win[:, :2])
        except (ValueError, np.linalg.LinAlgError):
            return  # a degenerate window (e.g. constant deflections): keep the old solution
        demix = resolve_ambiguity(ica.components_, ica.mixing_, win)
        if not np.all(np.isfinite(demix)):
            return
        self.demixing[i] = demix
        self._mean[i] = ica.mean_
        est = (win[:, :2] - ica.mean_) @ demix.T
        if np.any(est.std(axis=0) > 0.0):
            max_delay = 1.5 * self._prior[i] * self.control_dt
            self._lag[i] = estimate_delay(est[:, 0], est[:, 1], self.control_dt,
                                          max_delay=max_delay) / self.control_dt
        self.ready[i] = True

    def update(self, indices: ArrayLike, sensors: ArrayLike, force: ArrayLike,
               speed: ArrayLike) -> NDArray[np.float64]:
        """Feed one sample per member; return (k, preview_steps + 3) estimates [m].

        ``sensors`` (k, 9) in the order of ``road_env.simulation.SENSOR_CHANNELS``;
        ``force`` (k, 2) is checked but unused (the paper's inputs are the deflections);
        ``speed`` (k,) the measured speed [m/s], finite and at least ``min_speed``: the
        first update after a reset takes the delay prior from it. Columns as the
        protocol: front and rear road now, then the rear road at ``t + i control_dt``,
        i = 0..P, from the front history. Raises ValueError on bad input.
        """
        idx = self._check_indices(indices)
        k = idx.shape[0]
        s = np.ascontiguousarray(sensors, dtype=np.float64)
        f = np.asarray(force, dtype=np.float64)
        v = np.asarray(speed, dtype=np.float64)
        if s.shape != (k, N_SENSORS):
            raise ValueError(f"sensors must have shape ({k}, {N_SENSORS}); got {s.shape}")
        if f.shape != (k, 2):
            raise ValueError(f"force must have shape ({k}, 2); got {f.shape}")
        if v.shape != (k,):
            raise ValueError(f"speed must have shape ({k},); got {v.shape}")
        if not (np.all(np.isfinite(s)) and np.all(np.isfinite(f))):
            raise ValueError("sensors and force must be finite")
        if not np.all(np.isfinite(v) & (v >= self.min_speed)):
            raise ValueError(f"speed must be finite and >= min_speed={self.min_speed:g} "
                             f"m/s; got {v.tolist()}")
        if not np.all(self._started[idx]):
            raise ValueError(f"some members were never reset; got indices {idx.tolist()}")
        first = self._steps[idx] == 0
        if first.any():
            prior = self.wheelbase / (v[first] * self.control_dt)
            self._prior[idx[first]] = prior
            self._lag[idx[first]] = prior
        out = np.empty((k, self.preview_steps + 3))
        _update_kernel(idx, s, self._ring, self._pos, self._count, self._steps,
                       self.demixing, self._mean, self._lag, self._ering, out)
        self._steps[idx] += 1
        due = (self._steps[idx] >= self._win) & ((self._steps[idx] - self._win)
                                                 % self._refit == 0)
        for i in idx[due].tolist():
            self._solve(i)
        return out
