"""A policy-side observation filter: the road preview without its validity flags.

The preview modes' observation holds, after the ``preview_steps`` rear-preview entries, one
validity flag per entry (:func:`road_env.observation.observation_layout`,
``rear_preview_valid_i``): 1 where the entry holds a preview, 0 where it does not (the
estimator is not ready yet, or the entry lies beyond the front history), and an entry
whose flag is 0 is itself 0. After the registered id's warm-up drive the estimator is ready
at every episode start, so in training the flags of the near entries are 1 on almost every
step: an observation normalisation (SB3's ``VecNormalize``) learns a variance of the order
of 1e-3 for them and maps a 0, the preview of an estimator that is not ready (a drive from
rest), to its clip of -10 standard deviations, an input the policy never met.

Without the flags a policy reads an entry that holds no preview as a zero preview, which it
meets on every flat stretch of road. :func:`flag_filter` finds what stays in the
environment's own layout; :class:`DropValidityFlagsWrapper` (a single env, the form
rl-zoo3's ``env_wrapper`` takes) and :class:`agents.vec_env.VecDropValidityFlags` (a VecEnv)
remove the flags, and :class:`agents.training.TrainedAgent` removes them before its policy.
The blind observation has no flags: there the filter changes nothing.
"""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from road_env.config import resolve_observation
from road_env.observation import observation_layout

__all__ = ["FLAG_PREFIX", "FlagFilter", "flag_filter", "DropValidityFlagsWrapper"]

FLAG_PREFIX = "rear_preview_valid_"
"""Name prefix of the validity flags in the observation layout."""


@dataclass(frozen=True, eq=False)
class FlagFilter:
    """The entries ``kept`` (indices, in order) of an observation of length ``n_obs``."""

    kept: np.ndarray
    n_obs: int

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """``obs`` (..., n_obs) without the flags (float32); ValueError for another length."""
        obs = np.asarray(obs)
        if obs.shape[-1:] != (self.n_obs,):
            raise ValueError(f"observation of shape {obs.shape}: the flags filter takes the "
                             f"environment's own observation, of length {self.n_obs}")
        return obs[..., self.kept].astype(np.float32, copy=False)

    def space(self, space: spaces.Box) -> spaces.Box:
        """The observation space of the filtered observation."""
        if space.shape != (self.n_obs,):
            raise ValueError(f"observation space of shape {space.shape}: the flags filter "
                             f"takes the environment's own observation, of length "
                             f"{self.n_obs}; put it before wrappers that add entries")
        return spaces.Box(space.low[self.kept], space.high[self.kept], dtype=np.float32)

    @property
    def dropped(self) -> np.ndarray:
        """Indices of the validity flags, in order."""
        return np.setdiff1d(np.arange(self.n_obs), self.kept)


def flag_filter(observation: str, preview_steps: int = 10,
                actuation: str = "active") -> FlagFilter:
    """The filter of the observation mode's layout: every entry that is not a validity flag."""
    mode = resolve_observation(observation)[0]
    names = [name for name, _, _ in observation_layout(mode, preview_steps, actuation)]
    kept = np.array([i for i, name in enumerate(names) if not name.startswith(FLAG_PREFIX)],
                    dtype=np.intp)
    return FlagFilter(kept, len(names))


class DropValidityFlagsWrapper(gym.ObservationWrapper):
    """A single env's observation without the preview's validity flags."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        config = env.unwrapped.config
        self.flags = flag_filter(config.observation, config.preview_steps, config.actuation)
        self.observation_space = self.flags.space(env.observation_space)

    def observation(self, observation: np.ndarray) -> np.ndarray:
        return self.flags(observation)
