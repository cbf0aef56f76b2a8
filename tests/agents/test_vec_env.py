"""The SB3 VecEnv over the native batch equals SB3's DummyVecEnv of single envs."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor

import road_env  # noqa: F401  (registers the id)
from agents.training import RoadDraws, make_env
from agents.vec_env import HalfCarVecEnv
from tests.agents.vec_compare import step_both


@pytest.mark.parametrize("kwargs", [
    {"observation": "oracle", "road_class": "C", "episode_seconds": 0.3},
    # terminations (new drives) among truncations (continued drives)
    {"observation": "blind", "road_class": "E", "episode_seconds": 0.5, "bump_stop": 0.03,
     "warmup_seconds": 0.0},
])
def test_batched_vec_env_equals_dummy_vec_env_step_for_step(kwargs):
    n, steps = 4, 120
    batched = HalfCarVecEnv(n, **kwargs)
    dummy = DummyVecEnv([lambda: gym.make("road_env/HalfCar-v0", **kwargs) for _ in range(n)])
    batched.seed(5)
    dummy.seed(5)
    np.testing.assert_array_equal(batched.reset(), dummy.reset())
    actions = np.random.default_rng(1).uniform(-1, 1, (steps, n, 2)).astype(np.float32)
    ends = {"terminal": 0, "truncated": 0}
    for t in range(steps):
        dd, ib, id_ = step_both(batched, dummy, actions[t], t)
        for i in np.flatnonzero(dd):
            assert ib[i]["TimeLimit.truncated"] == id_[i]["TimeLimit.truncated"]
            ends["truncated" if id_[i]["TimeLimit.truncated"] else "terminal"] += 1
        for i in range(n):
            assert ib[i]["reward_terms"] == pytest.approx(id_[i]["reward_terms"], abs=0)
    assert ends["terminal" if "bump_stop" in kwargs else "truncated"] >= n
    batched.close()


def test_vec_monitor_records_the_batched_episodes():
    venv = VecMonitor(HalfCarVecEnv(3, observation="blind", episode_seconds=0.2,
                                    warmup_seconds=0.0))
    venv.seed(0)
    venv.reset()
    episodes = []
    for _ in range(45):
        _, _, dones, infos = venv.step(np.zeros((3, 2), np.float32))
        episodes += [info["episode"] for info, d in zip(infos, dones, strict=True) if d]
    assert len(episodes) == 6 and all(e["l"] == 20 for e in episodes)
    venv.close()


@pytest.mark.parametrize("kwargs", [
    {"observation": "blind", "episode_seconds": 0.2, "warmup_seconds": 0.1},
    # terminations end drives early
    {"observation": "oracle", "episode_seconds": 0.3, "bump_stop": 0.03,
     "warmup_seconds": 0.0},
])
def test_drawn_drives_equal_random_road_wrappers_step_for_step(kwargs):
    """Each sub-env draws its own drives (class, speed, event), several episodes long,
    as RandomRoadWrapper around a single env seeded seed + i does."""
    draws = RoadDraws(("A", "C", "E"), "uniform", (10.0, 30.0), ("none", "none", "bump"))
    n, steps, per_drive = 4, 150, 3
    batched = HalfCarVecEnv(n, draws=draws, episodes_per_drive=per_drive, **kwargs)
    dummy = DummyVecEnv([make_env(kwargs, draws=draws, episodes_per_drive=per_drive,
                                  seed=7 + i, monitor=False) for i in range(n)])
    batched.seed(7)
    dummy.seed(7)
    np.testing.assert_array_equal(batched.reset(), dummy.reset())
    actions = np.random.default_rng(2).uniform(-1, 1, (steps, n, 2)).astype(np.float32)
    speeds = set()
    for t in range(steps):
        step_both(batched, dummy, actions[t], t)
        speeds.update(np.round(batched.venv.core.speed, 6).tolist())
    # the sub-envs drove several drawn drives each, some continued, some new
    assert len(speeds) > 2 * n
    batched.close()


def test_a_drive_lasts_episodes_per_drive_episodes():
    draws = RoadDraws(("A", "B"), "uniform", (10.0, 30.0), ("none",))
    venv = HalfCarVecEnv(2, draws=draws, episodes_per_drive=3, observation="blind",
                         episode_seconds=0.1, warmup_seconds=0.0)
    venv.seed(3)
    venv.reset()
    speeds = []
    for _ in range(10 * 9):
        venv.step(np.zeros((2, 2), np.float32))
        speeds.append(venv.venv.core.speed.copy())
    speeds = np.array(speeds)
    # 9 episodes of 10 steps: new drives begin with episodes 4, 7 and 10 (steps 30, 60, 90)
    for i in range(2):
        assert (np.flatnonzero(np.diff(speeds[:, i]) != 0) + 1).tolist() == [29, 59, 89]
    with pytest.raises(ValueError, match="episodes_per_drive"):
        HalfCarVecEnv(2, draws=draws, episodes_per_drive=0, observation="blind")
    venv.close()
