"""Second-order-section (biquad) filters stepped one sample at a time in compiled code.

The causal filters inside the simulation and estimation loops (the Wk weighting of the
reward, the road's filters, the estimators' band passes and integrators) run through these
steppers: direct form II transposed, with exactly the state convention of
``scipy.signal.sosfilt``, allocation free and callable from other njit code.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["sos_section", "sos_step", "sos_step_at"]


@numba.njit(cache=True)
def sos_step(sos: np.ndarray, zi: np.ndarray, x: float) -> float:
    """Filter one sample through second-order sections; the state is updated in place.

    Direct form II transposed with exactly the state convention of
    ``scipy.signal.sosfilt``: a loop of ``sos_step`` over a signal equals ``sosfilt(sos, x,
    zi=zi)`` and leaves ``zi`` equal to its final state. Compiled with numba, allocation
    free, callable from other njit code.

    Parameters
    ----------
    sos : numpy.ndarray, shape (n_sections, 6), float64
        Rows ``[b0, b1, b2, 1, a1, a2]``; ``a0`` must be 1 (it is not read).
    zi : numpy.ndarray, shape (n_sections, 2), float64
        Filter state, modified in place.
    x : float
        Input sample.

    Returns
    -------
    float
        Output sample.
    """
    y = x
    for k in range(sos.shape[0]):
        y, zi[k, 0], zi[k, 1] = sos_section(sos[k, 0], sos[k, 1], sos[k, 2], sos[k, 4],
                                            sos[k, 5], y, zi[k, 0], zi[k, 1])
    return y


@numba.njit(inline="always")
def sos_section(b0: float, b1: float, b2: float, a1: float, a2: float, x: float, z0: float,
                z1: float) -> tuple[float, float, float]:
    """One second-order section, direct form II transposed: (output, new z0, new z1)."""
    out = b0 * x + z0
    return out, b1 * x - a1 * out + z1, b2 * x - a2 * out


@numba.njit(inline="always")
def sos_step_at(sos: np.ndarray, z: np.ndarray, r: int, x: float) -> float:
    """:func:`sos_step` with the state ``z[r]`` of a stack of states ``z`` (n, n_sections,
    2), indexed in place: the same arithmetic without a view of the row, which in compiled
    loops over many filters costs numba's reference counting on every call."""
    y = x
    for k in range(sos.shape[0]):
        y, z[r, k, 0], z[r, k, 1] = sos_section(sos[k, 0], sos[k, 1], sos[k, 2], sos[k, 4],
                                                sos[k, 5], y, z[r, k, 0], z[r, k, 1])
    return y
