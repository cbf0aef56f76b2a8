"""Where the time of whole episodes goes in one native vector env, measured in one process.

Run with ``python benchmarks/episode_profile.py [--observation blind] [--n-envs 1024]
[--episodes 5]``: one ``gym.make_vec`` of the registered id with
``vectorization_mode="vector_entry_point"`` driven briefly and closed (the kernels
compiled), then a new one timed from its ``reset(seed=0)`` (a new drive: its road and the
10 s warm-up) through ``--episodes`` episodes of zero actions with their autoresets, the
window of the whole-episode rows of ``benchmarks/speed.py``. Prints the wall time of the
reset and of the steps, and within the steps the time of the road refills (the next
``ROAD_CHUNK_SECONDS`` of every car's road, generated as the cars drive), of the
measurement-noise refills (each car's next ``NOISE_BLOCK`` steps of normals, from its own
generator) and of the road estimator, each timed around its call on the stepping thread
(their own threads run inside it).
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

import road_env  # noqa: F401  (registers road_env/HalfCar-v0)


class _Timed:
    """Wall time and count of calls of one function."""

    def __init__(self, fn: Callable[..., Any]) -> None:
        self.fn = fn
        self.seconds = 0.0
        self.calls = 0

    def __call__(self, *args: Any) -> Any:
        t0 = time.perf_counter()
        try:
            return self.fn(*args)
        finally:
            self.seconds += time.perf_counter() - t0
            self.calls += 1


def main() -> None:
    ap = argparse.ArgumentParser(prog="python benchmarks/episode_profile.py",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("--observation", default="blind")
    ap.add_argument("--n-envs", type=int, default=1024)
    ap.add_argument("--episodes", type=int, default=5)
    args = ap.parse_args()
    for name in ("n_envs", "episodes"):
        if getattr(args, name) < 1:
            ap.error(f"--{name.replace('_', '-')} must be >= 1, got {getattr(args, name)}")
    action = np.zeros((args.n_envs, 2))

    def make() -> Any:
        return gym.make_vec("road_env/HalfCar-v0", num_envs=args.n_envs,
                            vectorization_mode="vector_entry_point",
                            observation=args.observation)

    env = make()
    env.reset(seed=1)
    for _ in range(200):
        env.step(action)
    env.close()
    env = make()
    core = env.unwrapped.core
    road = core._refill = _Timed(core._refill)
    noise_rows = core._refill_noise_rows
    noise = _Timed(core._threaded_rows)
    threaded = core._threaded_rows

    def timed_threaded_rows(fn: Callable[[np.ndarray], None], members: np.ndarray) -> None:
        if fn == noise_rows:  # the same bound method: the noise refill
            noise(fn, members)
        else:
            threaded(fn, members)

    core._threaded_rows = timed_threaded_rows
    estimator = None
    if core.estimator is not None:
        estimator = core._estimate = _Timed(core._estimate)
    t0 = time.perf_counter()
    env.reset(seed=0)
    reset = time.perf_counter() - t0
    for timed in (road, noise, *(() if estimator is None else (estimator,))):
        timed.seconds, timed.calls = 0.0, 0  # the steps' share: the reset's refills are its own
    n_steps = args.episodes * core.n_steps
    t0 = time.perf_counter()
    for _ in range(n_steps):
        env.step(action)
    steps = time.perf_counter() - t0
    env.close()
    total = reset + steps
    print(f"{args.observation}, N = {args.n_envs}, {args.episodes} episodes of {core.n_steps} "
          f"steps: {args.n_envs * n_steps / total:,.0f} env-steps/s over the window")
    print(f"  reset(seed=0), new drive:  {reset:7.3f} s  ({100 * reset / total:4.1f} %)")
    print(f"  {n_steps} steps:            {steps:7.3f} s  ({100 * steps / total:4.1f} %), "
          f"{1e3 * steps / n_steps:.3f} ms per step")
    parts = [("road refills", road), ("noise refills", noise)]
    if estimator is not None:
        parts.append(("road estimator", estimator))
    rest = steps
    for name, timed in parts:
        rest -= timed.seconds
        print(f"    {name:15s} {timed.seconds:7.3f} s  ({100 * timed.seconds / total:4.1f} %) "
              f"in {timed.calls} calls")
    print(f"    {'the rest':15s} {rest:7.3f} s  ({100 * rest / total:4.1f} %): physics, "
          "observation, rewards, autoresets")


if __name__ == "__main__":
    main()
