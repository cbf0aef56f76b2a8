"""ISO 8608 random road profiles, the rear-wheel delay and deterministic road events.

A road is a function of distance ``s`` (m) and of a seed. It is generated once on a fixed
spatial grid of step :data:`SPATIAL_STEP` starting at ``s = 0``, and then sampled at the
distances ``s_k = speed * dt * k`` the front wheel reaches at the times ``t_k = k * dt``.
Speed, time step and duration therefore choose *where the road is read*, never *which road*
it is: the same seed gives the same road in space at every speed and time step, and a longer
duration extends the profile without changing its first samples.

Spectrum (ISO 8608 fitted PSD; one-sided displacement PSD in m^3)

.. math::

    G_d(n) = G_d(n_0) \\left(\\frac{n}{n_0}\\right)^{-w}, \\qquad n_0 = 0.1\\ \\mathrm{cycles/m},
    \\quad w = 2,

with the low cut-off :data:`N00` used by practical generators
(``G_d(n_0) n_0^2 / (n^2 + n_{00}^2)``) and a low-pass at :data:`CONTACT_PATCH_CUTOFF`
for the tyre's enveloping of short wavelengths.

The rear wheel reads the same road ``wheelbase`` metres later: use
:func:`rear_wheel_profile` for it. Bumps and potholes (:func:`bump_profile`,
:func:`pothole_profile`) are sampled on the same time grid and add to a random road.
"""

from __future__ import annotations

import functools
import math
import numbers

import numpy as np
from numba import njit
from scipy import signal

from road_env.sos import sos_section
from road_env.validation import check_nonnegative, check_positive

__all__ = [
    "N0",
    "N00",
    "WAVINESS",
    "ROAD_CLASSES",
    "SPATIAL_STEP",
    "CONTACT_PATCH_CUTOFF",
    "LOWPASS_ORDER",
    "MARGIN",
    "HARMONIC_BASE_POINTS",
    "METHODS",
    "iso8608_profile",
    "rear_wheel_profile",
    "bump_profile",
    "pothole_profile",
    "sample_times",
]

N0: float = 0.1
"""Reference spatial frequency n0 of ISO 8608 (cycles/m)."""

N00: float = 0.011
"""Low cut-off n00 of the generated spectrum (cycles/m); the lower end of the ISO band."""

WAVINESS: float = 2.0
"""Waviness w of ISO 8608: ``G_d(n) = G_d(n0) (n / n0)**-w`` (dimensionless)."""

ROAD_CLASSES: dict[str, float] = {
    "A": 16e-6,
    "B": 64e-6,
    "C": 256e-6,
    "D": 1024e-6,
    "E": 4096e-6,
    "F": 16384e-6,
    "G": 65536e-6,
    "H": 262144e-6,
}
"""``G_d(n0)`` (m^3) of each ISO 8608 road class, the geometric mean of the class.

The ISO 8608 class table (the paper's Table 2) gives, per class, a lower limit, a geometric
mean and an upper limit of ``G_d(n0)``, each class 4 times the previous one (A: upper limit
32e-6 m^3, geometric mean 16e-6 m^3; B: 32e-6 to 128e-6 m^3, mean 64e-6 m^3; ...). We use
the geometric mean (values A-E from the table, F-H extended by the same factor 4). Some
public code uses the upper limit instead, which is a factor 2 (3 dB) more in the spectrum and
sqrt(2) more in the RMS.
"""

SPATIAL_STEP: float = 0.01
"""Step of the spatial grid every road is generated on (m)."""

CONTACT_PATCH_CUTOFF: float = 4.0
"""Cut-off of the low-pass applied above the ISO band (cycles/m); a wavelength of 0.25 m.

A tyre does not follow road wavelengths shorter than about its contact-patch length (0.1 to
0.25 m for a passenger car): it envelops them (ISO 8608 notes that the enveloping effect
of the tyre acts as a low-pass filter). The model spectrum keeps falling as ``n**-2``
without end, so its slope spectrum ``(2 pi n)**2 G_d(n)`` is flat up to the grid's Nyquist
frequency and the RMS road velocity ``v dh/ds`` would grow as the step is refined. The
low-pass makes the profile smooth, so the vehicle's response converges with the time step.

Filter: Butterworth of order :data:`LOWPASS_ORDER` on the grid, applied forward and
backward from rest (zero phase; :func:`zero_phase_sample`), with :data:`MARGIN` of grid at
both ends to absorb the start-up transients. The PSD is multiplied by ``|H(n)|**4``
(-6 dB at the cut-off, -48 dB at twice the cut-off). At 2.83 cycles/m, the top of the ISO
band, the loss is 0.5 dB; the ISO octave bands up to 2 cycles/m stay within 1.5 dB.
"""

LOWPASS_ORDER: int = 4
"""Order of the contact-patch Butterworth low-pass (applied twice: zero phase)."""

MARGIN: float = 20.0
"""Road generated before ``s = 0`` and beyond the last sample (m), "white_noise" method.

The zero-phase filter's end transients decay within about 2 m (slowest pole: e-folding
length 1 / (2 pi fc sin(pi / 8)) = 0.1 m); 20 m puts them below round-off at every sample.
"""

HARMONIC_BASE_POINTS: int = 2**18
"""Grid points of one period of a "harmonic" road (2621.44 m at :data:`SPATIAL_STEP`)."""

METHODS: tuple[str, ...] = ("white_noise", "harmonic")
"""Valid values of the ``method`` argument of :func:`iso8608_profile`."""

_SOS = signal.butter(LOWPASS_ORDER, CONTACT_PATCH_CUTOFF, fs=1.0 / SPATIAL_STEP, output="sos")
_MARGIN_POINTS = round(MARGIN / SPATIAL_STEP)


def _num_samples(duration: float, dt: float) -> int:
    """Number of samples ``round(duration / dt)``; at least one."""
    n = round(duration / dt)
    if n < 1:
        raise ValueError(
            f"duration / dt must give at least one sample, got duration={duration!r} s, dt={dt!r} s"
        )
    return n


def _distances(speed: float, duration: float, dt: float) -> np.ndarray:
    """Distances ``s_k = speed * dt * k`` (m), shape (round(duration / dt),), validated."""
    speed = check_positive("speed", speed, "m/s")
    duration = check_positive("duration", duration, "s")
    dt = check_positive("dt", dt, "s")
    return (speed * dt) * np.arange(_num_samples(duration, dt), dtype=np.float64)


def sample_times(duration: float, dt: float) -> np.ndarray:
    """Sample times of every profile of this module.

    Parameters
    ----------
    duration : float
        Length of the record (s), positive and finite.
    dt : float
        Time step (s), positive and finite.

    Returns
    -------
    t : ndarray, shape (round(duration / dt),)
        ``t_k = k * dt`` (s), k = 0 .. n-1.
    """
    duration = check_positive("duration", duration, "s")
    dt = check_positive("dt", dt, "s")
    return dt * np.arange(_num_samples(duration, dt), dtype=np.float64)


def _resolve_gd(road_class: str | None, gd: float | None) -> float:
    """``G_d(n0)`` (m^3) from exactly one of ``road_class`` and ``gd``."""
    if (road_class is None) == (gd is None):
        raise ValueError(
            f"give exactly one of road_class and gd, got road_class={road_class!r}, gd={gd!r}"
        )
    if gd is not None:
        return check_positive("gd", gd, "m^3")
    if not isinstance(road_class, str):
        raise TypeError(
            f"road_class must be a str among {', '.join(ROAD_CLASSES)} or None, "
            f"got {type(road_class).__name__} {road_class!r}"
        )
    key = road_class.strip().upper()
    if key not in ROAD_CLASSES:
        raise ValueError(
            f"road_class must be one of {', '.join(ROAD_CLASSES)} (case-insensitive), "
            f"got {road_class!r}"
        )
    return ROAD_CLASSES[key]


def _make_rng(seed: int | np.random.Generator | None) -> np.random.Generator:
    """The Generator itself, or ``np.random.default_rng(seed)`` for an int or None."""
    if isinstance(seed, np.random.Generator):
        return seed
    if seed is None:
        return np.random.default_rng()
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral):
        raise TypeError(
            "seed must be an int, a numpy.random.Generator or None, "
            f"got {type(seed).__name__} {seed!r}"
        )
    if seed < 0:
        raise ValueError(f"seed must be a non-negative int, got {seed!r}")
    return np.random.default_rng(int(seed))


def ou_constants(gd: float) -> tuple[float, float, float]:
    """``(sd, a, c)`` of Eq. 15 with the low cut on the grid: the stationary standard
    deviation (m) and the exact one-step transition ``q_j = a q_{j-1} + c e_j``.

    ``dq/ds = -2 pi n00 q + 2 pi n0 sqrt(gd) w(s)`` with ``w`` of one-sided PSD 1 is an
    Ornstein-Uhlenbeck process of one-sided PSD ``gd n0**2 / (n**2 + n00**2)`` and variance
    ``pi gd n0**2 / (2 n00)`` (m^2). Its exact transition over one grid step is an AR(1).
    """
    var = math.pi * gd * N0**2 / (2.0 * N00)  # stationary variance [m^2]
    a = math.exp(-2.0 * math.pi * N00 * SPATIAL_STEP)
    return math.sqrt(var), a, math.sqrt(var * (1.0 - a * a))


@njit(cache=True, nogil=True)
def ar1(q, a, c, e, out):
    """``out[j] = a out[j-1] + c e[j]`` from ``out[-1] = q`` (the OU transition); returns
    the last value."""
    for j in range(e.size):
        q = a * q + c * e[j]
        out[j] = q
    return q


def _white_noise_grid(gd: float, n_grid: int, rng: np.random.Generator) -> np.ndarray:
    """The raw (unfiltered) grid of Eq. 15 from ``s = -MARGIN``, normals drawn in order;
    shape (n_grid,)."""
    sd, a, c = ou_constants(gd)
    e = rng.standard_normal(n_grid)
    q = np.empty(n_grid)
    q[0] = sd * e[0]  # stationary initial draw
    ar1(q[0], a, c, e[1:], q[1:])
    return q


FILTER_LANES = 8
"""Roads the zero-phase filter runs side by side (:func:`zero_phase_lanes`)."""


@njit(inline="always")
def _filter_row(w, j, sos, z):
    """Row j of ``w`` through the sections ``sos``, every lane, states ``z`` (n_sec, 2,
    FILTER_LANES) in place."""
    for q in range(sos.shape[0]):
        b0, b1, b2, a1, a2 = sos[q, 0], sos[q, 1], sos[q, 2], sos[q, 4], sos[q, 5]
        for ln in range(FILTER_LANES):
            w[j, ln], z[q, 0, ln], z[q, 1, ln] = sos_section(
                b0, b1, b2, a1, a2, w[j, ln], z[q, 0, ln], z[q, 1, ln])


@njit(cache=True, nogil=True)
def zero_phase_lanes(w, sos):
    """The contact-patch filter forward then backward over each column of ``w`` (m,
    FILTER_LANES), in place, every column from rest at both ends of the array: the columns
    are independent roads, filtered side by side (the lane loop vectorizes)."""
    z = np.zeros((sos.shape[0], 2, FILTER_LANES))
    for j in range(w.shape[0]):
        _filter_row(w, j, sos, z)
    z[:] = 0.0
    for j in range(w.shape[0] - 1, -1, -1):
        _filter_row(w, j, sos, z)


@njit(cache=True, nogil=True)
def zero_phase_sample(raw, sos, lo, margin, s, out):
    """The contact-patch filter forward and backward over ``raw`` (zero initial state; the
    ``margin`` points at either end absorb the transients; :func:`zero_phase_lanes`), then
    the filtered grid, whose point ``margin + j`` lies at ``(lo + j) * SPATIAL_STEP``, read
    by linear interpolation at the distances ``s`` (:func:`read_grid`)."""
    w = np.zeros((raw.size, FILTER_LANES))
    w[:, 0] = raw
    zero_phase_lanes(w, sos)
    read_grid(w[:, 0], 0, raw.size, lo, margin, s, out)


@njit(cache=True, nogil=True)
def read_grid(y, first, n, lo, margin, s, out):
    """Read the filtered grid ``y[first : first + n]``, whose point ``margin + j`` lies at
    ``(lo + j) * SPATIAL_STEP``, by linear interpolation at the distances ``s`` (the
    arithmetic of ``numpy.interp``)."""
    npts = n - 2 * margin
    for k in range(s.size):
        x = s[k]
        j = int(math.floor(x / SPATIAL_STEP)) - lo
        j = min(max(j, 0), npts - 2)
        while j < npts - 2 and (lo + j + 1) * SPATIAL_STEP <= x:
            j += 1
        while j > 0 and (lo + j) * SPATIAL_STEP > x:
            j -= 1
        x0 = (lo + j) * SPATIAL_STEP
        x1 = (lo + j + 1) * SPATIAL_STEP
        f0 = y[first + margin + j]
        f1 = y[first + margin + j + 1]
        if x == x0:
            out[k] = f0
        else:
            out[k] = (f1 - f0) / (x1 - x0) * (x - x0) + f0


@njit(cache=True, nogil=True)
def rear_samples(front, start, m, frac, first, hist, hist_len, out):
    """Rear-wheel samples of the front samples ``front`` beginning at time index ``start``:
    ``rear[k] = (1 - frac) F(k - m) + frac F(k - m - 1)`` with F the front samples (the
    last ``hist_len`` ones before ``start`` in ``hist``), ``first`` before the drive's
    first sample. Updates ``hist``; returns its new length."""
    n = front.size
    cap = hist.size
    # Rear sample r reads front samples j = start + r - m and j - 1. Up to r = m, they may
    # lie before the drive (the flat approach) or before this piece (the history); from
    # r = m + 1 on, both lie in this piece. The lookups are written out in the loops (a
    # helper taking the arrays would cost reference counting on every sample).
    head = min(n, m + 1)
    for r in range(head):
        j = start + r - m
        if j < 0:  # the flat approach
            out[r] = first
            continue
        if j >= start:
            hi = front[j - start]
        else:
            hi = hist[hist_len - (start - j)]
        if frac != 0.0:
            if j - 1 < 0:
                lo = first
            elif j - 1 >= start:
                lo = front[j - 1 - start]
            else:
                lo = hist[hist_len - (start - j + 1)]
            hi = (1.0 - frac) * hi + frac * lo
        out[r] = hi
    if frac == 0.0:
        for r in range(head, n):
            out[r] = front[r - m]
    else:
        for r in range(head, n):
            out[r] = (1.0 - frac) * front[r - m] + frac * front[r - m - 1]
    # The history the next piece reads: the last `cap` front samples.
    total = hist_len + n
    keep = min(cap, total)
    if n >= keep:
        for r in range(keep):
            hist[r] = front[n - keep + r]
    else:
        shift = hist_len + n - keep
        for r in range(hist_len - shift):
            hist[r] = hist[r + shift]
        for r in range(n):
            hist[hist_len - shift + r] = front[r]
    return keep




@functools.lru_cache(maxsize=4)
def _harmonic_amplitudes(n_points: int) -> np.ndarray:
    """Amplitudes (m) per unit ``sqrt(gd)`` of the harmonics k = 1 .. n_points/2 - 1.

    ``A_k = sqrt(2 G(n_k) dn)`` with ``n_k = k dn``, ``dn = 1 / (n_points SPATIAL_STEP)``,
    and ``G(n) = n0**2 / (n**2 + n00**2) |H(n)|**4``: the "white_noise" spectrum, with the
    same zero-phase low-pass ``|H|**2`` as amplitude gain.
    """
    dn = 1.0 / (n_points * SPATIAL_STEP)  # [cycles/m]
    n = dn * np.arange(1, n_points // 2)
    _, h = signal.sosfreqz(_SOS, worN=n, fs=1.0 / SPATIAL_STEP)
    psd = N0**2 / (n**2 + N00**2) * np.abs(h) ** 4  # [m^3 per unit gd]
    amplitudes = np.sqrt(2.0 * psd * dn)
    amplitudes.setflags(write=False)
    return amplitudes


def _harmonic_grid(gd: float, n_points: int, rng: np.random.Generator) -> np.ndarray:
    """One period of a random-phase harmonic road from ``s = 0``; shape (n_points,).

    ``q_j = sum_k A_k cos(2 pi k j / n_points + phi_k)``, phases uniform on [0, 2 pi),
    evaluated by an inverse real FFT.
    """
    amplitudes = math.sqrt(gd) * _harmonic_amplitudes(n_points)
    phases = rng.uniform(0.0, 2.0 * math.pi, size=amplitudes.size)
    spectrum = np.zeros(n_points // 2 + 1, dtype=np.complex128)
    # irfft: x_j = (2 / N) sum_k Re(X_k exp(2 pi i k j / N)) for 0 < k < N / 2
    spectrum[1:-1] = 0.5 * n_points * amplitudes * np.exp(1j * phases)
    return np.fft.irfft(spectrum, n=n_points)


def iso8608_profile(
    road_class: str | None,
    speed: float,
    duration: float,
    dt: float,
    seed: int | np.random.Generator | None = None,
    method: str = "white_noise",
    gd: float | None = None,
) -> np.ndarray:
    """Random ISO 8608 road elevation under the front wheel, sampled in time.

    The road is generated on the spatial grid ``j * SPATIAL_STEP`` from ``s = 0`` and read
    by linear interpolation at ``s_k = speed * dt * k``. It depends on the seed and the
    distance only (see the module docstring): the same seed gives the same road at any
    speed, time step and duration.

    Parameters
    ----------
    road_class : str or None
        ISO 8608 class "A" .. "H" (case-insensitive), see :data:`ROAD_CLASSES`; None when
        ``gd`` is given.
    speed : float
        Forward speed (m/s), positive and finite.
    duration : float
        Length of the record (s), positive and finite.
    dt : float
        Time step (s), positive and finite.
    seed : int, numpy.random.Generator or None, optional
        An int or None builds ``np.random.default_rng(seed)``. A Generator is used and
        consumed (its later draws depend on the road length).
    method : {"white_noise", "harmonic"}, optional
        ``"white_noise"`` (default): the paper's Eq. 15 with the low cut ``N00``,

        .. math:: \\frac{dq}{ds} = -2 \\pi n_{00} q + 2 \\pi n_0 \\sqrt{G_d(n_0)}\\, w(s),

        ``w`` white noise of one-sided PSD 1 (per cycles/m), discretised exactly on the grid
        (Ornstein-Uhlenbeck transition, stationary initial state), generated from
        ``s = -MARGIN`` to ``MARGIN`` beyond the last sample with the normals drawn in order,
        then low-passed. One-sided PSD ``G_d(n0) n0**2 / (n**2 + n00**2)`` times the
        low-pass ``|H(n)|**4``.

        ``"harmonic"``: sum of sinusoids at ``n_k = k / P`` for every k up to the grid's
        Nyquist frequency (50 cycles/m), uniform random phases, amplitudes
        ``sqrt(2 G(n_k) / P)`` from the same PSD (same low cut, same low-pass gain),
        computed by an inverse FFT. The road is periodic with period
        ``P = HARMONIC_BASE_POINTS * SPATIAL_STEP`` (2621.44 m), or the smallest power-of-2
        multiple of it longer than the distance driven. The invariance in speed and duration
        holds while the distance driven stays within one period length: two roads that
        need different periods are different realisations.
    gd : float or None, optional
        ``G_d(n0)`` (m^3), positive and finite, instead of ``road_class``.

    Returns
    -------
    h : ndarray of float64, shape (round(duration / dt),)
        Elevation (m) under the front wheel at ``t_k = k * dt``, k = 0 .. n-1; zero mean.

    Raises
    ------
    ValueError
        Unknown ``road_class`` or ``method``; ``speed``, ``duration``, ``dt`` or ``gd`` not
        positive and finite; both or neither of ``road_class`` and ``gd``; a negative seed.
    TypeError
        An argument of the wrong type (e.g. ``road_class=3``).

    Notes
    -----
    A discrete sample of ``w`` at step ``ds`` would have variance ``1 / (2 ds)``; the exact
    transition used here needs no such factor. Memory and time are O(distance /
    SPATIAL_STEP).

    Examples
    --------
    >>> h = iso8608_profile("C", speed=20.0, duration=10.0, dt=1e-3, seed=0)
    >>> h.shape
    (10000,)
    """
    gd_value = _resolve_gd(road_class, gd)
    s = _distances(speed, duration, dt)
    if not isinstance(method, str):
        raise TypeError(f"method must be a str, got {type(method).__name__} {method!r}")
    if method not in METHODS:
        raise ValueError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    rng = _make_rng(seed)
    ds = SPATIAL_STEP
    if method == "white_noise":
        n_grid = 2 * _MARGIN_POINTS + math.ceil(s[-1] / ds) + 2
        q = _white_noise_grid(gd_value, n_grid, rng)
        out = np.empty(s.size)
        zero_phase_sample(q, _SOS, 0, _MARGIN_POINTS, s, out)
        return out
    n_points = HARMONIC_BASE_POINTS
    while n_points * ds <= s[-1]:
        n_points *= 2
    q = _harmonic_grid(gd_value, n_points, rng)
    s_grid = np.arange(n_points + 1) * ds
    return np.interp(s, s_grid, np.append(q, q[0]))  # periodic: q(P) = q(0)


def rear_delay(delay: float) -> tuple[int, float]:
    """The rear-wheel delay (samples) as whole samples and a fraction of one; a delay within
    1e-9 samples of a whole number is taken as whole (an exact shift)."""
    whole = round(delay)
    if abs(delay - whole) <= 1e-9 * max(1.0, delay):
        return whole, 0.0
    m = math.floor(delay)
    return m, delay - m


def _check_profile(name: str, value: object) -> np.ndarray:
    """``value`` as a 1-D finite float64 array with at least one sample, else raise."""
    if not isinstance(value, np.ndarray | list | tuple):
        raise TypeError(f"{name} must be a 1-D array, got {type(value).__name__}")
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim != 1 or arr.size == 0:
        raise ValueError(f"{name} must be a non-empty 1-D array, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(
            f"{name} must be finite, got {np.count_nonzero(~np.isfinite(arr))} non-finite values"
        )
    return arr


def rear_wheel_profile(front: np.ndarray, speed: float, dt: float, wheelbase: float) -> np.ndarray:
    """Road under the rear wheel: the front profile delayed by ``wheelbase / speed``.

    ``rear[k] = front(t_k - wheelbase / speed)``, with ``front(t)`` the linear interpolation
    of the samples ``front[k]`` at ``t_k = k * dt``. Before the front profile starts
    (``t_k < wheelbase / speed``) the rear wheel is on a flat approach at height
    ``front[0]``: the car stood with both wheels at the road's start elevation. A delay
    within 1e-9 samples of a whole number is taken as whole, so the result is then an exact
    shift of ``front``.

    Parameters
    ----------
    front : array_like, shape (n,)
        Front-wheel elevation (m) at ``t_k = k * dt``, finite, n >= 1.
    speed : float
        Forward speed (m/s), positive and finite.
    dt : float
        Time step of ``front`` (s), positive and finite.
    wheelbase : float
        Distance from the front to the rear axle (m), positive and finite
        (``l_1 + l_2`` of the vehicle).

    Returns
    -------
    rear : ndarray of float64, shape (n,)
        Rear-wheel elevation (m) at the same times.
    """
    front = _check_profile("front", front)
    speed = check_positive("speed", speed, "m/s")
    dt = check_positive("dt", dt, "s")
    wheelbase = check_positive("wheelbase", wheelbase, "m")
    m, frac = rear_delay(wheelbase / speed / dt)
    rear = np.empty(front.size)
    rear_samples(front, 0, m, frac, float(front[0]), np.empty(m + 2), 0, rear)
    return rear


def bump_profile(
    height: float, length: float, start: float, speed: float, duration: float, dt: float
) -> np.ndarray:
    """A raised-cosine bump, sampled in time.

    .. math:: h(s) = \\frac{H}{2} \\left(1 - \\cos \\frac{2 \\pi (s - s_0)}{L}\\right),
              \\quad s_0 \\le s \\le s_0 + L, \\qquad h(s) = 0 \\text{ elsewhere},

    peak ``H`` at ``s_0 + L / 2``, zero slope at both ends. The bump is not low-passed.

    Parameters
    ----------
    height : float
        Height H of the bump (m), positive and finite.
    length : float
        Length L of the bump along the road (m), positive and finite.
    start : float
        Distance s0 from the start of the road to the start of the bump (m), >= 0.
    speed : float
        Forward speed (m/s), positive and finite.
    duration : float
        Length of the record (s), positive and finite.
    dt : float
        Time step (s), positive and finite.

    Returns
    -------
    h : ndarray of float64, shape (round(duration / dt),)
        Elevation (m) at ``t_k = k * dt``, i.e. at ``s_k = speed * dt * k``; adds to
        :func:`iso8608_profile` of the same speed, duration and dt.
    """
    height = check_positive("height", height, "m")
    length = check_positive("length", length, "m")
    start = check_nonnegative("start", start, "m")
    s = _distances(speed, duration, dt)
    x = s - start
    inside = (x >= 0.0) & (x <= length)
    h = np.zeros_like(s)
    h[inside] = 0.5 * height * (1.0 - np.cos(2.0 * np.pi * x[inside] / length))
    return h


def pothole_profile(
    depth: float,
    length: float,
    start: float,
    speed: float,
    duration: float,
    dt: float,
    *,
    edge_fraction: float = 0.2,
) -> np.ndarray:
    """A pothole: a flat-bottomed depression with half-cosine edges, sampled in time.

    With ``e = edge_fraction * L`` and ``x = s - s0``:

    - ``0 <= x < e``: down edge, ``h = -D/2 (1 - cos(pi x / e))``;
    - ``e <= x <= L - e``: flat bottom, ``h = -D``;
    - ``L - e < x <= L``: up edge, ``h = -D/2 (1 - cos(pi (L - x) / e))``;
    - elsewhere ``h = 0``.

    The profile and its slope are continuous. Unlike an inverted bump it spends
    ``(1 - 2 edge_fraction) L`` at full depth; ``edge_fraction = 0.5`` is the inverted
    raised cosine. The pothole is not low-passed: a tyre does not reach the bottom of a hole
    shorter than its contact patch, so keep ``e`` and ``L`` well above 0.1 m, or filter.

    Parameters
    ----------
    depth : float
        Depth D (m), positive and finite; the profile goes down to ``-D``.
    length : float
        Length L along the road at the surface (m), positive and finite.
    start : float
        Distance s0 from the start of the road to the start of the pothole (m), >= 0.
    speed : float
        Forward speed (m/s), positive and finite.
    duration : float
        Length of the record (s), positive and finite.
    dt : float
        Time step (s), positive and finite.
    edge_fraction : float, optional
        Length of each edge as a fraction of L, in (0, 0.5]; default 0.2.

    Returns
    -------
    h : ndarray of float64, shape (round(duration / dt),)
        Elevation (m) at ``t_k = k * dt``, i.e. at ``s_k = speed * dt * k``; <= 0.
    """
    depth = check_positive("depth", depth, "m")
    length = check_positive("length", length, "m")
    start = check_nonnegative("start", start, "m")
    edge_fraction = check_positive("edge_fraction", edge_fraction, "fraction of length")
    if edge_fraction > 0.5:
        raise ValueError(f"edge_fraction must be in (0, 0.5], got {edge_fraction!r}")
    s = _distances(speed, duration, dt)
    e = edge_fraction * length  # [m]
    x = s - start
    h = np.zeros_like(s)
    down = (x >= 0.0) & (x < e)
    bottom = (x >= e) & (x <= length - e)
    up = (x > length - e) & (x <= length)
    h[down] = -0.5 * depth * (1.0 - np.cos(np.pi * x[down] / e))
    h[bottom] = -depth
    h[up] = -0.5 * depth * (1.0 - np.cos(np.pi * (length - x[up]) / e))
    return h
