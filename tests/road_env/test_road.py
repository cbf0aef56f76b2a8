"""Tests of road_env.road against ISO 8608 and the definitions in its docstrings.

Spectra are compared with the ISO 8608 formula ``G_d(n0) (n / n0)**-2`` in octave bands,
never with the generator's own code.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from scipy import integrate, signal

from road_env.road import (
    CONTACT_PATCH_CUTOFF,
    HARMONIC_BASE_POINTS,
    LOWPASS_ORDER,
    SPATIAL_STEP,
    bump_profile,
    iso8608_profile,
    pothole_profile,
    rear_wheel_profile,
    sample_times,
)

METHODS = ("white_noise", "harmonic")
OCTAVE_CENTRES = (0.0625, 0.125, 0.25, 0.5, 1.0, 2.0)  # [cycles/m]
TOL_DB = 1.5


def iso_band_mean(gd: float, n1: float, n2: float) -> float:
    """Mean of the ISO 8608 PSD ``gd (n / n0)**-2`` over [n1, n2] (m^3)."""
    return gd * ISO_N0**2 / (n1 * n2)  # (1 / (n2 - n1)) * integral of gd n0^2 / n^2


@functools.cache
def welch_spatial(
    method: str, road_class: str, speed: float, dt: float, realisations: int, seed: int
) -> tuple[np.ndarray, np.ndarray]:
    """Averaged Welch PSD of 3 km roads, converted to space: (n [cycles/m], G [m^3])."""
    rng = np.random.default_rng(seed)
    duration = 3000.0 / speed  # [s]
    nperseg = round(400.0 / (speed * dt))  # 400 m segments: 0.0025 cycles/m resolution
    total = None
    for _ in range(realisations):
        h = iso8608_profile(road_class, speed, duration, dt, seed=rng, method=method)
        f, p = signal.welch(h, fs=1.0 / dt, nperseg=nperseg)
        total = p if total is None else total + p
    # G(n) = v G(f), n = f / v
    return f / speed, speed * total / realisations


def band_db(n: np.ndarray, g: np.ndarray, gd: float, n1: float, n2: float) -> float:
    """Band mean of an estimated PSD relative to the ISO band mean (dB)."""
    band = (n >= n1) & (n < n2)
    assert np.count_nonzero(band) >= 10
    return 10.0 * math.log10(g[band].mean() / iso_band_mean(gd, n1, n2))


# ISO 8608 Table 2 class limits of Gd(n0) in 1e-6 m^3 (lower, upper); A has no lower limit.
TABLE2_LIMITS = {
    "B": (32, 128),
    "C": (128, 512),
    "D": (512, 2048),
    "E": (2048, 8192),
    "F": (8192, 32768),
    "G": (32768, 131072),
    "H": (131072, 524288),
}
# Gd(n0) the generator must reproduce: the geometric mean of each class (A: 16e-6 m^3).
ISO_GD = {"A": 16e-6} | {c: math.sqrt(lo * hi) * 1e-6 for c, (lo, hi) in TABLE2_LIMITS.items()}
ISO_N0 = 0.1  # [cycles/m] ISO 8608 reference spatial frequency
N00_DOC = 0.011  # [cycles/m] the low cut-off of road_env.road's docstring


@pytest.mark.parametrize("method", METHODS)
def test_class_levels_follow_the_iso_table(method):
    """Classes A-H: the same road scaled by sqrt(Gd), Gd the geometric mean of Table 2.

    Each class is 4 times the previous one in Gd (ISO 8608), so with one seed a road of
    class X is exactly the class-A road times 2**(X - A); class A's level itself is checked
    against ISO_GD["A"] by the octave-band tests.
    """
    base = iso8608_profile("A", 20.0, 5.0, 1e-3, seed=8, method=method)
    for i, cls in enumerate("ABCDEFGH"):
        h = iso8608_profile(cls, 20.0, 5.0, 1e-3, seed=8, method=method)
        np.testing.assert_allclose(h, base * 2.0**i, rtol=1e-12, atol=1e-15 * 2.0**i)
        if cls in TABLE2_LIMITS:
            lo, hi = TABLE2_LIMITS[cls]
            assert ISO_GD[cls] == pytest.approx(math.sqrt(lo * hi) * 1e-6)
    with pytest.raises(ValueError):
        iso8608_profile("I", 20.0, 5.0, 1e-3, seed=8, method=method)


@pytest.mark.parametrize("method", METHODS)
def test_low_cutoff_flattens_the_spectrum(method):
    """Below n00 = 0.011 cycles/m the PSD follows gd n0^2 / (n^2 + n00^2), not n^-2.

    In the band 0.004-0.008 cycles/m the ISO law would be 5-6 dB higher; the generated
    spectrum sits on the cut-off formula (road_env.road's docstring).
    """
    speed, dt, seg = 20.0, 0.02, 2000.0  # 2 km segments: 0.0005 cycles/m resolution
    rng = np.random.default_rng(31)
    total, count = None, 0
    for _ in range(4):
        h = iso8608_profile("C", speed, 40_000.0 / speed, dt, seed=rng, method=method)
        f, p = signal.welch(h, fs=1.0 / dt, nperseg=round(seg / (speed * dt)))
        total = p if total is None else total + p
        count += 1
    n, g = f / speed, speed * total / count
    band = (n >= 0.004) & (n < 0.008)
    gd = ISO_GD["C"]
    with_cut = np.mean(gd * ISO_N0**2 / (n[band] ** 2 + N00_DOC**2))
    iso_law = np.mean(gd * ISO_N0**2 / n[band] ** 2)
    measured = np.mean(g[band])
    assert 10.0 * math.log10(measured / with_cut) == pytest.approx(0.0, abs=1.5)
    assert 10.0 * math.log10(iso_law / measured) > 4.0


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("road_class,seed", [("A", 11), ("D", 12)])
def test_spectrum_within_iso_octave_bands(method, road_class, seed):
    n, g = welch_spatial(method, road_class, 20.0, 1e-3, 20, seed)
    gd = ISO_GD[road_class]
    for nc in OCTAVE_CENTRES:
        n1, n2 = nc / math.sqrt(2.0), nc * math.sqrt(2.0)
        dev = band_db(n, g, gd, n1, n2)
        assert abs(dev) < TOL_DB, f"{method} {road_class}: {dev:+.2f} dB in band {nc} c/m"


def test_spectrum_at_another_speed_and_step():
    # 5 m/s, 2 ms: the samples are 0.01 m apart, another time-to-space conversion.
    n, g = welch_spatial("white_noise", "C", 5.0, 2e-3, 10, 13)
    gd = ISO_GD["C"]
    for nc in OCTAVE_CENTRES:
        dev = band_db(n, g, gd, nc / math.sqrt(2.0), nc * math.sqrt(2.0))
        assert abs(dev) < TOL_DB, f"{dev:+.2f} dB in band {nc} c/m"


@pytest.mark.parametrize("method", METHODS)
def test_lowpass_above_cutoff(method):
    n, g = welch_spatial(method, "A", 20.0, 1e-3, 20, 11)
    gd = ISO_GD["A"]
    fc = CONTACT_PATCH_CUTOFF
    at_2fc = band_db(n, g, gd, 1.9 * fc, 2.1 * fc)
    assert at_2fc < -10.0
    # Zero-phase Butterworth: |H|^4 = (1 + (n / fc)^(2N))^-2 gives about -48 dB at 2 fc.
    expected = -20.0 * math.log10(1.0 + 2.0 ** (2 * LOWPASS_ORDER))
    assert at_2fc == pytest.approx(expected, abs=1.5)
    # Falls further above.
    assert band_db(n, g, gd, 2.9 * fc, 3.1 * fc) < at_2fc - 10.0


@pytest.mark.parametrize("method", METHODS)
def test_variance_matches_spectrum_integral(method):
    # Integral of gd n0^2 / (n^2 + n00^2) over n > 0 (the low-pass removes < 0.2 %).
    gd = ISO_GD["B"]
    expected = math.pi * gd * ISO_N0**2 / (2.0 * N00_DOC)
    rng = np.random.default_rng(21)
    var = np.mean(
        [np.var(iso8608_profile("B", 25.0, 80.0, 2e-3, seed=rng, method=method)) for _ in range(10)]
    )
    # 20 km in all, correlation length 1 / (2 pi n00) = 14.5 m: a few % scatter.
    assert var == pytest.approx(expected, rel=0.1)


@pytest.mark.parametrize("method", METHODS)
def test_rms_independent_of_dt(method):
    rms = {}
    vel = {}
    for dt in (5e-4, 1e-3, 2e-3):
        h = iso8608_profile("C", 20.0, 60.0, dt, seed=3, method=method)
        rms[dt] = np.sqrt(np.mean(h**2))
        vel[dt] = np.sqrt(np.mean((np.diff(h) / dt) ** 2))
    for dt in (5e-4, 2e-3):
        assert rms[dt] == pytest.approx(rms[1e-3], rel=0.01)
        # Road velocity too: thanks to the low-pass it converges as dt shrinks.
        assert vel[dt] == pytest.approx(vel[1e-3], rel=0.03)


def test_road_velocity_matches_lowpassed_spectrum():
    # v^2 * integral of (2 pi n)^2 gd n0^2 / (n^2 + n00^2) |H(n)|^4 over n, analog H.
    gd, speed, dt = ISO_GD["C"], 20.0, 5e-4
    fc, order = CONTACT_PATCH_CUTOFF, LOWPASS_ORDER

    def slope_psd(n: float) -> float:
        return (
            (2 * math.pi * n) ** 2
            * gd
            * ISO_N0**2
            / (n**2 + N00_DOC**2)
            / (1 + (n / fc) ** (2 * order)) ** 2
        )

    slope_var, _ = integrate.quad(slope_psd, 0.0, 50.0, limit=200)
    expected = speed * math.sqrt(slope_var)
    rng = np.random.default_rng(4)
    ms = np.mean(
        [
            np.mean((np.diff(iso8608_profile("C", speed, 30.0, dt, seed=rng)) / dt) ** 2)
            for _ in range(4)
        ]
    )
    assert math.sqrt(ms) == pytest.approx(expected, rel=0.05)


@pytest.mark.parametrize("method", METHODS)
def test_road_is_a_function_of_distance_not_speed(method):
    slow = iso8608_profile("C", 10.0, 20.0, 1e-3, seed=5, method=method)
    fast = iso8608_profile("C", 20.0, 20.0, 1e-3, seed=5, method=method)
    half = fast.size // 2
    scale = np.max(np.abs(slow))
    np.testing.assert_allclose(fast[:half], slow[::2][:half], rtol=1e-12, atol=1e-12 * scale)
    assert not np.allclose(fast[:half], slow[:half])


@pytest.mark.parametrize("method", METHODS)
def test_road_is_a_function_of_distance_not_dt(method):
    coarse = iso8608_profile("C", 20.0, 10.0, 1e-3, seed=6, method=method)
    fine = iso8608_profile("C", 20.0, 10.0, 5e-4, seed=6, method=method)
    scale = np.max(np.abs(coarse))
    np.testing.assert_allclose(fine[::2], coarse, rtol=1e-12, atol=1e-12 * scale)


@pytest.mark.parametrize("method", METHODS)
def test_longer_duration_extends_the_same_road(method):
    short = iso8608_profile("E", 20.0, 10.0, 1e-3, seed=7, method=method)
    long = iso8608_profile("E", 20.0, 40.0, 1e-3, seed=7, method=method)
    assert long.size == 4 * short.size
    scale = np.max(np.abs(short))
    np.testing.assert_allclose(long[: short.size], short, rtol=1e-12, atol=1e-12 * scale)


def test_harmonic_road_longer_than_base_period():
    period = HARMONIC_BASE_POINTS * SPATIAL_STEP  # [m]
    speed, dt = 20.0, 0.512  # 10.24 m per sample: 256 samples per base period
    k = round(period / (speed * dt))
    h = iso8608_profile("A", speed, 1.2 * period / speed, dt, seed=8, method="harmonic")
    assert h.shape == (round(1.2 * k),)
    assert np.all(np.isfinite(h))
    # The period doubles: the road does not repeat after one base period.
    assert not np.allclose(h[k:], h[: h.size - k], rtol=0, atol=1e-3 * np.std(h))


def test_output_shape_dtype_and_mean():
    h = iso8608_profile("C", 15.0, 12.3, 1e-3, seed=1)
    assert h.shape == (12300,)
    assert h.dtype == np.float64
    np.testing.assert_allclose(sample_times(12.3, 1e-3), 1e-3 * np.arange(12300))


@pytest.mark.parametrize("method", METHODS)
def test_amplitude_scales_with_sqrt_gd(method):
    a = iso8608_profile("A", 20.0, 5.0, 1e-3, seed=2, method=method)
    d = iso8608_profile("d", 20.0, 5.0, 1e-3, seed=2, method=method)
    explicit = iso8608_profile(None, 20.0, 5.0, 1e-3, seed=2, method=method, gd=1024e-6)
    np.testing.assert_allclose(d, 8.0 * a, rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(explicit, d)


@pytest.mark.parametrize("method", METHODS)
def test_determinism_and_seeds(method):
    one = iso8608_profile("B", 20.0, 5.0, 1e-3, seed=42, method=method)
    again = iso8608_profile("B", 20.0, 5.0, 1e-3, seed=42, method=method)
    other = iso8608_profile("B", 20.0, 5.0, 1e-3, seed=43, method=method)
    np.testing.assert_array_equal(one, again)
    assert not np.allclose(one, other)
    # A Generator is consumed: same as its seed the first time, a new road the second.
    rng = np.random.default_rng(42)
    first = iso8608_profile("B", 20.0, 5.0, 1e-3, seed=rng, method=method)
    second = iso8608_profile("B", 20.0, 5.0, 1e-3, seed=rng, method=method)
    np.testing.assert_array_equal(first, one)
    assert not np.allclose(first, second)


def test_methods_give_different_roads():
    wn = iso8608_profile("B", 20.0, 5.0, 1e-3, seed=42, method="white_noise")
    hm = iso8608_profile("B", 20.0, 5.0, 1e-3, seed=42, method="harmonic")
    assert not np.allclose(wn, hm)


# Rear wheel


@pytest.mark.parametrize(
    "speed,dt,wheelbase,samples",
    [
        (20.0, 1e-3, 2.6, 130),  # 2.6 / 20 / 1e-3 is 130.0 in floating point
        (15.0, 1e-3, 2.7, 180),  # 180.00000000000003
        (20.0, 1e-4, 3.0, 1500),  # 1499.9999999999998
    ],
)
def test_rear_integer_delay_is_exact_shift(speed, dt, wheelbase, samples):
    rng = np.random.default_rng(0)
    front = rng.standard_normal(3000)
    rear = rear_wheel_profile(front, speed=speed, dt=dt, wheelbase=wheelbase)
    expected = np.concatenate([np.full(samples, front[0]), front[:-samples]])
    np.testing.assert_array_equal(rear, expected)
    assert rear.dtype == np.float64


def test_rear_fractional_delay_is_linear_interpolation():
    rng = np.random.default_rng(1)
    front = rng.standard_normal(2000)
    speed, dt, wheelbase = 13.7, 1e-3, 2.6
    delay = wheelbase / speed  # [s], 189.78 samples
    t = dt * np.arange(front.size)
    expected = np.interp(t - delay, t, front, left=front[0])
    rear = rear_wheel_profile(front, speed, dt, wheelbase)
    np.testing.assert_allclose(rear, expected, rtol=0, atol=1e-12)
    # Flat approach at front[0] while t_k < delay; the first sample after it is a blend.
    k0 = math.ceil(delay / dt)
    assert np.all(rear[:k0] == front[0])
    frac = k0 - delay / dt
    assert rear[k0] == pytest.approx((1 - frac) * front[0] + frac * front[1], abs=1e-12)


def test_rear_of_a_road_equals_the_road_shifted_in_space():
    speed, dt, wheelbase = 20.0, 1e-3, 2.6
    front = iso8608_profile("C", speed, 10.0, dt, seed=3)
    rear = rear_wheel_profile(front, speed, dt, wheelbase)
    # Rear at s - wheelbase: 2.6 m is 130 samples of 0.02 m.
    np.testing.assert_array_equal(rear[130:], front[:-130])


def test_rear_delay_longer_than_record():
    front = np.linspace(1.0, 2.0, 50)
    rear = rear_wheel_profile(front, speed=10.0, dt=1e-3, wheelbase=2.6)
    np.testing.assert_array_equal(rear, np.full(50, 1.0))


# Events


def test_bump_peak_position_and_extent():
    height, length, start, speed, dt = 0.08, 0.4, 5.0, 10.0, 1e-3  # 0.01 m per sample
    h = bump_profile(height, length, start, speed, 1.0, dt)
    s = speed * sample_times(1.0, dt)
    k_peak = int(np.argmax(h))
    assert s[k_peak] == pytest.approx(start + length / 2, abs=1e-9)
    assert k_peak * dt == pytest.approx((start + length / 2) / speed, abs=1e-12)
    assert h[k_peak] == pytest.approx(height, rel=1e-12)
    # Half height at a quarter of the length (raised cosine).
    assert h[np.argmin(np.abs(s - (start + length / 4)))] == pytest.approx(height / 2, rel=1e-9)
    outside = (s < start - 1e-9) | (s > start + length + 1e-9)
    assert np.all(h[outside] == 0.0)
    assert np.all(h >= 0.0)
    inside = np.flatnonzero(~outside)
    np.testing.assert_allclose(h[inside], h[inside][::-1], atol=1e-12)


def test_pothole_depth_shape_and_extent():
    depth, length, start, speed, dt = 0.05, 1.0, 3.0, 10.0, 1e-3
    h = pothole_profile(depth, length, start, speed, 1.0, dt)
    s = speed * sample_times(1.0, dt)
    assert h.min() == pytest.approx(-depth, rel=1e-12)
    assert np.all(h <= 0.0)
    outside = (s < start - 1e-9) | (s > start + length + 1e-9)
    assert np.all(h[outside] == 0.0)
    # Default edges 0.2 L: flat bottom at -depth over the middle 0.6 m.
    bottom = (s > start + 0.2 * length + 1e-9) & (s < start + 0.8 * length - 1e-9)
    np.testing.assert_allclose(h[bottom], -depth, rtol=1e-12)
    # Half depth at the middle of each edge.
    for s_mid in (start + 0.1 * length, start + 0.9 * length):
        assert h[np.argmin(np.abs(s - s_mid))] == pytest.approx(-depth / 2, rel=1e-6)
    # More volume than an inverted raised cosine of the same size (area depth * L / 2).
    area = -np.sum(h) * speed * dt
    assert area == pytest.approx(depth * length * 0.8, rel=1e-3)
    assert area > 0.6 * depth * length
    # Smooth: steps between samples bounded by the cosine edge's maximum slope.
    max_slope = depth * math.pi / 2 / (0.2 * length)
    assert np.max(np.abs(np.diff(h))) <= max_slope * speed * dt * (1 + 1e-9)


def test_pothole_edge_fraction_half_is_inverted_bump():
    args = (0.05, 1.0, 3.0, 10.0, 1.0, 1e-3)
    np.testing.assert_allclose(
        pothole_profile(*args, edge_fraction=0.5), -bump_profile(*args), atol=1e-15
    )


def test_events_compose_with_road_by_addition():
    speed, duration, dt = 20.0, 5.0, 1e-3
    road = iso8608_profile("B", speed, duration, dt, seed=0)
    bump = bump_profile(0.1, 0.4, 30.0, speed, duration, dt)
    hole = pothole_profile(0.05, 0.8, 60.0, speed, duration, dt)
    total = road + bump + hole
    assert total.shape == road.shape == bump.shape == hole.shape
    k = round(30.2 / (speed * dt))
    assert total[k] == pytest.approx(road[k] + 0.1, rel=1e-12)
    untouched = (bump == 0.0) & (hole == 0.0)
    np.testing.assert_array_equal(total[untouched], road[untouched])


# Bad arguments

GOOD = {"road_class": "C", "speed": 20.0, "duration": 1.0, "dt": 1e-3}


@pytest.mark.parametrize(
    "kwargs,exc,name,shown",
    [
        ({"road_class": "Z"}, ValueError, "road_class", "'Z'"),
        ({"road_class": "AB"}, ValueError, "road_class", "A, B, C, D, E, F, G, H"),
        ({"road_class": 3}, TypeError, "road_class", "3"),
        ({"speed": 0.0}, ValueError, "speed", "0.0"),
        ({"speed": -20.0}, ValueError, "speed", "-20.0"),
        ({"speed": math.nan}, ValueError, "speed", "nan"),
        ({"speed": "fast"}, TypeError, "speed", "'fast'"),
        ({"duration": 0.0}, ValueError, "duration", "0.0"),
        ({"duration": math.inf}, ValueError, "duration", "inf"),
        ({"duration": 1e-4}, ValueError, "duration", "0.0001"),
        ({"dt": -1e-3}, ValueError, "dt", "-0.001"),
        ({"dt": math.inf}, ValueError, "dt", "inf"),
        ({"method": "pink"}, ValueError, "method", "white_noise, harmonic"),
        ({"method": None}, TypeError, "method", "None"),
        ({"road_class": None, "gd": -1e-6}, ValueError, "gd", "-1e-06"),
        ({"road_class": None, "gd": math.nan}, ValueError, "gd", "nan"),
        ({"gd": 1e-6}, ValueError, "gd", "road_class='C'"),
        ({"road_class": None}, ValueError, "road_class", "gd=None"),
        ({"seed": "x"}, TypeError, "seed", "'x'"),
        ({"seed": 1.5}, TypeError, "seed", "1.5"),
        ({"seed": -1}, ValueError, "seed", "-1"),
    ],
)
def test_profile_bad_arguments(kwargs, exc, name, shown):
    with pytest.raises(exc) as info:
        iso8608_profile(**{**GOOD, **kwargs})
    assert name in str(info.value)
    assert shown in str(info.value)


@pytest.mark.parametrize(
    "kwargs,exc,name",
    [
        ({"front": np.zeros((3, 3))}, ValueError, "front"),
        ({"front": np.zeros(0)}, ValueError, "front"),
        ({"front": np.array([0.0, math.nan])}, ValueError, "front"),
        ({"front": "road"}, TypeError, "front"),
        ({"speed": 0.0}, ValueError, "speed"),
        ({"speed": math.inf}, ValueError, "speed"),
        ({"dt": -1e-3}, ValueError, "dt"),
        ({"wheelbase": 0.0}, ValueError, "wheelbase"),
        ({"wheelbase": math.nan}, ValueError, "wheelbase"),
        ({"wheelbase": None}, TypeError, "wheelbase"),
    ],
)
def test_rear_bad_arguments(kwargs, exc, name):
    good = {"front": np.zeros(10), "speed": 20.0, "dt": 1e-3, "wheelbase": 2.6}
    with pytest.raises(exc, match=name):
        rear_wheel_profile(**{**good, **kwargs})


EVENT_GOOD = {"length": 0.5, "start": 1.0, "speed": 10.0, "duration": 1.0, "dt": 1e-3}


@pytest.mark.parametrize(
    "func,size_name",
    [(bump_profile, "height"), (pothole_profile, "depth")],
)
@pytest.mark.parametrize(
    "name,value,exc",
    [
        ("size", 0.0, ValueError),
        ("size", -0.05, ValueError),
        ("size", math.nan, ValueError),
        ("size", "big", TypeError),
        ("length", 0.0, ValueError),
        ("length", math.inf, ValueError),
        ("start", -1.0, ValueError),
        ("start", math.nan, ValueError),
        ("speed", 0.0, ValueError),
        ("duration", -1.0, ValueError),
        ("dt", 0.0, ValueError),
    ],
)
def test_event_bad_arguments(func, size_name, name, value, exc):
    kwargs = {size_name: 0.05, **EVENT_GOOD}
    arg = size_name if name == "size" else name
    kwargs[arg] = value
    with pytest.raises(exc) as info:
        func(**kwargs)
    assert arg in str(info.value)
    assert repr(value) in str(info.value)


@pytest.mark.parametrize("value", [0.0, 0.6, math.nan])
def test_pothole_bad_edge_fraction(value):
    with pytest.raises(ValueError, match="edge_fraction"):
        pothole_profile(0.05, 0.5, 1.0, 10.0, 1.0, 1e-3, edge_fraction=value)


def test_road_stream_pieces_equal_the_one_shot_profile_for_cars_of_mixed_speeds():
    from road_env.road_stream import RoadStream

    dt, wheelbase = 1e-3, 2.7
    speeds = [8.0, 23.0, 31.0, 12.5, 23.0, 17.0, 30.0, 9.0, 26.0, 14.0, 20.0]
    stream = RoadStream(len(speeds), dt, wheelbase, "white_noise")
    for i, v in enumerate(speeds):
        stream.start(i, np.random.default_rng(100 + i), "C", v)
    pieces = (1, 2999, 3000, 1234, 1766)
    road = np.zeros((len(speeds), sum(pieces), 2))
    pos = 0
    for cnt in pieces:  # cars of different window lengths are filtered side by side
        stream.fill(list(range(len(speeds))), [cnt] * len(speeds), road, [pos] * len(speeds))
        pos += cnt
    for i, v in enumerate(speeds):
        front = iso8608_profile("C", v, pos * dt, dt, seed=np.random.default_rng(100 + i))
        np.testing.assert_array_equal(road[i, :, 0], front)
        np.testing.assert_array_equal(road[i, :, 1], rear_wheel_profile(front, v, dt, wheelbase))
