"""Argument checks of the estimators that :mod:`road_env.validation` does not have.

The generic modules (robustica, fastica, metrics) must not import :mod:`road_env` (a test
checks it), so they use only these and inline checks.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["BATCH_ERRORS", "batch_error", "check_batch", "check_count", "check_indices"]

BATCH_ERRORS = {
    1: "indices must be in [0, n_envs)",
    2: "indices must be unique",
    3: "some members were never reset",
    4: "sensors contain NaN or infinite values",
    5: "force contains NaN or infinite values",
    6: "speed must be finite and >= min_speed",
}
"""Messages of the :func:`check_batch` codes."""


def check_count(name: str, value: object) -> int:
    """``value`` as an int; ValueError unless an integer >= 1 (bool excluded)."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
        raise ValueError(f"{name} must be an int >= 1; got {value!r}")
    return int(value)


def check_indices(indices: object, n_envs: int) -> np.ndarray:
    """``indices`` as a 1-d int64 array of unique batch members in [0, n_envs), else a
    ValueError saying what is wrong."""
    idx = np.asarray(indices)
    if idx.dtype.kind not in "iu" or idx.ndim != 1:
        raise ValueError(f"indices must be a 1-d integer array; got {idx!r}")
    if idx.size and (idx.min() < 0 or idx.max() >= n_envs):
        raise ValueError(f"indices must be in [0, {n_envs}); got {idx.tolist()}")
    if idx.size > 1 and np.unique(idx).size != idx.size:
        raise ValueError(f"indices must be unique; got {idx.tolist()}")
    return idx.astype(np.int64, copy=False)


@njit(cache=True)
def check_batch(idx, sensors, force, speed, min_speed, n_envs, started):
    """0 if a streaming estimator's update batch is valid, else the :data:`BATCH_ERRORS`
    code of the first problem. The samples are T per member, in time order: ``sensors``
    (k, T, 9), ``force`` (k, T, 2), ``speed`` (k, T) (one update: T = 1)."""
    seen = np.zeros(n_envs, dtype=np.bool_)
    for r in range(idx.shape[0]):
        if idx[r] < 0 or idx[r] >= n_envs:
            return 1
        if seen[idx[r]]:
            return 2
        seen[idx[r]] = True
        if not started[idx[r]]:
            return 3
        for t in range(speed.shape[1]):
            if not (speed[r, t] >= min_speed and speed[r, t] < math.inf):
                return 6
    for r in range(idx.shape[0]):
        for t in range(sensors.shape[1]):
            for c in range(sensors.shape[2]):
                if not math.isfinite(sensors[r, t, c]):
                    return 4
            for c in range(force.shape[2]):
                if not math.isfinite(force[r, t, c]):
                    return 5
    return 0


def batch_error(code: int, min_speed: float, indices: np.ndarray, speed: np.ndarray) -> str:
    """The ValueError message of a :func:`check_batch` code, with what was given."""
    if code == 6:
        return (f"{BATCH_ERRORS[code]} (min_speed={min_speed:g} m/s); got speed "
                f"{np.asarray(speed).tolist()}")
    return f"{BATCH_ERRORS[code]}; got indices {np.asarray(indices).tolist()}"
