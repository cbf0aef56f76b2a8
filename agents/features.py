"""A policy-side feature filter: body velocities at the mounts from the car's accelerometers.

A controller that damps the body needs its absolute vertical velocity, which no sensor
measures: the skyhook family integrates the mount accelerometers (``_VelocityFilter`` of
:mod:`agents.baselines`), LQG runs a Kalman filter. A memoryless policy of the blind
observation cannot integrate, so a learned agent gets the same leaky integral as two more
inputs:

    v_k = lam v_{k-1} + dt a_k,   lam = exp(-dt / TAU)

with ``a_k`` the measured mount accelerations (observation entries 4-5, noise included),
``dt`` the control step and ``TAU`` = 1.6 s (corner 0.1 Hz: 6 degrees of phase error at the
0.9 Hz body resonance, no drift). The features are ``v_k / RATE_SCALE`` (the deflection
rates' scale). The filter restarts from rest at every episode start, in training and in
evaluation alike.

:class:`MountVelocity` is the batch filter; :class:`MountVelocityWrapper` (a single env,
the form rl-zoo3's ``env_wrapper`` takes) and :class:`agents.vec_env.VecMountVelocity` (a
VecEnv) wrap environments with it, and :class:`agents.training.TrainedAgent` runs it
before its policy.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from road_env.observation import BODY_ACC_SCALE, OBS_BOUND, RATE_SCALE
from road_env.simulation import SENSOR_CHANNELS

__all__ = ["TAU", "MountVelocity", "MountVelocityWrapper", "augmented_space"]

TAU = 1.6
"""[s] Time constant of the leaky integrator."""
_ACC = slice(SENSOR_CHANNELS.index("body_acceleration_front"),
             SENSOR_CHANNELS.index("body_acceleration_rear") + 1)


def augmented_space(space: spaces.Box) -> spaces.Box:
    """``space`` with the two feature entries appended."""
    n = space.shape[0] + 2
    return spaces.Box(-OBS_BOUND, OBS_BOUND, (n,), np.float32)


class MountVelocity:
    """The leaky integral of the mount accelerations for a batch of ``n`` cars.

    Parameters
    ----------
    n : int
        Batch size.
    control_dt : float
        Control step (s).
    """

    def __init__(self, n: int, control_dt: float) -> None:
        self.dt = float(control_dt)
        self.lam = math.exp(-self.dt / TAU)
        self.v = np.zeros((n, 2))

    def reset(self, rows: np.ndarray | None = None) -> None:
        """Restart the members ``rows`` (bool mask or indices; all when None) from rest."""
        if rows is None:
            self.v[:] = 0.0
        else:
            self.v[rows] = 0.0

    def advance(self, obs: np.ndarray, rows: Any = slice(None)) -> np.ndarray:
        """One control step of members ``rows`` on their observations ``obs`` (k, n_obs);
        returns those observations with the features appended (float32)."""
        self.v[rows] = self._next(obs, rows)
        return self.append(obs, self.v[rows])

    def peek(self, obs: np.ndarray, rows: Any) -> np.ndarray:
        """What :meth:`advance` would return, without changing the state."""
        return self.append(obs, self._next(obs, rows))

    def _next(self, obs: np.ndarray, rows: Any) -> np.ndarray:
        acc = np.asarray(obs, dtype=np.float64)[:, _ACC] * BODY_ACC_SCALE
        return self.lam * self.v[rows] + self.dt * acc

    @staticmethod
    def append(obs: np.ndarray, v: np.ndarray) -> np.ndarray:
        feats = np.clip(v / RATE_SCALE, -OBS_BOUND, OBS_BOUND)
        return np.concatenate([np.asarray(obs, dtype=np.float32),
                               feats.astype(np.float32)], axis=1)


class MountVelocityWrapper(gym.Wrapper):
    """A single env's observation with the :class:`MountVelocity` features appended."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.observation_space = augmented_space(env.observation_space)
        self._filter = MountVelocity(1, env.unwrapped.config.control_dt)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        obs, info = self.env.reset(seed=seed, options=options)
        self._filter.reset()
        return self._filter.advance(obs[None, :])[0], info

    def step(self, action: Any):
        obs, reward, terminated, truncated, info = self.env.step(action)
        return self._filter.advance(obs[None, :])[0], reward, terminated, truncated, info
