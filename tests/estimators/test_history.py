"""The preview read from a ring of front-road estimates, against the signal it samples."""

import numpy as np
import pytest

from estimators.history import blend_reference, preview_from_history


def _ring(values: np.ndarray, length: int, newest: int) -> np.ndarray:
    """A ring of ``length`` holding ``values`` (oldest first), the last one at ``newest``."""
    ring = np.full(length, np.nan)
    for back, v in enumerate(values[::-1]):
        ring[(newest - back) % length] = v
    return ring


def cubic(t):
    return 0.3 - 0.2 * t + 0.05 * t**2 - 0.004 * t**3


@pytest.mark.parametrize("newest", [0, 3, 39])  # the history wraps around the ring's end
@pytest.mark.parametrize("lag", [7.0, 7.37, 12.9])
def test_the_preview_reads_a_cubic_history_exactly_between_samples(newest, lag):
    # Sample k steps ago holds cubic(-k); the rear road at t + m dt is the front one lag - m
    # samples ago, cubic(m - lag), which 4-point Lagrange interpolation returns exactly;
    # within the newest sample the read is linear, beyond the delay it is the estimate now.
    length, avail, previews = 40, 30, 10
    ring = _ring(cubic(-np.arange(avail + 1.0)[::-1]), length, newest)
    row = np.zeros(previews + 3)
    row[0] = 99.0  # the front estimate now
    preview_from_history(ring[None], 0, newest, avail, lag, row[None], 0)
    for m in range(previews + 1):
        back = lag - m
        if back <= 0.0:
            want = 99.0
        elif back < 1.0:
            want = (1.0 - back) * cubic(0.0) + back * cubic(-1.0)
        else:
            want = cubic(-back)
        assert row[2 + m] == pytest.approx(want, abs=1e-12), m


def test_near_the_oldest_sample_the_read_is_linear_and_never_beyond_it():
    length, avail = 16, 5
    samples = np.array([4.0, 1.0, 2.0, 8.0, 0.0, 3.0])  # oldest first; 5 steps back: 4.0
    ring = _ring(samples, length, 9)
    row = np.zeros(5)
    preview_from_history(ring[None], 0, 9, avail, 4.25, row[None], 0)
    # m = 0: 4.25 back, between 1.0 (4 back) and 4.0 (5 back, the oldest): linear.
    assert row[2] == pytest.approx(0.75 * 1.0 + 0.25 * 4.0)
    row = np.zeros(3)
    # Beyond the history: its oldest sample.
    preview_from_history(ring[None], 0, 9, avail, 9.0, row[None], 0)
    assert row[2] == 4.0


def test_the_reference_blend_weighs_the_rear_estimate_by_the_reads_aliasing_error():
    passthrough = np.array([[1.0, 0.0, 0.0, 1.0, 0.0, 0.0]])
    for lag, weight in ((10.0, 0.0), (10.5, 1.0), (10.1, 4.0 * np.sin(0.1 * np.pi) ** 2)):
        row = np.array([0.0, 2.0, 1.0])
        blend_reference(row[None], 0, lag, passthrough, np.zeros((1, 1, 2)), 0, True)
        assert row[2] == pytest.approx(1.0 + weight * (2.0 - 1.0))
    row = np.array([0.0, 2.0, 1.0])
    blend_reference(row[None], 0, 10.5, passthrough, np.zeros((1, 1, 2)), 0, False)
    assert row[2] == 1.0
