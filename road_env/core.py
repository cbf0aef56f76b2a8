"""The batched environment core shared by the single and the native vector environment.

:class:`HalfCarCore` holds N cars, their roads, their causal Wk comfort filters, their
sensor noise and their road estimator, and advances all of them with the compiled step of
:mod:`road_env.kernels` (one control step of N cars, ``LANES`` at a time, on the pool's
threads for a large batch). The single environment is a core of size one.

Drives and episodes: :meth:`HalfCarCore.reset` starts a new drive (with
``params_distribution`` a vehicle drawn for it, the static equilibrium, a new road from the
member's generator, the passive warm-up drive); an episode is a window of
a drive, and :meth:`HalfCarCore.continue_drive` begins the next one where the car is. Each
car's road lives in a sliding window (``ROAD_HISTORY_SECONDS`` behind the car, about
``ROAD_CHUNK_SECONDS`` and the preview ahead) that :class:`road_env.road_stream.RoadStream`
refills as the car advances.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Callable, Sequence

import numpy as np

from road_env.comfort import wk_sos
from road_env.config import HalfCarConfig, episode_options
from road_env.dynamics import (
    STATUS_OK,
    NewtonConvergenceError,
    damping_matrix,
    mass_matrix,
    static_equilibrium,
)
from road_env.estimator import check_estimator, resolve_estimator
from road_env.kernels import (
    BATCH_FIELDS,
    STATUS_MESSAGES,
    StepBatch,
    StepSettings,
    step_batch,
    step_kernel,
    warm_kernel,
    warm_record_kernel,
)
from road_env.layout import (
    CAR_CONSTANTS,
    K_INV_STATIC,
    N_DOF,
    STATE_A,
    STATE_C,
    STATE_CMD,
    STATE_SIZE,
    STATE_U,
    STATE_V,
    STATE_X,
    record,
)
from road_env.newmark import car_constant_row, effective_stiffness, newmark_constants
from road_env.observation import (
    N_SENSORS,
    NOMINAL_NOISE,
    OBSERVATION_MODES,
    SENSOR_SCALES,
    add_measurement_noise,
    observe_members,
    write_estimate,
)
from road_env.params import GRAVITY, VehicleParams
from road_env.reward import REWARD_TERMS
from road_env.road import bump_profile, pothole_profile
from road_env.road_stream import RoadStream, shift_windows
from road_env.simulation import consistent_acceleration
from road_env.validation import check_int

NOISE_BLOCK = 128
"""Control steps of measurement noise drawn at once per member."""

__all__ = ["HalfCarCore", "ROAD_HISTORY_SECONDS", "ROAD_CHUNK_SECONDS", "PARALLEL_MIN_ENVS"]

ROAD_HISTORY_SECONDS = 1.0  # [s] of road kept behind the car
ROAD_CHUNK_SECONDS = 10.0  # [s] of drive generated ahead at each refill
PARALLEL_MIN_ENVS = 64
"""Batches of at least this many cars are stepped on threads."""
# Threads that step a large batch (the machine's cores, at most 8; 1 disables them).
_THREADS = max(1, min(8, os.cpu_count() or 1))


class HalfCarCore:
    """N half cars with their roads, comfort filters and estimators, stepped as one batch.

    Parameters
    ----------
    config : HalfCarConfig
    n_envs : int
        Batch size.
    """

    def __init__(self, config: HalfCarConfig, n_envs: int) -> None:
        self.config = config
        self.n = n_envs = check_int("n_envs", n_envs, 1)
        c = config
        p = c.params
        self.mode = OBSERVATION_MODES.index(c.observation)
        self.nsub = c.substeps
        self.n_steps = c.episode_steps
        self.n_warm = c.warmup_steps
        # The road window: ROAD_HISTORY_SECONDS behind the car, then ROAD_CHUNK_SECONDS of
        # drive and the preview ahead; refilled from the road stream as the car advances.
        self.road_history = round(ROAD_HISTORY_SECONDS / c.sim_dt)
        self.road_len = (self.road_history
                         + (round(ROAD_CHUNK_SECONDS / c.control_dt) + c.preview_steps + 1)
                         * self.nsub + 1)
        self.road_stream = RoadStream(n_envs, c.sim_dt, p.wheelbase, c.road_method)
        self._p = p.as_record()
        nm = newmark_constants(c.sim_dt, c.integrator.gamma, c.integrator.beta)
        self._nm = record(nm)
        self._newmark = nm
        # Each member's vehicle; with params_distribution each has its own step constants
        # (None: every member is the config's vehicle, the kernels' shared-constant path).
        self.car_params = [p] * n_envs
        self._pc = None if c.params_distribution is None else np.tile(
            self._constant_row(p), (n_envs, 1))
        self._mdiag = np.diag(mass_matrix(p)).copy()
        self._cmat = damping_matrix(p)
        self._kbar = effective_stiffness(p, nm)
        self._lag = math.exp(-c.sim_dt / c.actuator_tau) if c.actuator_tau > 0 else 0.0
        self._sos = np.ascontiguousarray(wk_sos(c.sim_dt))
        self._inv_scales = 1.0 / SENSOR_SCALES
        self.static_tyre_load = np.array(p.static_tyre_loads(GRAVITY))
        self._inv_static = 1.0 / self.static_tyre_load
        self.obs_dim = c.obs_dim
        # Batch state.
        self.state = np.zeros((n_envs, STATE_SIZE))
        self.zi = np.zeros((n_envs, self._sos.shape[0], 2))
        self.road = np.zeros((n_envs, self.road_len, 2))
        self.k = np.zeros(n_envs, dtype=np.int64)
        self.steps = np.zeros(n_envs, dtype=np.int64)
        self.speed = np.full(n_envs, c.speed)
        # The speed the car measures (odometry): biased per drive, noisy per step.
        self.speed_measured = np.full(n_envs, c.speed)
        self._speed_biased = np.full(n_envs, c.speed)
        self.n_valid = np.zeros(n_envs, dtype=np.int64)
        self.sensors = np.zeros((n_envs, N_SENSORS))
        self.obs = np.zeros((n_envs, self.obs_dim), dtype=np.float32)
        self._road_now = np.zeros((n_envs, 2))  # true road under the wheels, by the kernels
        self.terms = np.zeros((n_envs, len(REWARD_TERMS)))
        self.rewards = np.zeros(n_envs)
        self.iters = np.zeros(n_envs, dtype=np.int64)
        self.status = np.zeros(n_envs, dtype=np.int64)
        self.power = np.zeros(n_envs)
        self._semi = c.actuation == "semi_active"
        # The damper coefficient of a new drive: the one of the zero action.
        self._coef0 = 0.5 * (c.damper_min + c.damper_max) if self._semi else 0.0
        self._noise = NOMINAL_NOISE * c.sensor_noise
        self._noise_rngs: list[np.random.Generator | None] = [None] * n_envs
        # Each member's standard normals, drawn NOISE_BLOCK steps at a time from its own
        # generator (the same stream as one step at a time): per step its sensor noise,
        # then its speed noise.
        self._noise_width = (N_SENSORS if c.sensor_noise > 0.0 else 0) + (
            1 if c.speed_noise > 0.0 else 0)
        self._noise_block = np.zeros((n_envs, NOISE_BLOCK, max(self._noise_width, 1)))
        self._noise_pos = np.full(n_envs, NOISE_BLOCK, dtype=np.int64)
        self._road_steps = 0
        # Passing all_active as ``active`` to step() marks a step of every member.
        self.all_active = self._all_active = np.ones(n_envs, dtype=np.bool_)
        self._every = np.arange(n_envs, dtype=np.int64)
        self._executor = None
        self._chunk_cache: list | None = None
        self._cfg = record(StepSettings(
            nsub=self.nsub, tol=c.integrator.tol, max_iter=c.integrator.max_iter,
            lag=self._lag, inv_rattle2=1.0 / c.rattle_space**2,
            inv_static_front=float(self._inv_static[0]),
            inv_static_rear=float(self._inv_static[1]), max_force=c.max_force,
            semi=int(self._semi), damper_min=c.damper_min, damper_max=c.damper_max,
            bump_stop=c.bump_stop, w_comfort=c.w_comfort, w_travel=c.w_travel,
            w_tyre_load=c.w_tyre_load, w_actuator=c.w_actuator,
            termination_penalty=c.termination_penalty, preview_steps=c.preview_steps,
            mode=self.mode, speed_noise=c.speed_noise))
        self._serial_batch = self._batch(slice(0, n_envs))
        self._threaded = n_envs >= PARALLEL_MIN_ENVS and _THREADS > 1
        self._measured = self._noise_width > 0  # the step kernel adds measurement noise
        self._post_observe = (c.sensor_noise > 0.0 or c.speed_noise > 0.0
                              or c.observation == "estimated")
        self.road_estimate = np.zeros((n_envs, 2))
        self.estimator = None
        if c.observation == "estimated":  # the config resolved its estimator
            self.estimator = check_estimator(resolve_estimator(c.estimator)(
                n_envs=n_envs, sim_dt=c.sim_dt, control_dt=c.control_dt, params=p,
                preview_steps=c.preview_steps,
            ), c.estimator if isinstance(c.estimator, str) else repr(c.estimator))

    # ------------------------------------------------------------------ options
    def check_options(self, options: dict | None) -> dict:
        """Validate reset options; returns the new drive's settings
        (:func:`road_env.config.episode_options`)."""
        return episode_options(self.config, options)

    # ------------------------------------------------------------------ reset
    def reset(self, indices: Sequence[int], rngs: Sequence[np.random.Generator],
              settings: Sequence[dict]) -> None:
        """Start a new drive for batch members ``indices`` with their generators/settings.

        A drive starts at the static equilibrium on a new road drawn from the member's
        generator, drives passively for ``warmup_seconds`` (the estimator warms up on it),
        and then its first episode begins. See :meth:`continue_drive` for the episodes after.
        """
        c = self.config
        for i, rng, opt in zip(indices, rngs, settings, strict=True):
            speed = opt["speed"]
            event = None
            if opt["event"] != "none":
                make = bump_profile if opt["event"] == "bump" else pothole_profile
                start = speed * (c.warmup_seconds + opt["event_time"])
                length = (start + opt["event_length"]) / speed + 2 * c.sim_dt
                event = make(opt["event_height"], opt["event_length"], start, speed, length,
                             c.sim_dt)
            self.road_stream.start(i, rng, opt["road_class"], speed, event)
            # The sensor noise has a generator of its own, so that the road does not
            # depend on the noise level.
            self._noise_rngs[i] = rng.spawn(1)[0]
            self.speed[i] = speed
            bias = opt["speed_bias"]
            if bias is None:
                r = c.speed_bias_range
                bias = self._noise_rngs[i].uniform(-r, r) if r > 0.0 else 0.0
            self._speed_biased[i] = speed * (1.0 + bias)
            self.speed_measured[i] = self._speed_biased[i]
            if self._noise_width:  # after the bias: the generator's stream order
                self._refill_noise(i)
            if self._pc is not None:
                # The vehicle of the drive, from a generator of its own (the road does not
                # depend on the draws).
                q = c.params_distribution.draw(c.params, rng.spawn(1)[0])
                self.car_params[i] = q
                self._pc[i] = self._constant_row(q)
        idx = np.asarray(indices, dtype=np.int64)
        self._threaded_rows(self._fill_new, idx)
        self._start_rows(idx)
        self._road_steps = 0
        if self.estimator is not None:
            self.estimator.reset(idx)
        if self.n_warm > 0:
            self._warm_up(idx)
        self._observe(idx)

    def _start_rows(self, idx: np.ndarray) -> None:
        """The static equilibrium and the episode counters of a new drive of members idx,
        on their first road window; the cars of one vehicle are solved as one batch."""
        c = self.config
        groups: dict[int, list[int]] = {}
        for i in idx.tolist():
            groups.setdefault(id(self.car_params[i]), []).append(i)
        for rows in groups.values():
            members = np.array(rows, dtype=np.int64)
            p = self.car_params[rows[0]]
            h0 = self.road[members, 0]
            x0 = static_equilibrium(h0, p)
            self.state[members] = 0.0
            self.state[members, STATE_X:STATE_X + N_DOF] = x0
            self.state[members, STATE_A:STATE_A + N_DOF] = consistent_acceleration(
                x0, np.zeros(N_DOF), h0, np.zeros(2), p)
            # Rear preview steps an estimator can know: the front wheel passed that road.
            self.n_valid[members] = np.minimum(c.preview_steps, np.floor(
                p.wheelbase / self.speed[members] / c.control_dt + 1e-9))
        self.state[idx, STATE_C:STATE_C + 2] = self._coef0
        self.state[idx, STATE_CMD:STATE_CMD + 2] = self._coef0
        self.zi[idx] = 0.0
        self.k[idx] = 0
        self.steps[idx] = 0

    def _constant_row(self, params: VehicleParams) -> np.ndarray:
        """A member's row of per-car constants (:data:`road_env.layout.CAR_CONSTANTS`)."""
        row = car_constant_row(params, self._newmark)
        row[K_INV_STATIC:CAR_CONSTANTS] = 1.0 / np.array(params.static_tyre_loads(GRAVITY))
        return row

    def params_of(self, i: int) -> dict[str, float]:
        """The vehicle of member i's drive, ``{field: value}``."""
        return dataclasses.asdict(self.car_params[i])

    def continue_drive(self, indices: Sequence[int]) -> None:
        """Begin the next episode of members ``indices`` where their drive is now.

        The car, its road, its comfort filter and its estimator carry on; only the episode's
        step count starts again. The observation is the one of the drive's current instant.
        """
        idx = np.asarray(indices, dtype=np.int64)
        self.steps[idx] = 0
        self.status[idx] = 0

    def _refill(self, idx: np.ndarray) -> None:
        """Slide the road window of members idx forward to the car, with new road ahead."""
        shifts = self.k[idx] - self.road_history
        idx = idx[shifts > 0]
        self._threaded_rows(self._slide, idx)
        self._road_steps = 0

    def _fill_new(self, rows: np.ndarray) -> None:
        self.road_stream.fill(rows, np.full(rows.size, self.road_len), self.road,
                              np.zeros(rows.size, dtype=np.int64))

    def _slide(self, rows: np.ndarray) -> None:
        shifts = self.k[rows] - self.road_history
        shift_windows(self.road, rows, shifts)
        self.road_stream.fill(rows, shifts, self.road, self.road_len - shifts)
        self.k[rows] -= shifts

    def _threaded_rows(self, fn: Callable[[np.ndarray], None], rows: np.ndarray) -> None:
        """``fn(part)`` for parts of the members ``rows``, on the pool's threads for many
        (the road kernels and numpy's fills release the GIL; members share nothing)."""
        if rows.size < 2 * _THREADS or _THREADS == 1:
            if rows.size:
                fn(rows)
            return
        parts = np.array_split(rows, _THREADS)
        jobs = [self._pool().submit(fn, part) for part in parts[1:]]
        fn(parts[0])
        for job in jobs:
            job.result()

    def _steps_left(self, active: np.ndarray) -> int:
        """Control steps every active member can take before its road window runs out."""
        last = self.road_len - 1 - self.config.preview_steps * self.nsub
        return int((last - self.k[active].max()) // self.nsub)

    def _ensure_road(self, active: np.ndarray) -> None:
        """Refill the windows of the active members that the next step would run past.

        ``_road_steps`` is a lower bound of the steps every member can take before its
        window runs out (members advance one step per call at most), so most calls cost
        one comparison."""
        if self._road_steps > 0:
            self._road_steps -= 1
            return
        need = active & (self.k + (self.config.preview_steps + 1) * self.nsub
                         > self.road_len - 1)
        if need.any():
            self._refill(np.flatnonzero(need))
        self._road_steps = self._steps_left(np.ones(self.n, dtype=np.bool_)) - 1

    def _warm_up(self, idx: np.ndarray) -> None:
        """Drive members idx passively for ``warmup_seconds`` before their episode starts.

        The car reaches a driving state and the estimator sees the road it drives on, in
        every observation mode alike. The other members and the step outputs are untouched.
        """
        if not idx.size:
            return
        outputs = (self.terms, self.rewards, self.iters, self.status, self.power, self.steps,
                   self.sensors, self.obs)
        keep = [a.copy() for a in outputs]
        active = np.zeros(self.n, dtype=np.bool_)
        active[idx] = True
        zero = np.zeros((self.n, 2))
        failed = np.zeros(self.n, dtype=np.bool_)
        # The compiled kernel runs the warm-up in pieces. Without an estimator nothing reads
        # its observations: each piece's measurement noise is drawn and skipped, so that the
        # noise stream after the warm-up is the one the stepped warm-up leaves. With one,
        # the kernel adds each step's noise and records what the estimator reads, which is
        # then fed to it piece by piece (the warm-up is passive: nothing the estimator
        # returns acts on the car).
        members = np.flatnonzero(active)
        left = self.n_warm
        while left > 0:
            self._ensure_road(active)
            n = min(left, self._steps_left(active))
            if self._noise_width:
                n = min(n, NOISE_BLOCK - int(self._noise_pos[idx].max()))
            if self.estimator is None:
                self._run_chunks(warm_kernel, (n,), (zero,), active, (failed,))
                if self._noise_width:
                    self._noise_pos[idx] += n
            else:
                n = min(n, NOISE_BLOCK)
                record = (np.empty((self.n, n, self.sensors.shape[1])), np.empty((self.n, n, 2)),
                          np.empty((self.n, n)))
                self._run_chunks(warm_record_kernel, (n, self._measured), (zero,), active,
                                 (failed, *record))
                self._feed_estimator(members, *record)
            if self._noise_width:
                self._threaded_rows(self._refill_noise_rows,
                                    idx[self._noise_pos[idx] >= NOISE_BLOCK])
            left -= n
        self._road_steps = 0  # the kernel advanced the members without counting
        for a, saved in zip(outputs, keep, strict=True):
            a[...] = saved
        self.steps[idx] = 0
        if failed.any():
            bad = np.flatnonzero(failed).tolist()
            raise NewtonConvergenceError(
                f"the passive warm-up drive failed for batch members {bad} "
                f"(warmup_seconds={self.config.warmup_seconds})"
            )

    def _feed_estimator(self, members: np.ndarray, sensors: np.ndarray, force: np.ndarray,
                        speed: np.ndarray) -> None:
        """Give the estimator the recorded samples of ``members``: ``sensors`` (N, T, 9),
        ``force`` (N, T, 2) and ``speed`` (N, T) of the whole batch, through its
        ``update_sequence`` if it has one, else by T calls of ``update``."""
        if members.size != self.n:
            sensors, force, speed = sensors[members], force[members], speed[members]
        feed = getattr(self.estimator, "update_sequence", None)
        if callable(feed):
            feed(members, sensors, force, speed)
            return
        for t in range(sensors.shape[1]):  # each step's samples as update receives them
            self.estimator.update(members, np.ascontiguousarray(sensors[:, t]),
                                  np.ascontiguousarray(force[:, t]),
                                  np.ascontiguousarray(speed[:, t]))

    # ------------------------------------------------------------------ step
    def step(self, action: np.ndarray, active: np.ndarray) -> np.ndarray:
        """Advance the active members by one control step; returns the rewards (N,).

        ``active`` (N,) bool; pass :attr:`all_active` (unchanged) to step every member.

        ``action`` (N, 2) float64 in [-1, 1] (clipped; NaN raises ValueError and changes
        nothing). Weighted reward terms land in ``self.terms`` (N, 5), Newton iterations
        in ``self.iters``, status codes in ``self.status``, the actuators' mean power over
        the step in ``self.power`` (W; never positive for the semi-active dampers),
        observations in ``self.obs``.
        """
        threaded = self._threaded
        if threaded and np.isnan(action if active is self._all_active else action[active]).any():
            raise ValueError(f"action must not contain NaN, got {action.tolist()}")
        self._ensure_road(active)
        if threaded:
            codes = self._run_chunks(step_kernel, (self._measured,), (action,), active)
            spent = -1 if min(codes) < 0 else sum(codes)
        else:
            spent = step_kernel(self._measured, action, active, self._serial_batch)
        if spent < 0:
            raise ValueError(f"action must not contain NaN, got {action.tolist()}")
        if spent:
            self._threaded_rows(self._refill_noise_rows,
                                np.flatnonzero(self._noise_pos >= NOISE_BLOCK))
        if self.estimator is not None:
            self._estimate(self._every if active is self._all_active else np.flatnonzero(active))
        return self.rewards

    def _batch(self, sl: slice) -> StepBatch:
        """The kernels' :class:`~road_env.kernels.StepBatch` of members ``sl``: views of
        their rows, and the shared constants."""
        fields = {
            "state": self.state[sl], "zi": self.zi[sl], "road": self.road[sl],
            "k": self.k[sl], "steps": self.steps[sl], "speed": self.speed_measured[sl],
            "n_valid": self.n_valid[sl], "p": self._p, "mdiag": self._mdiag,
            "cmat": self._cmat, "kbar": self._kbar, "nm": self._nm, "sos": self._sos,
            "inv_scales": self._inv_scales, "settings": self._cfg, "terms": self.terms[sl],
            "rewards": self.rewards[sl], "iters": self.iters[sl], "status": self.status[sl],
            "power": self.power[sl], "sensors": self.sensors[sl], "obs": self.obs[sl],
            "road_now": self._road_now[sl], "noise": self._noise_block[sl],
            "noise_pos": self._noise_pos[sl], "noise_rms": self._noise,
            "speed_biased": self._speed_biased[sl],
            "pc": None if self._pc is None else self._pc[sl]}
        return step_batch(tuple(fields[name] for name in BATCH_FIELDS))

    def _run_chunks(self, kernel: Callable, scalars: tuple, head: tuple, active: np.ndarray,
                    tail: tuple = ()) -> list:
        """``kernel(*scalars, *head[m], active[m], batch[m], *tail[m])`` for every member
        range m: one range on this thread for a small batch, one contiguous range per thread
        for a large one (the kernels release the GIL; members share nothing, so the result
        is the serial one, bit for bit). Returns the kernels' results."""
        if not self._threaded:
            return [kernel(*scalars, *head, active, self._serial_batch, *tail)]
        if self._chunk_cache is None:
            bounds = np.linspace(0, self.n, _THREADS + 1).round().astype(int)
            self._chunk_cache = [(slice(int(lo), int(hi)), self._batch(slice(int(lo), int(hi))))
                                 for lo, hi in zip(bounds[:-1], bounds[1:], strict=True)]
        chunks = self._chunk_cache
        jobs = [self._pool().submit(kernel, *scalars, *(h[sl] for h in head), active[sl],
                                    batch, *(t[sl] for t in tail))
                for sl, batch in chunks[1:]]
        sl, batch = chunks[0]
        first = kernel(*scalars, *(h[sl] for h in head), active[sl], batch,
                       *(t[sl] for t in tail))
        return [first] + [job.result() for job in jobs]

    def _pool(self):
        if self._executor is None:
            from concurrent.futures import ThreadPoolExecutor

            self._executor = ThreadPoolExecutor(max_workers=_THREADS - 1)
        return self._executor

    def close(self) -> None:
        """Shut the thread pool down (it is started again if the core steps again)."""
        if self._executor is not None:
            self._executor.shutdown(wait=True)
            self._executor = None

    def __getstate__(self) -> dict:
        # Threads and views into the arrays are rebuilt after unpickling.
        state = self.__dict__.copy()
        state["_executor"] = None
        state["_chunk_cache"] = None
        del state["_serial_batch"]
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._serial_batch = self._batch(slice(0, self.n))

    def _observe(self, idx: np.ndarray) -> None:
        observe_members(idx, self.state, self.road, self.k, self.speed_measured, self.n_valid,
                        self._p,
                        self._inv_scales, self._cfg, self.sensors, self.obs, self._road_now)
        if self._post_observe:
            self._measure(idx)

    def _refill_noise(self, i: int) -> None:
        """Member i's next NOISE_BLOCK steps of measurement noise, from its generator."""
        self._noise_rngs[i].standard_normal(out=self._noise_block[i])
        self._noise_pos[i] = 0

    def _refill_noise_rows(self, rows: np.ndarray) -> None:
        """:meth:`_refill_noise` of members ``rows`` (numpy fills without the GIL, so
        threads share the work; each member draws from its own generator)."""
        for i in rows.tolist():
            self._refill_noise(i)

    def _measure(self, idx: np.ndarray) -> None:
        """Sensor noise and the estimator's preview, for members idx (after they were
        observed; the step kernel adds the noise of a step itself)."""
        if self._noise_width:
            if add_measurement_noise(idx, self._noise_block, self._noise_pos, self._noise,
                                     self._inv_scales, self.sensors, self.obs,
                                     self.config.speed_noise, self._speed_biased,
                                     self.speed_measured):
                self._threaded_rows(self._refill_noise_rows,
                                    idx[self._noise_pos[idx] >= NOISE_BLOCK])
        if self.estimator is not None:
            self._estimate(idx)

    def _estimate(self, idx: np.ndarray) -> None:
        """The estimator's update and preview, for members idx (after their measurement)."""
        if idx.size:
            if idx is self._every:  # every member: views, no copies
                est = self.estimator.update(idx, self.sensors, self.actuator_force,
                                            self.speed_measured)
            else:
                est = self.estimator.update(idx, self.sensors[idx], self.actuator_force[idx],
                                            self.speed_measured[idx])
            ready = self.estimator.ready
            if not (isinstance(ready, np.ndarray) and ready.dtype == np.bool_):
                ready = np.asarray(ready, dtype=np.bool_)
            npv = self.config.preview_steps
            if (not isinstance(est, np.ndarray) or est.shape != (idx.size, npv + 3)
                    or not write_estimate(idx, est, ready, self.n_valid, npv, self.obs,
                                            self.road_estimate)):
                raise ValueError(
                    f"estimator.update must return finite values of shape ({idx.size}, "
                    f"{npv + 3}), got shape {np.shape(est)}"
                )

    # ------------------------------------------------------------------ accessors
    @property
    def displacement(self) -> np.ndarray:
        """(N, 5) view of the displacements, in the order of :data:`road_env.layout.DOF`."""
        return self.state[:, STATE_X:STATE_X + N_DOF]

    @property
    def velocity(self) -> np.ndarray:
        """(N, 5) view of the velocities."""
        return self.state[:, STATE_V:STATE_V + N_DOF]

    @property
    def acceleration(self) -> np.ndarray:
        """(N, 5) view of the accelerations (column 0: the seat, z_d'')."""
        return self.state[:, STATE_A:STATE_A + N_DOF]

    @property
    def actuator_force(self) -> np.ndarray:
        """(N, 2) view of the actuator forces acting now, front and rear (N)."""
        return self.state[:, STATE_U:STATE_U + 2]

    @property
    def damper_coefficient(self) -> np.ndarray:
        """(N, 2) view of the semi-active damper coefficients acting now (N s/m)."""
        return self.state[:, STATE_C:STATE_C + 2]

    @property
    def command(self) -> np.ndarray:
        """(N, 2) view of the commands held over the last completed control step, before
        the lag: the actuator forces (N) or, semi-active, the damper coefficients (N s/m).
        A step that fails (Newton, non-finite) leaves them, like the whole state, as before."""
        return self.state[:, STATE_CMD:STATE_CMD + 2]

    # ------------------------------------------------------------------ helpers
    def error_message(self, i: int) -> str | None:
        """What ended member i's last step (:data:`road_env.kernels.STATUS_MESSAGES`), or
        None if it ended well."""
        st = int(self.status[i])
        return None if st == STATUS_OK else STATUS_MESSAGES.get(st, f"status {st}")

    def road_now(self, i: int | None = None) -> np.ndarray:
        """True road under both wheels now (m): (2,) for member i, (N, 2) for all."""
        if i is None:
            return self._road_now.copy()
        return self._road_now[i].copy()
