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
meets on every flat stretch of road. :func:`kept_indices` finds what stays in the
environment's own layout; :class:`DropValidityFlagsWrapper` (a single env, the form
rl-zoo3's ``env_wrapper`` takes) and :class:`agents.vec_env.VecDropValidityFlags` (a VecEnv)
remove the flags, and :class:`agents.training.TrainedAgent` removes them before its policy.
The blind observation has no flags: there the filter changes nothing.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from road_env.config import resolve_observation
from road_env.observation import observation_layout

__all__ = ["FLAG_PREFIX", "kept_indices", "without_flags", "flagless_space",
           "DropValidityFlagsWrapper"]

FLAG_PREFIX = "rear_preview_valid_"
"""Name prefix of the validity flags in the observation layout."""


def kept_indices(observation: str, preview_steps: int = 10,
                 actuation: str = "active") -> np.ndarray:
    """Indices of the observation entries that are not validity flags, in order."""
    mode = resolve_observation(observation)[0]
    names = [name for name, _, _ in observation_layout(mode, preview_steps, actuation)]
    return np.array([i for i, name in enumerate(names) if not name.startswith(FLAG_PREFIX)],
                    dtype=np.intp)


def without_flags(obs: np.ndarray, kept: np.ndarray) -> np.ndarray:
    """``obs`` (..., n_obs) with only the entries ``kept`` (float32)."""
    obs = np.asarray(obs)
    if obs.shape[-1] <= int(kept[-1]):
        raise ValueError(f"observation of length {obs.shape[-1]} does not hold the layout's "
                         f"{int(kept[-1]) + 1} entries")
    return obs[..., kept].astype(np.float32)


def flagless_space(space: spaces.Box, kept: np.ndarray) -> spaces.Box:
    """The observation space of :func:`without_flags`."""
    if space.shape != (space.shape[0],) or space.shape[0] <= int(kept[-1]):
        raise ValueError(f"observation space of shape {space.shape} does not hold the "
                         f"layout's {int(kept[-1]) + 1} entries")
    return spaces.Box(space.low[kept], space.high[kept], dtype=np.float32)


def _layout_of(config: Any) -> np.ndarray:
    return kept_indices(config.observation, config.preview_steps, config.actuation)


class DropValidityFlagsWrapper(gym.ObservationWrapper):
    """A single env's observation without the preview's validity flags."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.kept = _layout_of(env.unwrapped.config)
        if env.observation_space.shape != (env.unwrapped.config.obs_dim,):
            raise ValueError(
                f"DropValidityFlagsWrapper must wrap the environment's own observation "
                f"(length {env.unwrapped.config.obs_dim}), got shape "
                f"{env.observation_space.shape}: put it before wrappers that add entries")
        self.observation_space = flagless_space(env.observation_space, self.kept)

    def observation(self, observation: np.ndarray) -> np.ndarray:
        return without_flags(observation, self.kept)
