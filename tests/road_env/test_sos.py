"""The compiled second-order-section steppers against scipy.signal.sosfilt."""

from __future__ import annotations

import numba
import numpy as np
import pytest
import scipy.signal

from road_env.comfort import wk_sos
from road_env.sos import sos_step, sos_step_at


@numba.njit
def _filter_loop(sos: np.ndarray, zi: np.ndarray, x: np.ndarray) -> np.ndarray:
    """sos_step called from compiled code, as the simulation's kernels call the steppers."""
    y = np.empty_like(x)
    for i in range(x.size):
        y[i] = sos_step(sos, zi, x[i])
    return y


@numba.njit
def _stacked_loop(sos: np.ndarray, z: np.ndarray, x: np.ndarray) -> np.ndarray:
    """sos_step_at on every row r of a stack of states, signal x[:, r] through state z[r]."""
    y = np.empty_like(x)
    for i in range(x.shape[0]):
        for r in range(x.shape[1]):
            y[i, r] = sos_step_at(sos, z, r, x[i, r])
    return y


SECTIONS = [wk_sos(1e-3), scipy.signal.butter(4, [0.05, 0.3], btype="band", output="sos")]


@pytest.mark.parametrize("sos", SECTIONS, ids=["wk", "butterworth"])
def test_sos_step_loop_equals_scipy_sosfilt(sos: np.ndarray) -> None:
    rng = np.random.default_rng(1)
    x = rng.standard_normal(5000)
    zi0 = rng.standard_normal((sos.shape[0], 2))
    expected, zf = scipy.signal.sosfilt(sos, x, zi=zi0.copy())
    zi = zi0.copy()
    np.testing.assert_allclose(_filter_loop(sos, zi, x), expected, rtol=0, atol=1e-12)
    np.testing.assert_allclose(zi, zf, rtol=0, atol=1e-12)


@pytest.mark.parametrize("sos", SECTIONS, ids=["wk", "butterworth"])
def test_sos_step_at_filters_each_row_of_a_state_stack_alone(sos: np.ndarray) -> None:
    rng = np.random.default_rng(2)
    x = rng.standard_normal((3000, 3))
    z0 = rng.standard_normal((3, sos.shape[0], 2))
    z = z0.copy()
    y = _stacked_loop(sos, z, x)
    for r in range(3):
        expected, zf = scipy.signal.sosfilt(sos, x[:, r], zi=z0[r].copy())
        np.testing.assert_allclose(y[:, r], expected, rtol=0, atol=1e-12)
        np.testing.assert_allclose(z[r], zf, rtol=0, atol=1e-12)
