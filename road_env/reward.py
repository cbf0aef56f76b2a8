"""The reward of the half-car environments: its named terms and the compiled code that
accumulates them.

``r = comfort + travel + tyre_load + actuator + termination``, each term returned by name
in ``info["reward_terms"]`` and averaged over the substeps of the control step:

* ``comfort = -w_comfort * mean(a_wk^2)``: seat acceleration through the causal
  ISO 2631-1 Wk filter (m/s^2);
* ``travel = -w_travel * mean((dl_1^2 + dl_2^2) / 2) / rattle_space^2``: suspension
  deflections (Eq. 1-2);
* ``tyre_load = -w_tyre_load * mean((F_w1 / F_s1)^2 + (F_w2 / F_s2)^2) / 2``: dynamic tyre
  force (Eq. 6-7, compression positive) over the static tyre load;
* ``actuator = -w_actuator * mean((u_1^2 + u_2^2) / 2) / max_force^2``;
* ``termination = -termination_penalty`` on a terminating step, else 0.

Adding a term: a name in :data:`REWARD_TERMS`, a row of sums in the block
(:data:`road_env.layout.B_ACC` has one per accumulated term), its sum in
:func:`accumulate_lanes`, its weight in :class:`road_env.config.HalfCarConfig` and
:class:`road_env.kernels.StepSettings`.
"""

from __future__ import annotations

from numba import njit

from road_env.dynamics import kinematics, tyre_forces
from road_env.layout import (
    B_ACC,
    B_CODE,
    B_CONST,
    B_H1,
    B_H2,
    B_LIVE,
    B_SUBSTEPS,
    B_U1,
    B_U2,
    B_WK_OUT,
    B_X,
    K_INV_STATIC,
    LANES,
    N_ACCUMULATED,
)
from road_env.newmark import lane_constants

__all__ = ["REWARD_TERMS", "ACCUMULATED_TERMS", "STATUS_BUMP_STOP", "accumulate_lanes"]

REWARD_TERMS = ("comfort", "travel", "tyre_load", "actuator", "termination")
"""Names of the reward terms, in the order of the core's ``terms`` columns."""
ACCUMULATED_TERMS = N_ACCUMULATED
"""The first terms, which are means over the substeps (termination is a one-off); their sums
have the block rows ``B_ACC ..`` of :mod:`road_env.layout`."""
STATUS_BUMP_STOP = 3
"""Status code of a step whose suspension travel went beyond ``bump_stop``."""


@njit(cache=True, error_model="numpy")
def accumulate_lanes(blk, c, inv_r2, inv_s1, inv_s2, f2max, bump_stop, per_car):
    """Add the live lanes' reward-term values of this substep to their sums (rows B_ACC in
    REWARD_TERMS order) and count the substep; stop the lanes beyond the bump stop.

    ``c`` is the :class:`road_env.dynamics.ModelConstants`, ``inv_r2 = 1 / rattle_space^2``,
    ``inv_s1, inv_s2`` the inverse static tyre loads, ``f2max = max_force^2``; when
    ``per_car`` is not None, each lane's own ``c`` and static loads come from the block's
    rows of per-car constants (:mod:`road_env.layout`)."""
    for ln in range(LANES):
        if per_car is not None:  # None (shared constants) is resolved at compile time
            _, _, _, c = lane_constants(blk, ln)
            inv_s1 = blk[(B_CONST + K_INV_STATIC) * LANES + ln]
            inv_s2 = blk[(B_CONST + K_INV_STATIC + 1) * LANES + ln]
        live = blk[B_LIVE * LANES + ln] > 0.0
        d1, d2, t1, t2 = kinematics(
            blk[(B_X + 1) * LANES + ln], blk[(B_X + 2) * LANES + ln],
            blk[(B_X + 3) * LANES + ln], blk[(B_X + 4) * LANES + ln],
            blk[B_H1 * LANES + ln], blk[B_H2 * LANES + ln], c)
        # Dynamic tyre force (compression positive) over the static load, Eq. 6-7.
        f1, f2 = tyre_forces(t1, t2, c)
        f1 = f1 * inv_s1
        f2 = f2 * inv_s2
        u1 = blk[B_U1 * LANES + ln]
        u2 = blk[B_U2 * LANES + ln]
        y = blk[B_WK_OUT * LANES + ln]
        blk[B_SUBSTEPS * LANES + ln] += 1.0 if live else 0.0
        blk[B_ACC * LANES + ln] += y * y if live else 0.0
        blk[(B_ACC + 1) * LANES + ln] += 0.5 * (d1 * d1 + d2 * d2) * inv_r2 if live else 0.0
        blk[(B_ACC + 2) * LANES + ln] += 0.5 * (f1 * f1 + f2 * f2) if live else 0.0
        blk[(B_ACC + 3) * LANES + ln] += 0.5 * (u1 * u1 + u2 * u2) / f2max if live else 0.0
        bump = live & ((abs(d1) > bump_stop) | (abs(d2) > bump_stop))
        blk[B_CODE * LANES + ln] = STATUS_BUMP_STOP if bump else blk[B_CODE * LANES + ln]
        blk[B_LIVE * LANES + ln] = 0.0 if bump else blk[B_LIVE * LANES + ln]
