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

Between solves, the latest demixing is applied to each new sample. The rear preview is read
from the history of the front estimate with the wheelbase delay estimated at each solve by
cross-correlation of the two estimates over the window (the method of
:func:`estimators.identification.estimate_delay`), searched up to 1.5 times the prior
``wheelbase / measured speed``; the true speed or delay is never read.

Cost: one compiled kernel (:mod:`estimators.paper_ica_kernel`) per
:meth:`PaperICAEstimator.update` checks the batch, stores the samples, demixes them, reads
the previews and lists the members due for a solve. The due members' windows are whitened
by one stacked SVD (numpy's, so the whitening and its signs are those of
:class:`~estimators.robustica.RobustICA`), then a second kernel runs, per member, the
RobustICA iterations of the real two-channel case, the ambiguity rule and the
delay estimate (the band-pass by the same second-order sections and odd-extended
forward-backward filtering as :func:`estimators.metrics.bandpass`, the cross-correlation
directly over the searched lags). The results equal those of :class:`RobustICA`,
:func:`resolve_ambiguity` and :func:`estimate_delay` to rounding, which RobustICA's step
on the last source amplifies to about 1e-4 (a test compares them).
"""

from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import linear_sum_assignment
from scipy.signal import butter, sosfilt_zi

from road_env.validation import check_positive

from ._checks import batch_error, check_count, check_indices
from .paper_ica_kernel import (
    _DELAY_BAND,
    _DELAY_ORDER,
    _DELAY_SPAN,
    _ICA_MAX_ITER,
    _N_WIN,
    _RANK_DEFICIENT,
    N_SENSORS,
    _gather_kernel,
    _solve_kernel,
    _update_kernel,
)
from .robustica import ConvergenceWarning

__all__ = ["PaperICAEstimator", "resolve_ambiguity"]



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


class PaperICAEstimator:
    """RobustICA on the two deflections over a sliding window (a ``RoadEstimator``).

    Parameters
    ----------
    n_envs, sim_dt, control_dt, params, preview_steps
        As the protocol: batch size, simulation step (validated only), sample step [s],
        vehicle (only ``params.wheelbase`` [m] is used), preview columns.
    window : float, default 10.0
        Length of the sliding window ICA is solved on [s]; at least one period of the delay
        band-pass's low cut-off (2 s), and ``control_dt`` must sample its high one (20 Hz).
    refit_every : float, default 5.0
        Cadence of the solves [s]; the first is at ``window`` seconds, when ``ready`` turns
        True.
    min_speed : float, default 2.0
        Lowest measured speed accepted [m/s] (sets the history length).
    random_state : int, default 0
        Seed of RobustICA's initial vectors (the same at every solve, so runs are
        reproducible).

    Attributes
    ----------
    ready : ndarray of bool, shape (n_envs,)
    demixing : ndarray, shape (n_envs, 2, 2)
        Current map from the centred deflections to [front, rear] estimates.
    delay : ndarray, shape (n_envs,)
        Current wheelbase-delay estimate [s].

    Raises
    ------
    ValueError
        On a bad argument, or a window or sample step the delay band-pass cannot run on.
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
        low, high = _DELAY_BAND
        if not high < 0.5 / dt:
            raise ValueError(f"control_dt={dt!r} s does not sample the delay band-pass's "
                             f"{high:g} Hz (Nyquist {0.5 / dt:g} Hz)")
        self._sos = butter(_DELAY_ORDER, _DELAY_BAND, btype="bandpass", fs=1.0 / dt,
                           output="sos")
        self._zi = sosfilt_zi(self._sos)
        # scipy.signal.sosfiltfilt's default padding: three times the filter's taps.
        taps = 2 * len(self._sos) + 1 - min(int((self._sos[:, 2] == 0).sum()),
                                             int((self._sos[:, 5] == 0).sum()))
        self._edge = 3 * taps
        if self._win * dt < 1.0 / low or self._win <= self._edge:
            raise ValueError(f"window={window!r} s ({self._win} samples) is shorter than "
                             f"the delay band-pass needs ({1.0 / low:g} s and more than "
                             f"{self._edge} samples)")
        self._w_init = np.random.default_rng(self.random_state).standard_normal((2, 2))
        n = self.n_envs
        self._hlen = int(math.ceil(_DELAY_SPAN * self.wheelbase / (self.min_speed * dt))) + 4
        self._ring = np.zeros((n, self._win, _N_WIN))
        self._pos = np.zeros(n, dtype=np.int64)
        self._steps = np.zeros(n, dtype=np.int64)
        self._mean = np.zeros((n, 2))
        self._lag = np.zeros(n)
        self._prior = np.zeros(n)
        self._ering = np.zeros((n, self._hlen))
        self._due = np.zeros(n, dtype=np.int64)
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
        self._steps[idx] = 0
        self.ready[idx] = False
        self._started[idx] = True

    def _solve(self, members: NDArray[np.int64]) -> None:
        """RobustICA, the blind ambiguity rule and the delay estimate on the windows of
        ``members``; a degenerate window (e.g. constant deflections) keeps the member's
        previous solution."""
        m = members.shape[0]
        xc = np.empty((m, self._win, 2))
        means = np.empty((m, 2))
        _gather_kernel(members, self._ring, self._pos, xc, means)
        try:
            _, sv, vh = np.linalg.svd(xc, full_matrices=False)
        except np.linalg.LinAlgError:
            ok = []
            sv, vh = np.zeros((m, 2)), np.zeros((m, 2, 2))
            for j in range(m):
                try:
                    _, sv[j], vh[j] = np.linalg.svd(xc[j], full_matrices=False)
                    ok.append(j)
                except np.linalg.LinAlgError:
                    pass
            members, xc, means, sv, vh = (a[ok] for a in (members, xc, means, sv, vh))
        status = np.empty(members.shape[0], dtype=np.int64)
        converged = np.ones(members.shape[0], dtype=bool)
        _solve_kernel(members, self._ring, self._pos, xc, means, sv, vh, self._w_init,
                      self._sos, self._zi, self._edge, self.control_dt, self.demixing,
                      self._mean, self._lag, self._prior, self.ready, status, converged)
        bad = members[(status != _RANK_DEFICIENT) & ~converged]
        if bad.size:
            warnings.warn(f"RobustICA did not converge within max_iter={_ICA_MAX_ITER} "
                          f"iterations for member(s) {bad.tolist()}", ConvergenceWarning,
                          stacklevel=3)

    def update(self, indices: ArrayLike, sensors: ArrayLike, force: ArrayLike,
               speed: ArrayLike) -> NDArray[np.float64]:
        """Feed one sample per member; return (k, preview_steps + 3) estimates [m].

        ``sensors`` (k, 9) in the order of ``road_env.simulation.SENSOR_CHANNELS``;
        ``force`` (k, 2) is checked but unused (the paper's inputs are the deflections);
        ``speed`` (k,) the measured speed [m/s], finite and at least ``min_speed``: the
        first update after a reset takes the delay prior from it. Columns as the
        protocol: front and rear road now, then the rear road at ``t + i control_dt``,
        i = 0..P, from the front history. Raises ValueError on bad input (and then changes
        nothing).
        """
        idx = indices if (isinstance(indices, np.ndarray) and indices.dtype == np.int64
                          and indices.ndim == 1) else self._check_indices(indices)
        k = idx.shape[0]
        s = np.ascontiguousarray(sensors, dtype=np.float64)
        f = np.ascontiguousarray(force, dtype=np.float64)
        v = np.ascontiguousarray(speed, dtype=np.float64)
        if s.shape != (k, N_SENSORS):
            raise ValueError(f"sensors must have shape ({k}, {N_SENSORS}); got {s.shape}")
        if f.shape != (k, 2):
            raise ValueError(f"force must have shape ({k}, 2); got {f.shape}")
        if v.shape != (k,):
            raise ValueError(f"speed must have shape ({k},); got {v.shape}")
        out = np.empty((k, self.preview_steps + 3))
        code, n_due = _update_kernel(idx, s, f, v, self.min_speed, self._started,
                                     self.wheelbase, self.control_dt, self._refit,
                                     self._ring, self._pos, self._steps, self.demixing,
                                     self._mean, self._lag, self._prior, self._ering, out,
                                     self._due)
        if code:
            raise ValueError(batch_error(code, self.min_speed, idx, v))
        if n_due:
            self._solve(self._due[:n_due].copy())
        return out
