"""Time per step of one native vector env, for comparing versions of the code side by side.

Run with ``python benchmarks/step_time.py [--observation estimated] [--n-envs 1024]
[--steps 300] [--repeats 6]``: one ``gym.make_vec`` of the registered id with
``vectorization_mode="vector_entry_point"``, ``reset(seed=1)``, ``--steps`` steps of zero
actions to settle, then ``--repeats`` timings of ``--steps`` steps each; prints the
minimum and the median in ms per step. Run each version of the code in its own process
(e.g. from ``git worktree`` checkouts, with ``PYTHONPATH`` set to the checkout), the
versions alternated, so that a shared machine's phases reach all of them alike.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import road_env  # noqa: F401  (registers road_env/HalfCar-v0)


def main() -> None:
    ap = argparse.ArgumentParser(prog="python benchmarks/step_time.py",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("--observation", default="estimated")
    ap.add_argument("--n-envs", type=int, default=1024)
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--repeats", type=int, default=6)
    args = ap.parse_args()
    for name in ("n_envs", "steps", "repeats"):
        if getattr(args, name) < 1:
            ap.error(f"--{name.replace('_', '-')} must be >= 1, got {getattr(args, name)}")
    env = gym.make_vec("road_env/HalfCar-v0", num_envs=args.n_envs,
                       vectorization_mode="vector_entry_point", observation=args.observation)
    env.reset(seed=1)
    action = np.zeros((args.n_envs, 2))
    for _ in range(args.steps):
        env.step(action)
    times = []
    for _ in range(args.repeats):
        start = time.perf_counter()
        for _ in range(args.steps):
            env.step(action)
        times.append((time.perf_counter() - start) / args.steps * 1e3)
    env.close()
    print(f"{args.observation}, N = {args.n_envs}: ms per step min {min(times):.3f} "
          f"median {float(np.median(times)):.3f}")


if __name__ == "__main__":
    main()
