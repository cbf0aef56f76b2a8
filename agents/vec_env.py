"""A stable-baselines3 ``VecEnv`` over the native batched environment: N cars, one compiled
step per call, in one process.

stable-baselines3 does not train on a Gymnasium ``VectorEnv``: its ``VecEnv`` resets a
finished sub-env within the step and reports the last observation as
``infos[i]["terminal_observation"]`` (and ``infos[i]["TimeLimit.truncated"]`` for a time
limit). :class:`HalfCarVecEnv` runs :class:`road_env.vector_env.HalfCarVectorEnv` with
``autoreset_mode=SAME_STEP`` and speaks that API, so that it equals SB3's ``DummyVecEnv`` of
single envs of ``gym.make("road_env/HalfCar-v0")`` (seeded ``seed + i``) step for step,
episode ends included, at the speed of the batch. ``VecMonitor`` records its episodes.

With ``draws`` (:class:`agents.training.RoadDraws`), every sub-env draws the road class,
speed and event of each of its drives, ``episodes_per_drive`` episodes long, as
:class:`agents.training.RandomRoadWrapper` does: sub-env i equals that wrapper around a
single env seeded ``seed + i``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvWrapper

from agents.features import MountVelocity, augmented_space
from agents.preview_flags import flag_filter
from agents.training import (
    RoadDraws,
    check_episodes_per_drive,
    draws_generator,
    road_reward_scale,
)
from road_env.config import REGISTERED_KWARGS
from road_env.reward import REWARD_TERMS
from road_env.vector_env import HalfCarVectorEnv

__all__ = ["HalfCarVecEnv", "VecRoadScaledReward", "VecMountVelocity", "VecDropValidityFlags"]


class HalfCarVecEnv(VecEnv):
    """``num_envs`` half cars as one stable-baselines3 ``VecEnv``.

    Parameters
    ----------
    num_envs : int
        Batch size.
    draws : agents.training.RoadDraws, optional
        Training roads drawn per drive and sub-env; None: every drive has the reset options.
    episodes_per_drive : int, default 1
        Episodes of a drive with ``draws`` (fewer after a termination or a road event).
    roads : list of (seed, options), optional
        Fixed roads, one per sub-env: every ``reset`` begins them again (validation, as
        :class:`agents.training.FixedRoadsWrapper`).
    **env_kwargs
        Keyword arguments of ``gym.make("road_env/HalfCar-v0")``: those of
        :class:`road_env.half_car_env.HalfCarEnv`, the registered settings
        (:data:`road_env.config.REGISTERED_KWARGS`: sensor noise, measured speed, warm-up,
        estimated preview) where not given.

    ``infos[i]`` holds ``reward_terms`` (dict of floats), ``newton_iterations``, and, where
    the sub-env ended in this step, ``terminal_observation`` and ``TimeLimit.truncated``
    (and ``error`` when it terminated). ``seed(s)`` seeds the next ``reset`` with
    ``s + i``; ``set_options(...)`` sets its reset options.
    """

    def __init__(self, num_envs: int, draws: RoadDraws | None = None,
                 episodes_per_drive: int = 1,
                 roads: Sequence[tuple[int, dict[str, Any]]] | None = None,
                 **env_kwargs: Any) -> None:
        if roads is not None and (draws is not None or len(roads) != num_envs):
            raise ValueError(f"roads must be {num_envs} (seed, options) pairs, without draws, "
                             f"got {len(roads)} roads and draws={draws!r}")
        self.roads = None if roads is None else [(int(s), dict(o)) for s, o in roads]
        self.draws = draws
        self.episodes_per_drive = check_episodes_per_drive(episodes_per_drive)
        self.venv = HalfCarVectorEnv(num_envs=num_envs, autoreset_mode=AutoresetMode.SAME_STEP,
                                     **{**REGISTERED_KWARGS, **env_kwargs})
        super().__init__(num_envs, self.venv.single_observation_space,
                         self.venv.single_action_space)
        self._actions: np.ndarray | None = None
        self._rngs = [draws_generator(i) for i in range(num_envs)]
        self._episodes = np.zeros(num_envs, dtype=np.int64)
        self._started = np.zeros(num_envs, dtype=np.bool_)
        self._next: list[dict[str, Any] | None] = [None] * num_envs

    def reset(self) -> np.ndarray:
        seeds = [s if s is None else int(s) for s in self._seeds]
        options = self._options[0] if self._options and self._options[0] else None
        if self.roads is not None:
            seeds = [s for s, _ in self.roads]
            self.venv.plan_drives(np.arange(self.num_envs), [o for _, o in self.roads])
        if self.draws is not None and options is None:
            # A seeded or first reset begins a drive of the sub-env's own draws.
            first = [i for i, s in enumerate(seeds) if s is not None or not self._started[i]]
            for i in first:
                if seeds[i] is not None:
                    self._rngs[i] = draws_generator(seeds[i])
            self.venv.plan_drives(first, [self.draws.draw(self._rngs[i]) for i in first])
        obs, _ = self.venv.reset(seed=None if all(s is None for s in seeds) else seeds,
                                 options=options)
        self._started[:] = True
        if self.draws is not None:
            self._count_episodes(np.ones(self.num_envs, dtype=np.bool_))
        self._reset_seeds()
        self._reset_options()
        return obs

    def _count_episodes(self, began: np.ndarray) -> None:
        """Book the episodes that sub-envs ``began`` (bool mask) just began: a new drive
        draws the one after it; the last episode of a drive is marked."""
        new = began & self.venv.drive_started
        for i in np.flatnonzero(new).tolist():
            self._next[i] = self.draws.draw(self._rngs[i])
        self._episodes[new] = 1
        self._episodes[began & ~new] += 1
        idx = np.flatnonzero(began)
        if idx.size:
            self.venv.plan_drives(idx, [self._next[i] for i in idx.tolist()],
                                  last_episode=(self._episodes[idx]
                                                >= self.episodes_per_drive).tolist())

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        obs, rewards, terminated, truncated, info = self.venv.step(self._actions)
        dones = terminated | truncated
        terms = info["reward_terms"]
        iters = info["newton_iterations"]
        infos: list[dict[str, Any]] = [
            {"reward_terms": {name: float(terms[name][i]) for name in REWARD_TERMS},
             "newton_iterations": int(iters[i])} for i in range(self.num_envs)]
        for i in np.flatnonzero(dones):
            infos[i]["terminal_observation"] = info["final_obs"][i]
            infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
            if terminated[i]:
                infos[i]["error"] = info["error"][i]
        if self.draws is not None and dones.any():
            self._count_episodes(dones)
        return obs, rewards.astype(np.float32), dones, infos

    def close(self) -> None:
        self.venv.close()

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """The attribute of the batch's environment (the same for every sub-env)."""
        return [getattr(self.venv, attr_name) for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        raise AttributeError(
            f"set_attr({attr_name!r}): the sub-envs of a batch share one configuration; "
            "build another HalfCarVecEnv")

    def env_method(self, method_name: str, *method_args: Any, indices: VecEnvIndices = None,
                   **method_kwargs: Any) -> list[Any]:
        method = getattr(self.venv, method_name)
        return [method(*method_args, **method_kwargs) for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class: type, indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]

    def _get_indices(self, indices: VecEnvIndices) -> Sequence[int]:
        if indices is None:
            return range(self.num_envs)
        if isinstance(indices, int):
            return [indices]
        return list(indices)


class VecRoadScaledReward(VecEnvWrapper):
    """:class:`agents.training.RoadScaledReward` for a :class:`HalfCarVecEnv` (anywhere
    below this wrapper): each sub-env's reward over the scale of its drive's road, read
    before the step (a drive that ends in the step is scaled by its own road)."""

    def __init__(self, venv: VecEnv) -> None:
        super().__init__(venv)
        if not isinstance(venv.unwrapped, HalfCarVecEnv):
            raise TypeError(f"VecRoadScaledReward needs a HalfCarVecEnv below it, got "
                            f"{type(venv.unwrapped).__name__}")

    def reset(self) -> np.ndarray:
        return self.venv.reset()

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        settings = self.venv.unwrapped.venv.drive_settings
        scale = np.array([road_reward_scale(st["road_class"], st["speed"]) for st in settings])
        obs, rewards, dones, infos = self.venv.step_wait()
        for info, r in zip(infos, rewards.tolist(), strict=True):
            info["reward_unscaled"] = r
        return obs, (rewards / scale).astype(np.float32), dones, infos


class VecMountVelocity(VecEnvWrapper):
    """:class:`agents.features.MountVelocityWrapper` for a VecEnv: the observations with
    the mount-velocity features appended; a sub-env's ``terminal_observation`` gets the
    features of its last step, and its filter restarts with the next episode."""

    def __init__(self, venv: VecEnv, control_dt: float) -> None:
        super().__init__(venv, observation_space=augmented_space(venv.observation_space))
        self._filter = MountVelocity(venv.num_envs, control_dt)

    def reset(self) -> np.ndarray:
        obs = self.venv.reset()
        self._filter.reset()
        return self._filter.advance(obs)

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        obs, rewards, dones, infos = self.venv.step_wait()
        for i in np.flatnonzero(dones):
            last = infos[i]["terminal_observation"][None, :]
            infos[i]["terminal_observation"] = self._filter.peek(last, [i])[0]
        self._filter.reset(dones)
        return self._filter.advance(obs), rewards, dones, infos


class VecDropValidityFlags(VecEnvWrapper):
    """:class:`agents.preview_flags.DropValidityFlagsWrapper` for a VecEnv over
    :class:`HalfCarVecEnv`: the observations (and ``terminal_observation``) without the
    preview's validity flags."""

    def __init__(self, venv: VecEnv) -> None:
        if not isinstance(venv.unwrapped, HalfCarVecEnv):
            raise TypeError(f"VecDropValidityFlags needs a HalfCarVecEnv below it, got "
                            f"{type(venv.unwrapped).__name__}")
        config = venv.unwrapped.venv.config
        self.flags = flag_filter(config.observation, config.preview_steps, config.actuation)
        super().__init__(venv, observation_space=self.flags.space(venv.observation_space))

    def reset(self) -> np.ndarray:
        return self.flags(self.venv.reset())

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        obs, rewards, dones, infos = self.venv.step_wait()
        for i in np.flatnonzero(dones):
            infos[i]["terminal_observation"] = self.flags(infos[i]["terminal_observation"])
        return self.flags(obs), rewards, dones, infos
