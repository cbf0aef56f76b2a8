"""ISO 2631-1 ride comfort: the Wk frequency weighting and the evaluation of a record.

Two uses, two implementations of the same analog weighting:

* :func:`iso2631` evaluates a recorded vertical acceleration offline. It applies the
  analog Wk response (:func:`wk_response`) in the frequency domain, so the gain is exact at
  every frequency below Nyquist whatever the sample step.
* :class:`WkFilter` filters one sample at a time, causally, for use inside the simulation
  loop (reward terms, observations), through the steppers of :mod:`road_env.sos`. It runs
  the digital filter of :func:`wk_sos`, whose gain matches the analog Wk to 0.02 % from
  0.1 Hz to 0.4/dt for every accepted ``dt`` (see :func:`wk_sos`).

Wk is the principal weighting of ISO 2631-1:1997 for vertical (z-axis) whole-body
vibration at the seat surface; comfort categories follow its Annex C.
"""

from __future__ import annotations

import math
import types
from dataclasses import dataclass

import numba
import numpy as np
import scipy.fft
import scipy.signal
from numpy.typing import ArrayLike

from road_env.sos import sos_step_at

__all__ = [
    "DT_MAX",
    "DT_MIN",
    "WK_TABLE",
    "ComfortReport",
    "WkFilter",
    "comfort_category",
    "iso2631",
    "wk_response",
    "wk_sos",
    "wk_weighted",
]

# Wk transfer-function parameters, ISO 2631-1:1997 Annex A (same values as the Wk row of
# ISO 8041).
_F1 = 0.4  # [Hz] band-limiting high-pass corner
_F2 = 100.0  # [Hz] band-limiting low-pass corner
_Q1 = _Q2 = 1.0 / math.sqrt(2.0)  # [-] Butterworth band limits
_F3 = 12.5  # [Hz] acceleration-velocity transition, zero
_F4 = 12.5  # [Hz] acceleration-velocity transition, poles
_Q4 = 0.63  # [-]
_F5 = 2.37  # [Hz] upward step, zeros
_Q5 = 0.91  # [-]
_F6 = 3.35  # [Hz] upward step, poles
_Q6 = 0.91  # [-]
_K = 1.0  # [-] gain

DT_MAX = 0.005
"""Largest accepted sample step [s]: Nyquist must reach the 100 Hz band limit of Wk."""
DT_MIN = 1e-5
"""Smallest accepted sample step [s]: the least-squares design of wk_sos holds to 3e-6 s."""

# ISO 2631-1:1997 Table 3, column Wk (printed there as factor x 1000), at the NOMINAL
# one-third-octave frequencies, band numbers -10 to 26. [Hz] -> [-]
# The printed values are |Wk| at the nominal frequencies (at the exact centres 10^(n/10) Hz
# the factors differ by up to 2.5 %, e.g. 0.0776 at 0.1585 Hz against 0.079 at 0.16 Hz).
WK_TABLE: types.MappingProxyType[float, float] = types.MappingProxyType(
    {
        0.1: 0.0312,
        0.125: 0.0486,
        0.16: 0.0790,
        0.2: 0.121,
        0.25: 0.182,
        0.315: 0.263,
        0.4: 0.352,
        0.5: 0.418,
        0.63: 0.459,
        0.8: 0.477,
        1.0: 0.482,
        1.25: 0.484,
        1.6: 0.494,
        2.0: 0.531,
        2.5: 0.631,
        3.15: 0.804,
        4.0: 0.967,
        5.0: 1.039,
        6.3: 1.054,
        8.0: 1.036,
        10.0: 0.988,
        12.5: 0.902,
        16.0: 0.768,
        20.0: 0.636,
        25.0: 0.513,
        31.5: 0.405,
        40.0: 0.314,
        50.0: 0.246,
        63.0: 0.186,
        80.0: 0.132,
        100.0: 0.0887,
        125.0: 0.0540,
        160.0: 0.0285,
        200.0: 0.0152,
        250.0: 0.00790,
        315.0: 0.00398,
        400.0: 0.00195,
    }
)

# Comfort categories of ISO 2631-1:1997 Annex C. The printed ranges overlap; a category's
# upper boundary here is the midpoint of its overlap with the next range. [m/s^2]
_CATEGORY_BOUNDS = (0.315, (0.5 + 0.63) / 2, (0.8 + 1.0) / 2, (1.25 + 1.6) / 2, (2.0 + 2.5) / 2)
_CATEGORIES = (
    "not uncomfortable",
    "a little uncomfortable",
    "fairly uncomfortable",
    "uncomfortable",
    "very uncomfortable",
    "extremely uncomfortable",
)

_MTVV_WINDOW = 1.0  # [s] integration time of the running RMS, ISO 2631-1 6.3
_FFT_PAD = 15.0  # [s] zero padding: the 0.4 Hz high-pass decays as exp(-1.78 t)
_FIT_F_MIN = 1.0  # [Hz] lowest non-zero frequency of the least-squares grid of wk_sos
_FIT_POINTS = 400  # [-] log-spaced points of that grid
_FIT_F_MAX = 0.4  # [1/dt] highest frequency of that grid, as a fraction of the sample rate
_FIT_EXTRA_ZEROS = 4  # [-] extra numerator degree (poles at z = 0) of the fitted part


def _check_dt(dt: float) -> float:
    """Return ``dt`` as float if it is a real number in [DT_MIN, DT_MAX], else raise."""
    allowed = f"a real number in [{DT_MIN}, {DT_MAX}] s"
    if isinstance(dt, bool) or not isinstance(dt, int | float | np.integer | np.floating):
        raise ValueError(f"dt must be {allowed}, got {dt!r}")
    value = float(dt)
    if not (math.isfinite(value) and DT_MIN <= value <= DT_MAX):
        raise ValueError(f"dt must be {allowed}, got {dt!r}")
    return value


def _analog_sections() -> list[tuple[np.ndarray, np.ndarray]]:
    """Wk as four analog sections ``(b, a)``, polynomials in s, highest power first.

    Order: high-pass, low-pass, acceleration-velocity transition, upward step (the gain
    K is folded into the step).
    """
    w1, w2, w3, w4, w5, w6 = (2.0 * math.pi * f for f in (_F1, _F2, _F3, _F4, _F5, _F6))
    return [
        (np.array([1.0, 0.0, 0.0]), np.array([1.0, w1 / _Q1, w1**2])),
        (np.array([0.0, 0.0, w2**2]), np.array([1.0, w2 / _Q2, w2**2])),
        (np.array([0.0, 1.0 / w3, 1.0]), np.array([1.0 / w4**2, 1.0 / (_Q4 * w4), 1.0])),
        (
            _K * (w5 / w6) ** 2 * np.array([1.0 / w5**2, 1.0 / (_Q5 * w5), 1.0]),
            np.array([1.0 / w6**2, 1.0 / (_Q6 * w6), 1.0]),
        ),
    ]


def wk_response(f: ArrayLike) -> np.ndarray:
    r"""Complex frequency response of the analog Wk weighting (ISO 2631-1:1997 Annex A).

    With :math:`s = 2\pi i f` and :math:`\omega_k = 2\pi f_k`,
    :math:`W_k(s) = H_h(s)\,H_l(s)\,H_t(s)\,H_s(s)`, where

    .. math::

        H_h &= \frac{1}{1 + \sqrt{2}\,\omega_1/s + (\omega_1/s)^2}
            && \text{band-limiting high-pass, } f_1 = 0.4\ \text{Hz} \\
        H_l &= \frac{1}{1 + \sqrt{2}\,s/\omega_2 + (s/\omega_2)^2}
            && \text{band-limiting low-pass, } f_2 = 100\ \text{Hz} \\
        H_t &= \frac{1 + s/\omega_3}{1 + s/(Q_4\omega_4) + (s/\omega_4)^2}
            && \text{a-v transition, } f_3 = f_4 = 12.5\ \text{Hz},\ Q_4 = 0.63 \\
        H_s &= K\,\frac{1 + s/(Q_5\omega_5) + (s/\omega_5)^2}
                      {1 + s/(Q_6\omega_6) + (s/\omega_6)^2}
               \left(\frac{\omega_5}{\omega_6}\right)^2
            && \text{upward step, } f_5 = 2.37,\ f_6 = 3.35\ \text{Hz},\
               Q_5 = Q_6 = 0.91,\ K = 1

    Parameters
    ----------
    f : array_like, any shape
        Frequencies [Hz], real and finite. Negative frequencies give the complex conjugate.

    Returns
    -------
    numpy.ndarray, complex128, same shape as ``f``
        Wk(2 pi i f) [-]; ``abs()`` of it is the weighting factor of ISO 2631-1 Table 3.

    Raises
    ------
    ValueError
        If ``f`` is not real or not finite.
    """
    freq = np.asarray(f)
    if freq.dtype.kind not in "iuf" or not np.all(np.isfinite(freq)):
        raise ValueError(f"f must be real and finite frequencies [Hz], got {f!r}")
    s = 2j * math.pi * freq.astype(np.float64)
    h = np.ones_like(s)
    for b, a in _analog_sections():
        h *= np.polyval(b, s) / np.polyval(a, s)
    return h


def _matched_poles(a: np.ndarray, dt: float) -> np.ndarray:
    """Roots of the analog denominator ``a`` mapped to the z-plane by z = exp(s dt)."""
    return np.exp(np.roots(a) * dt)


def _analog_gain(b: np.ndarray, a: np.ndarray, f: np.ndarray | float) -> np.ndarray:
    """Magnitude of the analog section ``b(s) / a(s)`` at frequencies ``f`` [Hz]."""
    s = 2j * math.pi * np.asarray(f, dtype=np.float64)
    return np.abs(np.polyval(b, s) / np.polyval(a, s))


def _high_pass_section(b: np.ndarray, a: np.ndarray, dt: float) -> np.ndarray:
    """SOS row: matched poles, double zero at z = 1, gain matched at f1."""
    den = np.real(np.poly(_matched_poles(a, dt)))
    num = np.array([1.0, -2.0, 1.0])
    z_inv = np.exp(-2j * math.pi * _F1 * dt)
    digital = abs(np.polyval(num[::-1], z_inv) / np.polyval(den[::-1], z_inv))
    return np.concatenate([num * _analog_gain(b, a, _F1) / digital, den])


def _step_section(b: np.ndarray, a: np.ndarray, dt: float) -> np.ndarray:
    """SOS row: matched poles, magnitude matched at 0, sqrt(f5 f6) and Nyquist.

    The squared magnitude of ``b0 + b1 z^-1 + b2 z^-2`` is linear in three unknowns on the
    basis (cos^2(w/2), sin^2(w/2), sin^2 w) (M. Vicanek, "Matched second order digital
    filters", 2016); three matched frequencies fix them; the minimum-phase factor is taken.
    """
    den = np.real(np.poly(_matched_poles(a, dt)))
    freqs = np.array([0.0, math.sqrt(_F5 * _F6), 0.5 / dt])
    w = 2.0 * math.pi * freqs * dt
    phi1 = np.sin(w / 2.0) ** 2
    phi0 = 1.0 - phi1
    phi2 = 4.0 * phi0 * phi1
    a1, a2 = den[1], den[2]
    den_sq = (1 + a1 + a2) ** 2 * phi0 + (1 - a1 + a2) ** 2 * phi1 - 4 * a2 * phi2
    target = _analog_gain(b, a, freqs) ** 2 * den_sq
    big_b0, big_b1, big_b2 = np.linalg.solve(np.column_stack([phi0, phi1, phi2]), target)
    root0, root1 = math.sqrt(max(big_b0, 0.0)), math.sqrt(max(big_b1, 0.0))
    half_sum = 0.5 * (root0 + root1)
    b0 = 0.5 * (half_sum + math.sqrt(max(half_sum**2 + big_b2, 0.0)))
    return np.concatenate([[b0, 0.5 * (root0 - root1), -big_b2 / (4.0 * b0)], den])


def _fitted_sections(sections: list[tuple[np.ndarray, np.ndarray]], dt: float) -> np.ndarray:
    """SOS rows for a product of analog sections: matched poles, least-squares zeros.

    The poles are the matched analog ones plus ``_FIT_EXTRA_ZEROS`` poles at z = 0. The
    numerator's squared magnitude, a cosine series, is fitted to the analog squared magnitude
    times the denominator's, by relative least squares on 0 Hz and a log grid from 1 Hz to
    0.4/dt; its minimum-phase spectral factor is the numerator.
    """
    poles = np.concatenate(
        [_matched_poles(a, dt) for _, a in sections] + [np.zeros(_FIT_EXTRA_ZEROS)]
    )
    den = np.real(np.poly(poles))
    lags = np.arange(den.size)
    freqs = np.concatenate([[0.0], np.geomspace(_FIT_F_MIN, _FIT_F_MAX / dt, _FIT_POINTS)])
    w = 2.0 * math.pi * freqs * dt
    analog_sq = np.ones_like(freqs)
    for b, a in sections:
        analog_sq *= _analog_gain(b, a, freqs) ** 2
    target = analog_sq * np.abs(np.exp(-1j * np.outer(w, lags)) @ den) ** 2
    basis = np.cos(np.outer(w, lags)) * np.where(lags == 0, 1.0, 2.0)
    weight = 1.0 / target
    autocorr = np.linalg.lstsq(basis * weight[:, None], target * weight, rcond=None)[0]
    roots = np.roots(np.concatenate([autocorr[::-1], autocorr[1:]]))
    num = np.real(np.poly(roots[np.argsort(np.abs(roots))[: den.size - 1]]))
    num *= math.sqrt(autocorr[0] / np.sum(num**2))
    return scipy.signal.zpk2sos(np.roots(num), poles, num[0])


def wk_sos(dt: float) -> np.ndarray:
    """Causal digital Wk filter for sample step ``dt``, as second-order sections.

    Every analog pole is mapped exactly, z = exp(s dt), so the filter keeps the analog
    dynamics; the zeros are chosen for the gain:

    * high-pass (0.4 Hz): double zero at z = 1 (the analog zeros at s = 0), gain matched
      at 0.4 Hz;
    * upward step (2.37 / 3.35 Hz): numerator matched in magnitude at 0 Hz, sqrt(f5 f6)
      and Nyquist (Vicanek 2016);
    * low-pass (100 Hz) and a-v transition (12.5 Hz) together, with 4 extra poles at
      z = 0: an 8th-order numerator fitted by relative least squares to the analog
      magnitude from 0 Hz to 0.4/dt, taken minimum-phase. No section is dropped: at
      ``dt = 5 ms`` the 100 Hz low-pass sits at Nyquist, its matched poles are still
      valid and the fit absorbs it (a bilinear design fails there);
    * a pure one-sample delay. The band-limited analog Wk lags the minimum-phase digital
      fit by about one sample (1.07 dt at 1 ms, 0.76 dt at 5 ms); with the delay the
      filter output follows :func:`wk_weighted` sample by sample (RMS difference on white
      noise 1.3 % at 1 ms, 1.2 % at 2 ms, 15 % at 5 ms; a_w agrees to 0.02 %).

    Gain error against ``abs(wk_response)``, maximum from 0.1 Hz to 0.4/dt: 0.0014 % at
    1 ms, 0.003 % at 2 ms, 0.015 % at 5 ms (< 0.02 % for every dt in range). Against the
    3-digit ISO table up to min(80 Hz, 0.4/dt): 0.28 %, which is the table's rounding.
    Between 0.4/dt and Nyquist the digital gain levels off, as a digital gain must (at
    5 ms: 0.113 against 0.089 at 100 Hz).

    Parameters
    ----------
    dt : float
        Sample step [s], in [DT_MIN, DT_MAX].

    Returns
    -------
    numpy.ndarray, shape (n_sections, 6), float64
        Rows ``[b0, b1, b2, 1, a1, a2]``, the ``scipy.signal.sosfilt`` convention;
        currently 7 sections.

    Raises
    ------
    ValueError
        If ``dt`` is not a finite number in [DT_MIN, DT_MAX].
    """
    dt = _check_dt(dt)
    high_pass, low_pass, transition, step = _analog_sections()
    sos = np.vstack(
        [
            _high_pass_section(*high_pass, dt),
            _fitted_sections([low_pass, transition], dt),
            _step_section(*step, dt),
            [0.0, 1.0, 0.0, 1.0, 0.0, 0.0],
        ]
    )
    return np.ascontiguousarray(sos, dtype=np.float64)


@numba.njit(cache=True)
def _sos_step_batch(sos: np.ndarray, zi: np.ndarray, x: np.ndarray, y: np.ndarray) -> None:
    """``y[i] = sos_step(sos, zi[i], x[i])`` for every batch member i."""
    for i in range(x.shape[0]):
        y[i] = sos_step_at(sos, zi, i, x[i])


class WkFilter:
    """Causal, stateful, batched Wk weighting of an acceleration, one sample per call.

    Runs the digital filter of :func:`wk_sos` through :func:`road_env.sos.sos_step_at` for
    ``n`` independent signals (e.g. the members of a vector environment). The state starts
    at zero (the signal is taken as zero before the first sample).

    Parameters
    ----------
    dt : float
        Sample step [s], in [DT_MIN, DT_MAX].
    n : int, default 1
        Number of independent signals, >= 1.

    Attributes
    ----------
    dt : float
        Sample step [s].
    n : int
        Batch size.
    sos : numpy.ndarray, shape (n_sections, 6), float64
        The filter, ``wk_sos(dt)``.
    zi : numpy.ndarray, shape (n, n_sections, 2), float64
        Filter states, one ``sosfilt`` state per batch member.

    Raises
    ------
    ValueError
        If ``dt`` is not a finite number in [DT_MIN, DT_MAX] or ``n`` is not an integer >= 1.

    Examples
    --------
    >>> f = WkFilter(dt=1e-3, n=2)
    >>> f.step([0.0, 1.0]).shape
    (2,)
    """

    def __init__(self, dt: float, n: int = 1) -> None:
        self.dt = _check_dt(dt)
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
            raise ValueError(f"n must be an integer >= 1, got {n!r}")
        self.n = int(n)
        self.sos = wk_sos(self.dt)
        self.zi = np.zeros((self.n, self.sos.shape[0], 2))

    def step(self, x: ArrayLike) -> np.ndarray:
        """Filter one sample of each signal.

        Parameters
        ----------
        x : array_like, shape (n,)
            Unweighted acceleration of each batch member at this sample [m/s^2].

        Returns
        -------
        numpy.ndarray, shape (n,), float64
            Wk-weighted acceleration [m/s^2].

        Raises
        ------
        ValueError
            If ``x`` does not have shape (n,) or is not real.
        """
        xs = np.asarray(x)
        if xs.shape != (self.n,) or xs.dtype.kind not in "iuf":
            raise ValueError(
                f"x must be a real array of shape ({self.n},), got shape {xs.shape} "
                f"and dtype {xs.dtype}"
            )
        y = np.empty(self.n)
        _sos_step_batch(self.sos, self.zi, np.ascontiguousarray(xs, dtype=np.float64), y)
        return y

    def reset(self, mask: np.ndarray | None = None) -> None:
        """Zero the filter state of all batch members, or of those where ``mask`` is True.

        Parameters
        ----------
        mask : numpy.ndarray of bool, shape (n,), optional
            Members to reset; ``None`` resets all.

        Raises
        ------
        ValueError
            If ``mask`` is not a boolean array of shape (n,).
        """
        if mask is None:
            self.zi[...] = 0.0
            return
        m = np.asarray(mask)
        if m.dtype != np.bool_ or m.shape != (self.n,):
            raise ValueError(
                f"mask must be None or a bool array of shape ({self.n},), got shape "
                f"{m.shape} and dtype {m.dtype}"
            )
        self.zi[m] = 0.0


def _check_acceleration(acceleration: ArrayLike) -> np.ndarray:
    """Return the record as float64 (n,), n >= 2, finite, or raise ValueError."""
    acc = np.asarray(acceleration)
    if acc.dtype.kind not in "iuf":
        raise ValueError(f"acceleration must be real numbers [m/s^2], got dtype {acc.dtype}")
    if acc.ndim != 1 or acc.size < 2:
        raise ValueError(f"acceleration must be 1-D with at least 2 samples, got shape {acc.shape}")
    if not np.all(np.isfinite(acc)):
        bad = int(np.flatnonzero(~np.isfinite(acc))[0])
        raise ValueError(f"acceleration must be finite, got {acc[bad]!r} at index {bad}")
    return acc.astype(np.float64)


def wk_weighted(acceleration: ArrayLike, dt: float) -> np.ndarray:
    """Wk-weighted acceleration of a record, by the analog response in the frequency domain.

    The record is zero padded by 15 s (time aliasing of the weighting's impulse response
    below 1e-11 of its peak), transformed, multiplied by :func:`wk_response` at the FFT
    frequencies and transformed back; the first ``n`` samples are returned. This is the
    analog Wk, band-limited to Nyquist, applied to the record taken as zero before its
    start: the gain is exact at every frequency below Nyquist, for any ``dt``.

    Parameters
    ----------
    acceleration : array_like, shape (n,)
        Vertical acceleration [m/s^2], n >= 2, finite. A constant offset (gravity) must be
        removed beforehand: it acts as a step at t = 0.
    dt : float
        Sample step [s], in [DT_MIN, DT_MAX].

    Returns
    -------
    numpy.ndarray, shape (n,), float64
        Weighted acceleration a_w(t) [m/s^2].

    Raises
    ------
    ValueError
        If ``acceleration`` is not 1-D, real, finite with >= 2 samples, or ``dt`` is not a
        finite number in [DT_MIN, DT_MAX].
    """
    acc = _check_acceleration(acceleration)
    dt = _check_dt(dt)
    n = acc.size
    n_fft = scipy.fft.next_fast_len(n + math.ceil(_FFT_PAD / dt), real=True)
    spectrum = scipy.fft.rfft(acc, n_fft)
    spectrum *= wk_response(scipy.fft.rfftfreq(n_fft, dt))
    return scipy.fft.irfft(spectrum, n_fft)[:n]


def comfort_category(a_w: float) -> str:
    """Comfort reaction to a weighted RMS acceleration, ISO 2631-1:1997 Annex C.

    Annex C gives overlapping ranges: < 0.315 not uncomfortable; 0.315-0.63 a little
    uncomfortable; 0.5-1 fairly uncomfortable; 0.8-1.6 uncomfortable; 1.25-2.5 very
    uncomfortable; > 2 extremely uncomfortable [m/s^2]. Where two ranges overlap the
    boundary is the midpoint of the overlap, so the categories are
    ``[0, 0.315)``, ``[0.315, 0.565)``, ``[0.565, 0.9)``, ``[0.9, 1.425)``,
    ``[1.425, 2.25)``, ``[2.25, inf)``; a value on a boundary takes the upper category.

    Parameters
    ----------
    a_w : float
        Frequency-weighted RMS acceleration [m/s^2], finite and >= 0.

    Returns
    -------
    str
        One of the six Annex C phrases.

    Raises
    ------
    ValueError
        If ``a_w`` is negative, not finite or not a real number.
    """
    if isinstance(a_w, bool) or not isinstance(a_w, int | float | np.integer | np.floating):
        raise ValueError(f"a_w must be a real number >= 0 [m/s^2], got {a_w!r}")
    if not (math.isfinite(a_w) and a_w >= 0.0):
        raise ValueError(f"a_w must be finite and >= 0 [m/s^2], got {a_w!r}")
    return _CATEGORIES[int(np.searchsorted(_CATEGORY_BOUNDS, a_w, side="right"))]


@dataclass(frozen=True)
class ComfortReport:
    """ISO 2631-1 evaluation of one vertical acceleration record (Wk weighting).

    Attributes
    ----------
    a_w : float
        Frequency-weighted RMS acceleration [m/s^2], ISO 2631-1 6.1.
    vdv : float
        Fourth-power vibration dose value [m/s^1.75], ISO 2631-1 6.3.
    mtvv : float
        Maximum transient vibration value [m/s^2]: maximum of the 1 s running RMS
        (linear integration, ISO 2631-1 6.3) over the windows inside the record;
        for a record shorter than 1 s, the RMS of the whole record.
    crest_factor : float
        max |a_w(t)| / a_w [-]; 0 when a_w is 0.
    category : str
        Comfort reaction, ISO 2631-1 Annex C (see :func:`comfort_category`).
    duration : float
        Record length n dt [s].
    dt : float
        Sample step [s].
    """

    a_w: float
    vdv: float
    mtvv: float
    crest_factor: float
    category: str
    duration: float
    dt: float

    @property
    def mtvv_ratio(self) -> float:
        """MTVV / a_w [-]; above 1.5 ISO 2631-1 6.3 asks for its additional methods."""
        return self.mtvv / self.a_w if self.a_w > 0.0 else 0.0

    @property
    def vdv_ratio(self) -> float:
        """VDV / (a_w T^(1/4)) [-]; above 1.75 ISO 2631-1 6.3 asks for its additional methods."""
        return self.vdv / (self.a_w * self.duration**0.25) if self.a_w > 0.0 else 0.0

    def __str__(self) -> str:
        """Readable multi-line report, with the applicability checks of ISO 2631-1 6.2-6.3."""
        basic_ok = self.crest_factor <= 9.0 and self.mtvv_ratio <= 1.5 and self.vdv_ratio <= 1.75
        rows = [
            ("record", f"{self.duration:.3f} s at dt = {1e3 * self.dt:g} ms"),
            ("a_w", f"{self.a_w:.4g} m/s^2"),
            ("VDV", f"{self.vdv:.4g} m/s^1.75"),
            ("MTVV (1 s)", f"{self.mtvv:.4g} m/s^2"),
            ("crest factor", f"{self.crest_factor:.3g}  (basic method limit 9)"),
            ("MTVV / a_w", f"{self.mtvv_ratio:.3g}  (limit 1.5)"),
            ("VDV / (a_w T^1/4)", f"{self.vdv_ratio:.3g}  (limit 1.75)"),
            ("basic method", "sufficient" if basic_ok else "NOT sufficient, see ISO 2631-1 6.3"),
            ("comfort (Annex C)", self.category),
        ]
        lines = ["ISO 2631-1 comfort evaluation, vertical (Wk)"]
        lines += [f"  {label:<18} {value}" for label, value in rows]
        return "\n".join(lines)


def iso2631(acceleration: ArrayLike, dt: float) -> ComfortReport:
    """Evaluate a vertical seat acceleration record by ISO 2631-1:1997 with Wk.

    The record is weighted by the analog Wk applied in the frequency domain
    (:func:`wk_weighted`: exact gain below Nyquist, causal, zero before the record starts;
    nothing is discarded, so start-up transients count). From the weighted signal
    ``y`` (n samples):
    ``a_w = sqrt(mean(y^2))``, ``vdv = (sum(y^4) dt)^(1/4)``,
    ``mtvv = max`` over the length-round(1 s / dt) windows of their RMS,
    ``crest_factor = max|y| / a_w``.

    Parameters
    ----------
    acceleration : array_like, shape (n,)
        Vertical acceleration at the seat [m/s^2], n >= 2, finite, without gravity.
    dt : float
        Sample step [s], in [DT_MIN, DT_MAX]; larger steps are refused because Nyquist would
        fall below the 100 Hz band limit of Wk.

    Returns
    -------
    ComfortReport
        The values above, the Annex C category, ``duration = n dt`` and ``dt``.

    Raises
    ------
    ValueError
        If ``acceleration`` is not 1-D, real, finite with >= 2 samples, or ``dt`` is not a
        finite number in [DT_MIN, DT_MAX].

    Examples
    --------
    >>> t = np.arange(60000) * 1e-3
    >>> report = iso2631(np.sin(2 * np.pi * 5.0 * t), dt=1e-3)
    >>> round(report.a_w, 2), report.category
    (0.73, 'fairly uncomfortable')
    """
    y = wk_weighted(acceleration, dt)
    dt = float(dt)
    n = y.size
    y2 = y * y
    a_w = math.sqrt(float(np.mean(y2)))
    vdv = float(np.sum(y2 * y2) * dt) ** 0.25
    window = max(1, round(_MTVV_WINDOW / dt))
    if n <= window:
        mtvv = a_w
    else:
        cumulative = np.concatenate([[0.0], np.cumsum(y2)])
        running = (cumulative[window:] - cumulative[:-window]) / window
        mtvv = math.sqrt(max(float(np.max(running)), 0.0))
    peak = float(np.max(np.abs(y)))
    return ComfortReport(
        a_w=a_w,
        vdv=vdv,
        mtvv=mtvv,
        crest_factor=peak / a_w if a_w > 0.0 else 0.0,
        category=comfort_category(a_w),
        duration=n * dt,
        dt=dt,
    )
