"""The agents' mount-velocity feature filter: against scipy, and batched = single envs."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from scipy.signal import lfilter
from stable_baselines3.common.vec_env import DummyVecEnv

import road_env  # noqa: F401  (registers the id)
from agents.features import TAU, MountVelocity, MountVelocityWrapper
from agents.vec_env import HalfCarVecEnv, VecMountVelocity
from road_env.observation import BODY_ACC_SCALE, RATE_SCALE
from tests.agents.vec_compare import drive_both


def test_features_are_the_leaky_integral_of_the_mount_accelerations():
    rng = np.random.default_rng(0)
    obs = rng.normal(size=(300, 3, 12)).astype(np.float32)
    f = MountVelocity(3, 0.01)
    out = np.array([f.advance(o) for o in obs])
    acc = obs[:, :, 4:6].astype(np.float64) * BODY_ACC_SCALE
    ref = lfilter([0.01], [1.0, -np.exp(-0.01 / TAU)], acc, axis=0) / RATE_SCALE
    np.testing.assert_allclose(out[:, :, 12:], ref, rtol=1e-5, atol=1e-6)
    np.testing.assert_array_equal(out[:, :, :12], obs)


def test_batched_features_equal_single_env_wrappers_across_episode_ends():
    kw = {"observation": "blind", "episode_seconds": 0.2, "warmup_seconds": 0.0,
          "road_class": "D"}
    n = 3
    batched = VecMountVelocity(HalfCarVecEnv(n, **kw), 0.01)
    dummy = DummyVecEnv([lambda: MountVelocityWrapper(gym.make("road_env/HalfCar-v0", **kw))
                         for _ in range(n)])
    assert batched.observation_space.shape == (14,)
    assert drive_both(batched, dummy, seed=11, steps=60, action_seed=3) >= 2 * n
    batched.close()
