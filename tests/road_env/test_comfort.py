"""Tests of road_env.comfort against ISO 2631-1:1997 and closed-form values.

References are the standard's Table 3 (Wk at the one-third-octave frequencies), its Annex C
comfort ranges, and exact results for sinusoids: RMS = B / sqrt(2), VDV = (3 T B^4 / 8)^(1/4),
crest factor sqrt(2), with B = A |Wk(f)| the weighted amplitude.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import scipy.signal

from road_env.comfort import (
    DT_MAX,
    DT_MIN,
    WK_TABLE,
    ComfortReport,
    WkFilter,
    comfort_category,
    iso2631,
    wk_response,
    wk_sos,
    wk_weighted,
)

# The table prints 3 significant figures: rounding is at most 0.5 % of the value.
TABLE_RTOL = 0.005
FREQS = np.array(list(WK_TABLE))  # [Hz]
FACTORS = np.array(list(WK_TABLE.values()))  # [-]

# ISO 2631-1 Annex C, as printed: (lower, upper) [m/s^2] of each reaction; overlapping.
ANNEX_C = {
    "not uncomfortable": (0.0, 0.315),
    "a little uncomfortable": (0.315, 0.63),
    "fairly uncomfortable": (0.5, 1.0),
    "uncomfortable": (0.8, 1.6),
    "very uncomfortable": (1.25, 2.5),
    "extremely uncomfortable": (2.0, math.inf),
}


def _sine(f: float, dt: float, duration: float, amplitude: float = 1.0) -> np.ndarray:
    """``amplitude * sin(2 pi f t)`` sampled at t = 0, dt, ... for ``duration`` seconds."""
    t = np.arange(round(duration / dt)) * dt
    return amplitude * np.sin(2.0 * np.pi * f * t)


def _digital_gain(sos: np.ndarray, f: np.ndarray, dt: float) -> np.ndarray:
    """|H(e^{i 2 pi f dt})| of the sections at frequencies ``f`` [Hz]."""
    return np.abs(scipy.signal.sosfreqz(sos, worN=f, fs=1.0 / dt)[1])


# --- the table and the analog definition -------------------------------------------------


def test_table_holds_the_37_third_octave_bands_with_the_quoted_values() -> None:
    assert FREQS.size == 37
    assert FREQS[0] == 0.1 and FREQS[-1] == 400.0
    assert np.all(np.diff(FREQS) > 0)
    # Nominal one-third-octave frequencies are within 3 % of 10^(n/10), n = -10..26.
    np.testing.assert_allclose(FREQS, 10.0 ** (np.arange(-10, 27) / 10), rtol=0.03)
    assert (WK_TABLE[1.0], WK_TABLE[5.0], WK_TABLE[8.0]) == (0.482, 1.039, 1.036)


def test_wk_response_magnitude_matches_iso_table_at_every_band() -> None:
    gain = np.abs(wk_response(FREQS))
    np.testing.assert_allclose(gain, FACTORS, rtol=TABLE_RTOL)


def test_wk_response_limits_and_symmetry() -> None:
    assert wk_response(0.0) == 0.0
    f = np.array([0.3, 7.0, 90.0])
    np.testing.assert_allclose(wk_response(-f), np.conj(wk_response(f)), rtol=1e-14)
    # Far below 0.4 Hz: high-pass ~ (f/f1)^2, upward step -> (f5/f6)^2.
    np.testing.assert_allclose(
        abs(wk_response(1e-3)), (1e-3 / 0.4) ** 2 * (2.37 / 3.35) ** 2, rtol=1e-3
    )
    assert wk_response(np.ones((2, 3))).shape == (2, 3)


# --- the causal digital filter -----------------------------------------------------------


@pytest.mark.parametrize("dt", [0.5e-3, 1e-3, 2e-3, 5e-3])
def test_wk_sos_gain_matches_iso_table_up_to_80_hz(dt: float) -> None:
    sos = wk_sos(dt)
    assert sos.dtype == np.float64 and sos.ndim == 2 and sos.shape[1] == 6
    np.testing.assert_array_equal(sos[:, 3], 1.0)
    poles = np.concatenate([np.roots(row[3:]) for row in sos])
    assert np.all(np.abs(poles) < 1.0)
    band = (FREQS <= 80.0) & (FREQS <= 0.4 / dt)
    gain = _digital_gain(sos, FREQS[band], dt)
    np.testing.assert_allclose(gain, FACTORS[band], rtol=TABLE_RTOL)


@pytest.mark.parametrize("dt", [DT_MIN, 1e-4, 1e-3, 3.3e-3, DT_MAX])
def test_wk_sos_gain_follows_analog_response_up_to_0p4_fs(dt: float) -> None:
    f = np.geomspace(0.1, min(0.4 / dt, 400.0), 500)
    gain = _digital_gain(wk_sos(dt), f, dt)
    np.testing.assert_allclose(gain, np.abs(wk_response(f)), rtol=1e-3)


@pytest.mark.parametrize("dt", [1e-3, 5e-3])
def test_wk_filter_steady_state_gain_on_sinusoids(dt: float) -> None:
    freqs = np.array([2.0, 6.3, 16.0, 50.0])
    filt = WkFilter(dt, n=freqs.size)
    t = np.arange(round(10.0 / dt)) * dt
    x = np.sin(2.0 * np.pi * np.outer(t, freqs))
    y = np.array([filt.step(row) for row in x])
    tail = y[t >= 8.0]
    amplitude = np.sqrt(2.0 * np.mean(tail**2, axis=0))
    np.testing.assert_allclose(amplitude, [WK_TABLE[f] for f in freqs], rtol=TABLE_RTOL)


def test_wk_filter_follows_frequency_domain_weighting_on_noise() -> None:
    dt = 1e-3
    x = np.random.default_rng(2).standard_normal(30_000)
    y_causal = scipy.signal.sosfilt(wk_sos(dt), x)
    y_exact = wk_weighted(x, dt)
    rms = math.sqrt(np.mean(y_exact**2))
    assert math.sqrt(np.mean(y_causal**2)) == pytest.approx(rms, rel=2e-3)
    assert math.sqrt(np.mean((y_causal - y_exact) ** 2)) < 0.03 * rms


def test_wk_filter_reset_zeroes_only_the_masked_members() -> None:
    rng = np.random.default_rng(3)
    x = rng.standard_normal((400, 3))
    filt = WkFilter(1e-3, n=3)
    for row in x[:200]:
        filt.step(row)
    kept = filt.zi[1].copy()
    filt.reset(np.array([True, False, True]))
    assert np.all(filt.zi[[0, 2]] == 0.0)
    np.testing.assert_array_equal(filt.zi[1], kept)
    y = np.array([filt.step(row) for row in x[200:]])
    sos = wk_sos(1e-3)
    fresh = scipy.signal.sosfilt(sos, x[200:, 0])
    continued = scipy.signal.sosfilt(sos, x[:, 1])[200:]
    np.testing.assert_allclose(y[:, 0], fresh, rtol=0, atol=1e-12)
    np.testing.assert_allclose(y[:, 1], continued, rtol=0, atol=1e-12)
    filt.reset()
    assert np.all(filt.zi == 0.0)


# --- iso2631 on closed-form signals -------------------------------------------------------


@pytest.mark.parametrize("dt", [1e-3, 5e-3])
def test_iso2631_a_w_of_sinusoids_matches_table(dt: float) -> None:
    amplitude = 2.0
    for f, factor in WK_TABLE.items():
        if f >= 0.5 / dt:
            continue
        # 60 periods at least, so the 0.4 Hz high-pass start-up transient stays < 0.5 %.
        report = iso2631(_sine(f, dt, max(60.0, 60.0 / f), amplitude), dt)
        expected = amplitude * factor / math.sqrt(2.0)
        assert report.a_w == pytest.approx(expected, rel=0.01), f"f = {f} Hz"


@pytest.mark.parametrize("f", [1.0, 5.0, 8.0, 16.0])
def test_iso2631_vdv_of_sinusoid_is_analytic(f: float) -> None:
    dt, duration, amplitude = 1e-3, 60.0, 1.5
    report = iso2631(_sine(f, dt, duration, amplitude), dt)
    b = amplitude * WK_TABLE[f]
    assert report.vdv == pytest.approx((3.0 * duration * b**4 / 8.0) ** 0.25, rel=0.01)
    assert report.duration == pytest.approx(duration)
    assert report.dt == dt


@pytest.mark.parametrize("f", [4.0, 5.0, 8.0, 16.0])
def test_iso2631_mtvv_of_stationary_sinusoid_equals_a_w(f: float) -> None:
    report = iso2631(_sine(f, 1e-3, 60.0), 1e-3)
    assert report.mtvv == pytest.approx(WK_TABLE[f] / math.sqrt(2.0), rel=0.01)
    assert report.mtvv == pytest.approx(report.a_w, rel=0.01)


@pytest.mark.parametrize("burst", [0.5, 1.0, 2.0])
def test_iso2631_mtvv_integrates_over_one_second(burst: float) -> None:
    dt, duration, f = 1e-3, 60.0, 8.0
    t = np.arange(round(duration / dt)) * dt
    x = np.where((t >= 10.0) & (t < 10.0 + burst), np.sin(2.0 * np.pi * f * (t - 10.0)), 0.0)
    report = iso2631(x, dt)
    rms = WK_TABLE[f] / math.sqrt(2.0)
    assert report.mtvv == pytest.approx(rms * math.sqrt(min(burst, 1.0)), rel=0.02)
    assert report.a_w == pytest.approx(rms * math.sqrt(burst / duration), rel=0.02)
    assert report.vdv == pytest.approx((3.0 * burst * WK_TABLE[f] ** 4 / 8.0) ** 0.25, rel=0.02)


@pytest.mark.parametrize("dt", [1e-3, 5e-3])
@pytest.mark.parametrize("f", [1.0, 8.0, 31.5])
def test_iso2631_crest_factor_of_sinusoid_is_sqrt2(dt: float, f: float) -> None:
    # A sin^2 onset of R seconds removes the start-up transient; it lowers the mean square
    # by the factor 1 - 5 R / (8 T), which raises the crest factor accordingly.
    duration, ramp = 60.0, 2.0
    t = np.arange(round(duration / dt)) * dt
    onset = np.where(t < ramp, np.sin(np.pi * t / (2.0 * ramp)) ** 2, 1.0)
    report = iso2631(np.sin(2.0 * np.pi * f * t) * onset, dt)
    loss = 1.0 - 5.0 * ramp / (8.0 * duration)
    assert report.crest_factor == pytest.approx(math.sqrt(2.0 / loss), rel=0.01)


def test_comfort_categories_partition_annex_c_ranges() -> None:
    bounds = [0.315, 0.565, 0.9, 1.425, 2.25]
    names = list(ANNEX_C)
    for k, bound in enumerate(bounds):
        assert comfort_category(bound - 1e-9) == names[k]
        assert comfort_category(bound) == names[k + 1]
    # Each category's interval lies inside the range Annex C prints for it.
    edges = [0.0, *bounds, math.inf]
    for name, lower, upper in zip(names, edges[:-1], edges[1:], strict=True):
        printed = ANNEX_C[name]
        assert printed[0] <= lower < upper <= printed[1]
    assert comfort_category(0.0) == "not uncomfortable"
    assert comfort_category(50.0) == "extremely uncomfortable"


@pytest.mark.parametrize(
    ("a_w", "category"),
    [(0.2, "not uncomfortable"), (0.7, "fairly uncomfortable"), (3.0, "extremely uncomfortable")],
)
def test_iso2631_reports_the_category_of_its_a_w(a_w: float, category: str) -> None:
    amplitude = a_w * math.sqrt(2.0) / WK_TABLE[5.0]
    report = iso2631(_sine(5.0, 1e-3, 60.0, amplitude), 1e-3)
    assert report.a_w == pytest.approx(a_w, rel=0.01)
    assert report.category == category


def test_iso2631_of_silence_is_finite_and_zero() -> None:
    report = iso2631(np.zeros(1000), 1e-3)
    values = [report.a_w, report.vdv, report.mtvv, report.crest_factor]
    assert values == [0.0, 0.0, 0.0, 0.0]
    assert report.category == "not uncomfortable"
    assert np.all(np.isfinite([report.mtvv_ratio, report.vdv_ratio]))


def test_comfort_report_is_frozen_and_prints_its_values() -> None:
    report = iso2631(_sine(5.0, 1e-3, 10.0), 1e-3)
    assert isinstance(report, ComfortReport)
    with pytest.raises(dataclasses.FrozenInstanceError):
        report.a_w = 1.0  # type: ignore[misc]
    text = str(report)
    assert len(text.splitlines()) >= 6
    assert f"{report.a_w:.4g}" in text and report.category in text


# --- input validation ---------------------------------------------------------------------


@pytest.mark.parametrize(
    ("acceleration", "dt", "name"),
    [
        (np.zeros((10, 2)), 1e-3, "acceleration"),
        (np.zeros(1), 1e-3, "acceleration"),
        ([0.0, np.nan, 1.0], 1e-3, "acceleration"),
        ([0.0, np.inf, 1.0], 1e-3, "acceleration"),
        (np.zeros(10, dtype=complex), 1e-3, "acceleration"),
        (["a", "b"], 1e-3, "acceleration"),
        (np.zeros(10), 0.0, "dt"),
        (np.zeros(10), -1e-3, "dt"),
        (np.zeros(10), math.nan, "dt"),
        (np.zeros(10), math.inf, "dt"),
        (np.zeros(10), 0.01, "dt"),
        (np.zeros(10), True, "dt"),
        (np.zeros(10), "0.001", "dt"),
    ],
)
def test_iso2631_rejects_bad_input_naming_the_argument(acceleration, dt, name: str) -> None:
    with pytest.raises(ValueError, match=name):
        iso2631(acceleration, dt)


def test_filter_constructors_and_methods_reject_bad_input() -> None:
    for dt in (0.0, DT_MAX * 1.01, DT_MIN / 2, math.nan):
        with pytest.raises(ValueError, match=r"dt must be .*\[1e-05, 0\.005\]"):
            wk_sos(dt)
        with pytest.raises(ValueError, match="dt"):
            WkFilter(dt)
    for n in (0, -1, 1.5, True, "2"):
        with pytest.raises(ValueError, match="n must be an integer >= 1"):
            WkFilter(1e-3, n=n)
    filt = WkFilter(1e-3, n=2)
    for x in ([1.0], [[1.0, 2.0]], ["a", "b"]):
        with pytest.raises(ValueError, match=r"x must be .*shape \(2,\)"):
            filt.step(x)
    for mask in ([1, 0], np.array([True]), np.array([[True, False]])):
        with pytest.raises(ValueError, match=r"mask must be .*shape \(2,\)"):
            filt.reset(mask)
    with pytest.raises(ValueError, match="f must be"):
        wk_response([1.0, np.nan])
    for a_w in (-0.1, math.nan, "1"):
        with pytest.raises(ValueError, match="a_w"):
            comfort_category(a_w)
