"""Step a batched VecEnv and SB3's DummyVecEnv of single envs side by side."""

from __future__ import annotations

from typing import Any

import numpy as np


def step_both(batched: Any, dummy: Any, action: np.ndarray, t: int) -> tuple[Any, Any, Any]:
    """One step of both vector envs: observations, rewards, dones and terminal observations
    equal; returns the dones and both infos."""
    ob, rb, db, ib = batched.step(action)
    od, rd, dd, id_ = dummy.step(action)
    np.testing.assert_array_equal(ob, od, err_msg=f"step {t}")
    np.testing.assert_array_equal(rb, rd)
    np.testing.assert_array_equal(db, dd)
    for i in np.flatnonzero(dd):
        np.testing.assert_array_equal(ib[i]["terminal_observation"],
                                      id_[i]["terminal_observation"])
    return dd, ib, id_


def drive_both(batched: Any, dummy: Any, seed: int, steps: int, action_seed: int) -> int:
    """Seed and reset both (equal first observations), then ``steps`` steps of the same
    random actions; returns the number of episode ends."""
    batched.seed(seed)
    dummy.seed(seed)
    np.testing.assert_array_equal(batched.reset(), dummy.reset())
    n = batched.num_envs
    actions = np.random.default_rng(action_seed).uniform(-1, 1, (steps, n, 2))
    ends = 0
    for t in range(steps):
        dd, _, _ = step_both(batched, dummy, actions[t].astype(np.float32), t)
        ends += int(dd.sum())
    return ends
