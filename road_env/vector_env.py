"""Native vector environment of ``road_env/HalfCar-v0``: one compiled step over a batch."""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from road_env.config import HalfCarConfig
from road_env.core import HalfCarCore
from road_env.half_car_env import HalfCarEnv, check_action
from road_env.observation import OBS_BOUND
from road_env.params import VehicleParams
from road_env.reward import REWARD_TERMS

__all__ = ["HalfCarVectorEnv"]


class HalfCarVectorEnv(VectorEnv):
    """``num_envs`` half cars stepped as one batch by the physics kernel of :class:`HalfCarEnv`.

    Takes the keyword arguments of :class:`road_env.half_car_env.HalfCarEnv` (same names,
    types and defaults) plus ``num_envs`` and ``max_episode_steps`` (truncation after
    ``min(max_episode_steps, episode_seconds / control_dt)`` steps) and ``autoreset_mode``:
    ``NEXT_STEP`` (default) — the step after a sub-env ends resets it and returns its first
    observation with reward 0 — or ``SAME_STEP`` — a sub-env that ends is reset within the
    step, which returns its first observation, the last one in ``infos["final_obs"]`` (what
    stable-baselines3 expects, see ``agents.vec_env``). The reset is
    ``HalfCarEnv.reset()``'s: a truncated drive continues, a terminated one starts anew.
    Sub-env i has its own generator: ``reset(seed=s)`` seeds it with ``s + i``, so it
    reproduces ``HalfCarEnv`` reset with ``seed = s + i`` step for step.

    ``infos`` holds, per sub-env, ``reward_terms`` (dict of (N,) arrays), ``road`` (N, 2),
    ``newton_iterations`` (N,), ``actuator_power`` (N,), and ``error`` (str, masked) where
    a sub-env terminated. With ``params_distribution``, ``reset`` returns ``params``
    ({field: (N,) array}), the vehicle of each sub-env's drive.

    :meth:`plan_drives` gives sub-envs the settings of their next drive (a training loop
    drawing road classes and speeds per sub-env), and can make the current episode the
    last of its drive; :attr:`drive_started` marks the sub-envs whose last reset began a
    new drive.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 100,
                "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 1, max_episode_steps: int | None = None,
                 render_mode: str | None = None,
                 autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
                 **kwargs: Any) -> None:
        modes = (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP)
        if isinstance(autoreset_mode, str):
            autoreset_mode = next((m for m in modes if m.value == autoreset_mode), None)
        if autoreset_mode not in modes:
            raise ValueError(f"autoreset_mode must be one of {[m.value for m in modes]}, "
                             f"got {autoreset_mode!r}")
        self.metadata = {**self.metadata, "autoreset_mode": autoreset_mode}
        self.autoreset_mode = autoreset_mode
        if "params" in kwargs and kwargs["params"] is None:
            kwargs["params"] = VehicleParams()
        if kwargs.get("integrator", 0) is None:
            del kwargs["integrator"]
        config = HalfCarConfig(**kwargs)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be None or one of {self.metadata['render_modes']}, "
                f"got {render_mode!r}"
            )
        if max_episode_steps is not None and (
            isinstance(max_episode_steps, bool) or not isinstance(max_episode_steps, int)
            or max_episode_steps < 1
        ):
            raise ValueError(
                f"max_episode_steps must be a positive int or None, got {max_episode_steps!r}"
            )
        self.config = config
        self.core = HalfCarCore(config, num_envs)
        self.num_envs = num_envs
        self.render_mode = render_mode
        limit = self.core.n_steps
        self.max_episode_steps = limit if max_episode_steps is None else min(
            limit, max_episode_steps)
        self.single_action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.single_observation_space = spaces.Box(
            -OBS_BOUND, OBS_BOUND, (self.core.obs_dim,), np.float32)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self._rngs = [seeding.np_random()[0] for _ in range(num_envs)]
        self._seeded = np.zeros(num_envs, dtype=np.bool_)
        self._autoreset = np.zeros(num_envs, dtype=np.bool_)
        self._drive_alive = np.zeros(num_envs, dtype=np.bool_)
        self._needs_reset = True
        self._settings = [self.core.check_options(None)] * num_envs
        self._planned: list[dict[str, Any] | None] = [None] * num_envs
        self._last_episode = np.zeros(num_envs, dtype=np.bool_)
        self.drive_started = np.zeros(num_envs, dtype=np.bool_)
        """(N,) bool: the sub-envs whose latest reset (or autoreset) began a new drive."""

    def plan_drives(self, indices: Any, options: list[dict[str, Any]],
                    last_episode: bool | list[bool] = False) -> None:
        """Settings of the next new drive of the sub-envs ``indices``.

        ``options[k]`` (reset options, validated now; a rejected call changes nothing)
        applies to sub-env ``indices[k]`` when it next begins a drive: after a
        termination, a road event, a ``reset()`` without options, or the end of an episode
        marked ``last_episode`` (then the drive ends with that episode). A ``reset`` with
        options uses those and keeps the plan for the drive after.
        """
        idx = np.atleast_1d(np.asarray(indices, dtype=np.int64))
        if idx.size != len(options) or (idx.size and (idx.min() < 0
                                                      or idx.max() >= self.num_envs)):
            raise ValueError(f"indices must be {len(options)} sub-env indices in "
                             f"[0, {self.num_envs}), one per options dict, got {indices!r}")
        last = np.broadcast_to(np.asarray(last_episode, dtype=np.bool_), idx.shape)
        settings = [self.core.check_options(dict(o)) for o in options]
        for i, st, flag in zip(idx.tolist(), settings, last.tolist(), strict=True):
            self._planned[i] = st
            self._last_episode[i] = flag

    @property
    def drive_settings(self) -> list[dict[str, Any]]:
        """Each sub-env's current drive settings (road class, speed, event, ...; copies)."""
        return [dict(st) for st in self._settings]

    def _settings_for(self, i: int, default: dict[str, Any]) -> dict[str, Any]:
        """Sub-env i's settings for a new drive: its plan if it has one, else ``default``."""
        planned = self._planned[i]
        self._planned[i] = None
        self._last_episode[i] = False
        return default if planned is None else planned

    def reset(self, *, seed: int | list[int | None] | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        settings = self.core.check_options(options)
        if seed is None:
            seeds = [None] * self.num_envs
        elif isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            seeds = [int(seed) + i for i in range(self.num_envs)]
        elif isinstance(seed, (list, tuple)) and len(seed) == self.num_envs:
            seeds = list(seed)
        else:
            raise ValueError(
                f"seed must be None, an int or a list of {self.num_envs} seeds, got {seed!r}")
        fresh = np.ones(self.num_envs, dtype=np.bool_)
        if self.config.continue_drive and options is None:
            # Sub-envs without a seed whose drive goes on begin their next episode in it.
            fresh = ~self._drive_alive | np.array([s is not None for s in seeds])
            fresh |= np.array([st["event"] != "none" for st in self._settings])
            fresh |= self._last_episode
        for i in np.flatnonzero(fresh):
            if seeds[i] is not None or not self._seeded[i]:
                self._rngs[i] = seeding.np_random(seeds[i])[0]
                self._seeded[i] = True
            self._settings[i] = settings if options is not None else self._settings_for(
                i, settings)
        self.drive_started[:] = fresh
        if fresh.any():
            idx = np.flatnonzero(fresh)
            self.core.reset(idx.tolist(), [self._rngs[i] for i in idx],
                            [self._settings[i] for i in idx])
        if not fresh.all():
            self.core.continue_drive(np.flatnonzero(~fresh))
        self._drive_alive[:] = True
        self._autoreset[:] = False
        self._needs_reset = False
        info: dict[str, Any] = {"road": self.core.road_now()}
        if self.config.params_distribution is not None:
            rows = [self.core.params_of(i) for i in range(self.num_envs)]
            info["params"] = {k: np.array([r[k] for r in rows]) for k in rows[0]}
        return self.core.obs.copy(), info

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                 np.ndarray, dict[str, Any]]:
        if self._needs_reset:
            raise RuntimeError("call reset() before step()")
        core = self.core
        a = np.ascontiguousarray(check_action(actions, (self.num_envs, 2)))
        restart = self._autoreset
        active = ~restart
        self.drive_started[:] = False
        rewards = core.step(a, core.all_active if not restart.any() else active).copy()
        if restart.any():
            self._restart(restart)
            rewards[restart] = 0.0
            core.terms[restart] = 0.0
            core.status[restart] = 0
        terminated = core.status != 0
        truncated = (core.steps >= self.max_episode_steps) & ~terminated
        terminated &= active
        truncated &= active
        ended = terminated | truncated
        self._drive_alive &= ~terminated
        final: dict[str, Any] = {}
        if self.autoreset_mode == AutoresetMode.SAME_STEP:
            if ended.any():
                final_obs = np.empty(self.num_envs, dtype=object)
                for i in np.flatnonzero(ended):
                    final_obs[i] = core.obs[i].copy()
                final = {"final_obs": final_obs, "_final_obs": ended.copy()}
                errors = [core.error_message(i) for i in range(self.num_envs)]
                self._restart(ended)
        else:
            self._autoreset = ended
        n = self.num_envs
        ones = np.ones(n, dtype=np.bool_)
        terms = core.terms
        infos: dict[str, Any] = {
            "reward_terms": {name: terms[:, c].copy() for c, name in enumerate(REWARD_TERMS)},
            "_reward_terms": ones,
            "road": core.road_now(),
            "_road": ones,
            "newton_iterations": core.iters.copy(),
            "_newton_iterations": ones,
            "actuator_power": core.power.copy(),
            "_actuator_power": ones,
        }
        if core.estimator is not None:
            infos["road_estimate"] = core.road_estimate.copy()
            infos["_road_estimate"] = ones
        if terminated.any():
            if not final:
                errors = [core.error_message(i) for i in range(n)]
            infos["error"] = np.array([e or "" for e in errors], dtype=object)
            infos["_error"] = terminated.copy()
        infos.update(final)
        return core.obs.copy(), rewards.astype(np.float64), terminated, truncated, infos

    def _restart(self, members: np.ndarray) -> None:
        """Begin the next episode of the sub-envs ``members`` (bool mask) as
        ``HalfCarEnv.reset()`` would: the drive goes on unless it terminated, it has a road
        event or ``continue_drive`` is off; a new drive keeps the settings of the last
        ``reset(options)``."""
        core = self.core
        fresh = members & (~self._drive_alive | self._last_episode)
        if not self.config.continue_drive:
            fresh = members.copy()
        fresh |= members & np.array([st["event"] != "none" for st in self._settings])
        self.drive_started[:] = fresh
        if fresh.any():
            idx = np.flatnonzero(fresh)
            for i in idx.tolist():
                self._settings[i] = self._settings_for(i, self._settings[i])
            core.reset(idx.tolist(), [self._rngs[i] for i in idx],
                       [self._settings[i] for i in idx])
        if (members & ~fresh).any():
            core.continue_drive(np.flatnonzero(members & ~fresh))
        self._drive_alive |= members

    def close_extras(self, **kwargs: Any) -> None:
        core = getattr(self, "core", None)  # None when construction was refused
        if core is not None:
            core.close()

    def render(self) -> tuple[np.ndarray, ...] | None:
        if self.render_mode is None:
            return None
        from road_env.rendering import render_half_car

        return tuple(render_half_car(self.core, i) for i in range(self.num_envs))


# Same documented arguments as the single env.
HalfCarVectorEnv.__init__.__doc__ = HalfCarEnv.__doc__
