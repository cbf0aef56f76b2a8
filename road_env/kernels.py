"""The compiled control step of the environments: N cars, ``LANES`` at a time.

One control step of a member (every variant shares it): clip and scale the action (to a
force, or to a damper coefficient for the semi-active dampers); for each of the
``control_dt / sim_dt`` substeps set the actuator forces (lag, damper law), take a Newmark-Newton
step (:func:`road_env.newmark.newmark_block`, SIMD over the lanes), run the seat
acceleration through the causal Wk filter and add the substep's reward terms
(:func:`road_env.reward.accumulate_lanes`); then observe
(:func:`road_env.observation.observe_rows`). A member whose Newton step fails is left as it
was before the control step.

The kernels release the GIL: :class:`road_env.core.HalfCarCore` steps a large batch as
contiguous member ranges on threads; members share nothing, so the result is the serial
one, bit for bit.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numba.experimental import structref

from road_env.dynamics import (
    STATUS_NEWTON_FAILED,
    STATUS_NONFINITE,
    entries,
    kinematics,
    model_constants,
    upper,
)
from road_env.layout import (
    B_A,
    B_ACC,
    B_CMD1,
    B_CMD2,
    B_CODE,
    B_COEF1,
    B_COEF2,
    B_CONST,
    B_H1,
    B_H2,
    B_ITERS,
    B_ITERS_TOTAL,
    B_LIVE,
    B_POWER,
    B_STATUS,
    B_SUBSTEPS,
    B_U1,
    B_U2,
    B_V,
    B_WK_OUT,
    B_WK_STATE,
    B_X,
    CAR_CONSTANTS,
    LANES,
    STATE_C,
    STATE_CMD,
    STATE_U,
    ArrayStructType,
    StepSettings,
    read_step_settings,
)
from road_env.newmark import newmark_block, newmark_tuple
from road_env.observation import add_measurement_noise, observe_rows
from road_env.reward import ACCUMULATED_TERMS, REWARD_TERMS, STATUS_BUMP_STOP, accumulate_lanes
from road_env.sos import sos_section

__all__ = ["BATCH_FIELDS", "StepBatch", "StepSettings", "STATUS_MESSAGES", "step_batch",
           "step_kernel", "warm_kernel", "warm_record_kernel"]

STATUS_MESSAGES = {
    STATUS_NEWTON_FAILED: "Newton-Raphson did not converge within the iteration cap",
    STATUS_NONFINITE: "the vehicle state became non-finite",
    STATUS_BUMP_STOP: "suspension travel beyond the bump stop",
}
"""What each non-zero status code of a step means."""

_TERMINATION = REWARD_TERMS.index("termination")


@njit(inline="always")
def _rates(blk, ln, c):
    """Suspension deflection rates dl_1', dl_2' of lane ln now (Eq. 1-2 on the velocities)."""
    r1, r2, _, _ = kinematics(blk[(B_V + 1) * LANES + ln], blk[(B_V + 2) * LANES + ln],
                              blk[(B_V + 3) * LANES + ln], blk[(B_V + 4) * LANES + ln],
                              0.0, 0.0, c)
    return r1, r2


@njit(cache=True, error_model="numpy")
def _actuate_lanes(blk, lag, semi, c):
    """The actuator forces of the coming substep (rows B_U1, B_U2) and their power.

    Active: the force follows the commanded one through the first-order lag, exact over the
    substep (lag = exp(-sim_dt / tau)). Semi-active: the damper coefficient (rows B_COEF1,
    B_COEF2) follows the commanded one through the same lag, and the force is
    ``u_i = -c_i dl_i'`` with the deflection rate at the start of the substep, held over it
    like the active force. The power ``u_1 dl_1' + u_2 dl_2'`` (row B_POWER, summed) uses
    that same rate, so a damper's is ``-c_i dl_i'^2 <= 0``."""
    lagged = B_COEF1 if semi else B_U1  # the rows (and the next) that follow the command
    for ln in range(LANES):
        live = blk[B_LIVE * LANES + ln] > 0.0
        cmd1 = blk[B_CMD1 * LANES + ln]
        cmd2 = blk[B_CMD2 * LANES + ln]
        x1 = blk[lagged * LANES + ln]
        x2 = blk[(lagged + 1) * LANES + ln]
        n1 = cmd1 + (x1 - cmd1) * lag if live else x1
        n2 = cmd2 + (x2 - cmd2) * lag if live else x2
        r1, r2 = _rates(blk, ln, c)
        u1 = -n1 * r1 if semi else n1
        u2 = -n2 * r2 if semi else n2
        blk[lagged * LANES + ln] = n1
        blk[(lagged + 1) * LANES + ln] = n2
        blk[B_U1 * LANES + ln] = u1 if live else blk[B_U1 * LANES + ln]
        blk[B_U2 * LANES + ln] = u2 if live else blk[B_U2 * LANES + ln]
        blk[B_POWER * LANES + ln] += u1 * r1 + u2 * r2 if live else 0.0


@njit(cache=True, error_model="numpy")
def _end_newton_lanes(blk):
    """A failed Newton step ends the lane's control step (its state is rolled back)."""
    for ln in range(LANES):
        live = blk[B_LIVE * LANES + ln] > 0.0
        st = blk[B_STATUS * LANES + ln]
        blk[B_ITERS_TOTAL * LANES + ln] += blk[B_ITERS * LANES + ln] if live else 0.0
        blk[B_CODE * LANES + ln] = st if live & (st != 0.0) else blk[B_CODE * LANES + ln]
        ok = live & (st == 0.0)
        blk[B_LIVE * LANES + ln] = 1.0 if ok else 0.0


@njit(cache=True, error_model="numpy")
def _wk_lanes(blk, sos):
    """The seat acceleration of the live lanes through the Wk filter, into row B_WK_OUT.

    A block with many live lanes runs each section for all lanes at once (branch-free, so
    that it vectorizes; the sections form a chain, the lanes do not); one with few live
    lanes skips the idle ones. Both do the same arithmetic per lane."""
    n_live = 0
    for ln in range(LANES):
        n_live += blk[B_LIVE * LANES + ln] > 0.0
    if n_live > LANES // 4:
        for ln in range(LANES):
            blk[B_WK_OUT * LANES + ln] = blk[B_A * LANES + ln]  # seat acceleration z_d''
        for q in range(sos.shape[0]):
            b0, b1, b2, a1, a2 = sos[q, 0], sos[q, 1], sos[q, 2], sos[q, 4], sos[q, 5]
            o = (B_WK_STATE + 2 * q) * LANES
            for ln in range(LANES):
                live = blk[B_LIVE * LANES + ln] > 0.0
                x = blk[B_WK_OUT * LANES + ln]
                z0 = blk[o + ln]
                z1 = blk[o + LANES + ln]
                y, n0, n1 = sos_section(b0, b1, b2, a1, a2, x, z0, z1)
                blk[o + ln] = n0 if live else z0
                blk[o + LANES + ln] = n1 if live else z1
                blk[B_WK_OUT * LANES + ln] = y
        return
    for ln in range(LANES):
        if blk[B_LIVE * LANES + ln] > 0.0:
            y = blk[B_A * LANES + ln]
            for q in range(sos.shape[0]):
                o = (B_WK_STATE + 2 * q) * LANES + ln
                y, blk[o], blk[o + LANES] = sos_section(sos[q, 0], sos[q, 1], sos[q, 2],
                                                        sos[q, 4], sos[q, 5], y, blk[o],
                                                        blk[o + LANES])
            blk[B_WK_OUT * LANES + ln] = y


@njit(cache=True)
def _step_block(mem, b, m, blk, action, state, zi, road, k, sos, cfg, terms,
                rewards, iters, status, power, kt, ct, md, c, nm, pc):
    """One control step of members mem[b : b + LANES] (fewer at the end: padded lanes
    are not live), LANES at a time; commits state, filter and reward terms.

    ``pc`` None: the cars share the vehicle constants kt, ct, md, c and the static loads of
    ``cfg``; else (N, CAR_CONSTANTS) per-car constants, copied into the block's rows
    B_CONST + K_* (:mod:`road_env.layout`) for the lane loops."""
    max_force = cfg.max_force
    f2max = max_force * max_force
    semi = cfg.semi != 0
    c_lo = cfg.damper_min
    c_span = cfg.damper_max - cfg.damper_min
    weights = (cfg.w_comfort, cfg.w_travel, cfg.w_tyre_load, cfg.w_actuator)
    nsec = sos.shape[0]
    for ln in range(LANES):
        i = mem[min(b + ln, m - 1)]
        for r in range(STATE_U):  # X, V, A: the block's first rows
            blk[(B_X + r) * LANES + ln] = state[i, r]
        blk[B_U1 * LANES + ln] = state[i, STATE_U]
        blk[B_U2 * LANES + ln] = state[i, STATE_U + 1]
        blk[B_COEF1 * LANES + ln] = state[i, STATE_C]
        blk[B_COEF2 * LANES + ln] = state[i, STATE_C + 1]
        # The one place where an action becomes a command: the force u = clip(a, -1, 1)
        # max_force, or the damper coefficient from damper_min (a = -1) to damper_max (+1).
        a1 = min(1.0, max(-1.0, action[i, 0]))
        a2 = min(1.0, max(-1.0, action[i, 1]))
        blk[B_CMD1 * LANES + ln] = c_lo + 0.5 * (a1 + 1.0) * c_span if semi else a1 * max_force
        blk[B_CMD2 * LANES + ln] = c_lo + 0.5 * (a2 + 1.0) * c_span if semi else a2 * max_force
        blk[B_LIVE * LANES + ln] = 1.0 if b + ln < m else 0.0
        for r in range(B_SUBSTEPS, B_WK_STATE):
            blk[r * LANES + ln] = 0.0
        for q in range(nsec):
            blk[(B_WK_STATE + 2 * q) * LANES + ln] = zi[i, q, 0]
            blk[(B_WK_STATE + 2 * q + 1) * LANES + ln] = zi[i, q, 1]
        if pc is not None:  # resolved at compile time (the type of pc)
            for r in range(CAR_CONSTANTS):
                blk[(B_CONST + r) * LANES + ln] = pc[i, r]
    for j in range(cfg.nsub):
        for ln in range(LANES):
            i = mem[min(b + ln, m - 1)]
            blk[B_H1 * LANES + ln] = road[i, k[i] + j + 1, 0]
            blk[B_H2 * LANES + ln] = road[i, k[i] + j + 1, 1]
        _actuate_lanes(blk, cfg.lag, semi, c)
        newmark_block(blk, kt, ct, md, c, nm, cfg.tol, cfg.max_iter, pc)
        _end_newton_lanes(blk)
        _wk_lanes(blk, sos)
        accumulate_lanes(blk, c, cfg.inv_rattle2, cfg.inv_static_front, cfg.inv_static_rear,
                         f2max, cfg.bump_stop, pc)
    for ln in range(min(LANES, m - b)):
        i = mem[b + ln]
        code = int(blk[B_CODE * LANES + ln])
        iters[i] = int(blk[B_ITERS_TOTAL * LANES + ln])
        status[i] = code
        for t in range(terms.shape[1]):
            terms[i, t] = 0.0
        power[i] = 0.0
        # A failed Newton step leaves the member as it was before the control step.
        if code != STATUS_NEWTON_FAILED and code != STATUS_NONFINITE:
            for r in range(STATE_U):
                state[i, r] = blk[(B_X + r) * LANES + ln]
            state[i, STATE_U] = blk[B_U1 * LANES + ln]
            state[i, STATE_U + 1] = blk[B_U2 * LANES + ln]
            state[i, STATE_C] = blk[B_COEF1 * LANES + ln]
            state[i, STATE_C + 1] = blk[B_COEF2 * LANES + ln]
            state[i, STATE_CMD] = blk[B_CMD1 * LANES + ln]
            state[i, STATE_CMD + 1] = blk[B_CMD2 * LANES + ln]
            for q in range(nsec):
                zi[i, q, 0] = blk[(B_WK_STATE + 2 * q) * LANES + ln]
                zi[i, q, 1] = blk[(B_WK_STATE + 2 * q + 1) * LANES + ln]
            done = int(blk[B_SUBSTEPS * LANES + ln])
            k[i] += done
            if done > 0:
                power[i] = blk[B_POWER * LANES + ln] / done
                for t in range(ACCUMULATED_TERMS):
                    terms[i, t] = -weights[t] * blk[(B_ACC + t) * LANES + ln] / done
        if code != 0:
            terms[i, _TERMINATION] = -cfg.termination_penalty
        total = 0.0
        for t in range(terms.shape[1]):
            total += terms[i, t]
        rewards[i] = total


BATCH_FIELDS = (
    "state", "zi", "road", "k", "steps", "speed", "n_valid", "p", "mdiag", "cmat", "kbar",
    "nm", "sos", "inv_scales", "settings", "terms", "rewards", "iters", "status", "power",
    "sensors", "obs", "road_now", "noise", "noise_pos", "noise_rms", "speed_biased", "pc")
"""The fields of a :class:`StepBatch`, in the order of :func:`step_batch`'s tuple."""


@structref.register
class StepBatchType(ArrayStructType):
    """The numba type of a :class:`StepBatch`."""


class StepBatch(structref.StructRefProxy):
    """The arrays and records a kernel steps (members' rows and the shared constants, named
    by :data:`BATCH_FIELDS`), as one argument (:class:`road_env.layout.ArrayStructType`)."""


structref.define_proxy(StepBatch, StepBatchType, list(BATCH_FIELDS))


@njit(cache=True)
def step_batch(arrays):
    """A :class:`StepBatch` of ``arrays`` (a tuple in the order of :data:`BATCH_FIELDS`);
    compiled and cached here, as the proxy's own constructor is compiled anew per process."""
    return StepBatch(*arrays)


@njit(cache=True, nogil=True)
def step_kernel(measure, action, active, batch):
    """Advance every active member by one control step, then observe (and, with
    ``measure``, add the measurement noise).

    action (N, 2) in [-1, 1] (clipped); active (N,) bool; ``batch`` the
    :class:`StepBatch` of the N members, whose fields are read into locals of the same
    names: state (N, STATE_SIZE) (:mod:`road_env.layout`); zi (N, n_sec, 2) Wk filter
    state; road (N, L, 2) front and rear road at sim_dt; k (N,) road sample of the current
    state; speed (N,) the measured speed the observation shows; n_valid (N,) valid preview
    entries; p the parameter record; nm the Newmark record; settings the
    :class:`StepSettings` record. Writes terms (N, 5) weighted reward terms (REWARD_TERMS
    order), rewards (N,), iters, status, power (N,) the actuators' mean power over the
    control step (W, see :func:`_actuate_lanes`), sensors, obs and road_now (N, 2) the true
    road under the wheels. With ``measure`` each active member's sensors and measured speed
    get the noise of the next row of its block (:func:`road_env.observation.add_measurement_noise`:
    noise (N, steps, width), noise_pos (N,), noise_rms (N_SENSORS,), speed_biased (N,)).
    ``pc`` is None (every car is the vehicle of p, mdiag, cmat, kbar) or (N, CAR_CONSTANTS)
    the per-car constants of :mod:`road_env.layout` (each car its own vehicle). Returns the
    number of members whose noise block is spent (they need a new one), or -1, changing
    nothing, if an active action is NaN.
    """
    (state, zi, road, k, steps, speed, n_valid, p, mdiag, cmat, kbar, nm, sos, inv_scales,
     settings, terms, rewards, iters, status, power, sensors, obs, road_now, noise, noise_pos,
     noise_rms, speed_biased, pc) = (
        batch.state, batch.zi, batch.road, batch.k, batch.steps, batch.speed, batch.n_valid,
        batch.p, batch.mdiag, batch.cmat, batch.kbar, batch.nm, batch.sos, batch.inv_scales,
        batch.settings, batch.terms, batch.rewards, batch.iters, batch.status, batch.power,
        batch.sensors, batch.obs, batch.road_now, batch.noise, batch.noise_pos,
        batch.noise_rms, batch.speed_biased, batch.pc)
    n = state.shape[0]
    for i in range(n):
        if active[i] and (np.isnan(action[i, 0]) or np.isnan(action[i, 1])):
            return -1
    mem = np.empty(n, dtype=np.int64)
    m = 0
    for i in range(n):
        if active[i]:
            mem[m] = i
            m += 1
        else:
            iters[i] = 0
            status[i] = 0
            rewards[i] = 0.0
            power[i] = 0.0
            for t in range(terms.shape[1]):
                terms[i, t] = 0.0
    blk = np.zeros((B_WK_STATE + 2 * sos.shape[0]) * LANES)
    kt = upper(kbar)
    ct = entries(cmat)
    md = (mdiag[0], mdiag[1], mdiag[2], mdiag[3], mdiag[4])
    c = model_constants(p)
    nmt = newmark_tuple(nm)
    cfg = read_step_settings(settings)
    for b in range(0, m, LANES):
        _step_block(mem, b, m, blk, action, state, zi, road, k, sos, cfg, terms,
                    rewards, iters, status, power, kt, ct, md, c, nmt, pc)
    rows = mem[:m]
    for i in rows:
        steps[i] += 1
    observe_rows(rows, state, road, k, speed, n_valid, c, inv_scales, cfg, sensors, obs,
                 road_now)
    spent = 0
    if measure:
        spent = add_measurement_noise(rows, noise, noise_pos, noise_rms, inv_scales, sensors,
                                      obs, cfg.speed_noise, speed_biased, speed)
    return spent


@njit(cache=True, nogil=True)
def warm_kernel(n_warm, zero, active, batch, failed):
    """``n_warm`` control steps of the active members of ``batch`` with the actions
    ``zero``, in one call, without measurement noise (nothing reads their observations);
    ``failed`` marks the members that a step ended with a non-zero status."""
    status = batch.status
    for _ in range(n_warm):
        step_kernel(False, zero, active, batch)
        for i in range(active.shape[0]):
            if active[i] and status[i] != 0:
                failed[i] = True
    return 0


@njit(cache=True, nogil=True)
def warm_record_kernel(n_warm, measure, zero, active, batch, failed, sensors_out, force_out,
                       speed_out):
    """:func:`warm_kernel` with each step's measurement noise (``measure``, as in
    :func:`step_kernel`) and what an estimator reads after each step t: member i's measured
    sensors in ``sensors_out[i, t]`` (N_SENSORS,), its actuator forces in ``force_out[i, t]``
    (2,) and its measured speed in ``speed_out[i, t]``, for every active member. The caller
    bounds ``n_warm`` so that no member uses its block of noise up before the last step."""
    status = batch.status
    sensors = batch.sensors
    state = batch.state
    speed = batch.speed
    for t in range(n_warm):
        step_kernel(measure, zero, active, batch)
        for i in range(active.shape[0]):
            if active[i]:
                if status[i] != 0:
                    failed[i] = True
                for c in range(sensors.shape[1]):
                    sensors_out[i, t, c] = sensors[i, c]
                force_out[i, t, 0] = state[i, STATE_U]
                force_out[i, t, 1] = state[i, STATE_U + 1]
                speed_out[i, t] = speed[i]
    return 0
