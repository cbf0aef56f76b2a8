"""The one definition of the per-car state layout shared by the environments' batch arrays.

A car's state is one row of 21 floats, ``[X, V, A, U, C, CMD]``:

| columns  | name       | meaning                                                         |
|----------|------------|-----------------------------------------------------------------|
| 0 .. 4   | ``X``      | displacements of the 5 DOF (:data:`DOF`): m, m, rad, m, m        |
| 5 .. 9   | ``V``      | their velocities                                                |
| 10 .. 14 | ``A``      | their accelerations                                             |
| 15 .. 16 | ``U``      | actuator forces acting now, front and rear (N)                  |
| 17 .. 18 | ``C``      | damper coefficients acting now, semi-active only (N s/m)        |
| 19 .. 20 | ``CMD``    | commands held over the last completed control step: the forces  |
|          |            | (N) or, semi-active, the damper coefficients (N s/m), before    |
|          |            | the lag (a failed step leaves the whole row as it was)          |

Code outside the environment core reads these through the core's accessors
(``displacement``, ``velocity``, ``acceleration``, ``actuator_force``,
``damper_coefficient``, ``command``), never by number.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple, get_type_hints

import numpy as np
from numba import njit, types

__all__ = ["DOF", "N_DOF", "STATE_X", "STATE_V", "STATE_A", "STATE_U", "STATE_C", "STATE_CMD",
           "STATE_SIZE",
           "LANES",
           "B_X", "B_V", "B_A", "B_H1", "B_H2", "B_U1", "B_U2", "B_LIVE", "B_ITERS", "B_STATUS",
           "B_FALLBACK", "B_CONST", "BLOCK_ROWS", "B_CMD1", "B_CMD2", "B_SUBSTEPS", "B_ITERS_TOTAL",
           "B_CODE", "B_WK_OUT", "B_ACC", "B_WK_STATE", "B_COEF1", "B_COEF2", "B_POWER",
           "K_KBAR", "K_C", "K_M", "K_MODEL", "K_INV_STATIC", "CAR_CONSTANTS",
           "record", "record_reader", "ArrayStructType", "StepSettings", "read_step_settings"]

DOF: tuple[str, ...] = ("seat", "body_bounce", "body_pitch", "wheel_front", "wheel_rear")
"""Degrees of freedom in state order: z_d, z_b, phi_b, z_w1, z_w2 (paper Eq. 1-9)."""

N_DOF = len(DOF)
STATE_X = 0
"""First column of the displacements."""
STATE_V = STATE_X + N_DOF
"""First column of the velocities."""
STATE_A = STATE_V + N_DOF
"""First column of the accelerations."""
STATE_U = STATE_A + N_DOF
"""First column of the two actuator forces."""
STATE_C = STATE_U + 2
"""First column of the two semi-active damper coefficients."""
STATE_CMD = STATE_C + 2
"""First column of the two commands of the last control step (force or coefficient)."""
STATE_SIZE = STATE_CMD + 2


# ------------------------------------------------------------------ per-car constants
# A batch of cars with vehicles of their own (``params_distribution``) carries one row of
# constants per car, in this order; the step copies them into the block's rows B_CONST + K_*
# that the lane loops read. A batch of one vehicle passes the shared constants as tuples.
N_MODEL_CONSTANTS = 10  # fields of road_env.dynamics.ModelConstants (a test checks it)
K_KBAR = 0  # upper(Kbar): the symmetric matrix on and above its diagonal (dynamics.upper)
K_C = K_KBAR + N_DOF * (N_DOF + 1) // 2  # C, row by row (road_env.dynamics.entries)
K_M = K_C + N_DOF * N_DOF  # diag(M)
K_MODEL = K_M + N_DOF  # road_env.dynamics.ModelConstants
K_INV_STATIC = K_MODEL + N_MODEL_CONSTANTS  # inverse static tyre loads, front, rear [1/N]
CAR_CONSTANTS = K_INV_STATIC + 2

# ------------------------------------------------------------------ the block buffer
LANES = 8
"""Vehicles stepped together by :func:`road_env.newmark.newmark_block` (SIMD lanes)."""

# A block buffer is one flat array of rows, each LANES wide (index row * LANES + lane), so
# that the lane loops vectorize without run-time alias checks. Rows of the Newmark step:
B_X = 0  # displacements, N_DOF rows
B_V = B_X + N_DOF  # velocities
B_A = B_V + N_DOF  # accelerations
B_H1 = B_A + N_DOF  # road under the front wheel at t_{i+1} [m]
B_H2 = B_H1 + 1  # road under the rear wheel at t_{i+1} [m]
B_U1 = B_H2 + 1  # actuator forces at t_{i+1} [N]
B_U2 = B_U1 + 1
B_LIVE = B_U2 + 1  # > 0 for the lanes to step
B_ITERS = B_LIVE + 1  # Newton corrections of the last step
B_STATUS = B_ITERS + 1  # STATUS_* of the last step
B_FALLBACK = B_STATUS + 1  # lanes that the one-vehicle step redoes
B_CONST = B_FALLBACK + 1  # each lane's vehicle constants, CAR_CONSTANTS rows (per-car only)
BLOCK_ROWS = B_CONST + CAR_CONSTANTS
"""Rows of the Newmark step; the environment's step kernel appends its own after them
(:mod:`road_env.kernels`)."""


# ------------------------------------------------------------------ records
_NUMPY_TYPES = {float: np.float64, int: np.int64}


def record(values: NamedTuple) -> np.ndarray:
    """``values`` as a float64 array in field order (int fields held exactly), the form
    compiled kernels take: a kernel reads it back into the NamedTuple with
    :func:`record_reader`. (Numba types a NamedTuple argument field by field on every
    call, and a structured array through a slow path; a float64 array it types at once.)"""
    return np.array([float(v) for v in values], dtype=np.float64)


def record_reader(cls: type[NamedTuple]) -> Callable[[np.ndarray], NamedTuple]:
    """The compiled function that reads ``record(values)`` back into ``cls(...)`` (int
    fields as int64), inlined where it is called: kernels read the fields by name."""
    hints = get_type_hints(cls)
    for name in cls._fields:
        if hints[name] not in _NUMPY_TYPES:
            raise TypeError(f"field {name!r} of {cls.__name__} must be int or float, "
                            f"got {hints[name]!r}")
    fields = ", ".join(f"{'int' if hints[name] is int else 'float'}(rec[{j}])"
                       for j, name in enumerate(cls._fields))
    namespace: dict = {"cls": cls}
    exec(f"def read(rec):\n    return cls({fields})\n", namespace)  # noqa: S102
    read = namespace["read"]
    read.__doc__ = f"``{cls.__name__}`` of a record of its fields (road_env.layout.record)."
    return njit(inline="always")(read)


class ArrayStructType(types.StructRef):
    """Base of the numba structures a kernel takes its arrays in, one argument for many
    (numba unboxes every array argument, about 70 ns each, on every call). A module
    registers its own subclass (``numba.experimental.structref.register``) with a proxy
    whose fields are its arrays, shared, not copied; a kernel reads them by name."""

    def preprocess_fields(self, fields):
        return tuple((name, types.unliteral(typ)) for name, typ in fields)


# Rows the environment's step kernel (road_env.kernels) appends to the Newmark block:
B_CMD1 = BLOCK_ROWS  # commanded actuator forces [N] (semi-active: coefficients [N s/m])
B_CMD2 = B_CMD1 + 1
B_COEF1 = B_CMD2 + 1  # semi-active damper coefficients acting now [N s/m]
B_COEF2 = B_COEF1 + 1
B_SUBSTEPS = B_COEF2 + 1  # substeps done in this control step
B_ITERS_TOTAL = B_SUBSTEPS + 1  # Newton corrections summed over them
B_CODE = B_ITERS_TOTAL + 1  # the control step's status code
B_POWER = B_CODE + 1  # actuator power summed over the substeps [W]
B_WK_OUT = B_POWER + 1  # Wk-weighted seat acceleration of the substep [m/s^2]
N_ACCUMULATED = 4  # reward terms that are means over the substeps (road_env.reward)
B_ACC = B_WK_OUT + 1  # their sums, in REWARD_TERMS order
B_WK_STATE = B_ACC + N_ACCUMULATED  # Wk filter state: rows (z0, z1) per second-order section


# ------------------------------------------------------------------ the step settings
class StepSettings(NamedTuple):
    """The scalar settings the step kernel reads (:mod:`road_env.kernels`, passed as
    ``record(...)``)."""

    nsub: int  # Newmark substeps per control step
    tol: float  # Newton tolerance (relative residual)
    max_iter: int  # Newton iteration cap
    lag: float  # exp(-sim_dt / actuator_tau), 0 for an ideal actuator
    inv_rattle2: float  # 1 / rattle_space^2 [1/m^2]
    inv_static_front: float  # 1 / static front tyre load [1/N]
    inv_static_rear: float  # 1 / static rear tyre load [1/N]
    max_force: float  # [N]
    semi: int  # 1: semi-active dampers (the action sets the coefficients), 0: active
    damper_min: float  # semi-active coefficient at action -1 [N s/m]
    damper_max: float  # semi-active coefficient at action +1 [N s/m]
    bump_stop: float  # [m]
    w_comfort: float
    w_travel: float
    w_tyre_load: float
    w_actuator: float
    termination_penalty: float
    preview_steps: int
    mode: int  # observation mode, road_env.observation.MODE_*
    speed_noise: float  # relative noise of the measured speed per step


read_step_settings = record_reader(StepSettings)
