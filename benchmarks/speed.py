"""Speed benchmark: what a user training on road_env experiences, against Gymnasium's own
environments measured in the same process over the same kind of window.

Run with ``make bench`` (or ``python benchmarks/speed.py``). Every env is built with
``gym.make`` / ``gym.make_vec(..., vectorization_mode="vector_entry_point")`` with the
registered defaults unless a row says otherwise (10 ms control step, 10 Newmark substeps,
10 s episodes, the 10 s warm-up drive of a new drive) and driven with zero actions:

* **whole episodes**: the time from ``reset(seed=0)`` (the first drive's warm-up included)
  through ``episodes`` episodes of every sub-env with their autoresets, over the env-steps
  taken; Pendulum-v1 (single) and CartPole-v1's native vector env (vector) over the same
  number of env-steps from their ``reset(seed=0)``, their own resets included;
* **steady state**: the same envs stepping after their first reset, beside;
* **reset of 1024 cars**: one ``reset(seed=...)`` of the vector env at N = 1024 (a new drive:
  road generation and the 10 s warm-up drive), over the time of 1000 ordinary steps of the
  same batch;
* ``road_env.simulate`` simulated seconds per wall-clock second (60 s of class-C road, 1 ms);
* the first ``gym.make`` + ``reset`` + ``step`` in a new process, with numba's compiled
  cache empty and after a first run.

Each figure is the best of ``--repeats`` runs. Within each repeat, the reference and every
mode of one kind (the single env; the vector env at one N) run in turn, one after the
other, so that a machine whose speed drifts hurts each of them, and each ratio, alike.
Rows ``blind`` use ``observation="blind"``; ``estimated`` the registered default (the road
preview of the default estimator); ``semi-active`` and ``randomised`` the blind
observation with ``actuation="semi_active"`` and with ``params_distribution="default"``.
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import tempfile
import time

import gymnasium as gym
import numpy as np

import road_env

ENV_ID = "road_env/HalfCar-v0"
MODES = {"blind": {"observation": "blind"}, "estimated": {},
         "semi-active": {"observation": "blind", "actuation": "semi_active"},
         "randomised": {"observation": "blind", "params_distribution": "default"}}


def _single(env_id: str, n_steps: int, action: np.ndarray, **kwargs) -> tuple[float, float]:
    """(whole-episode rate, steady rate) of a single env, steps/s."""
    env = gym.make(env_id, **kwargs)
    t0 = time.perf_counter()
    env.reset(seed=0)
    for _ in range(n_steps):
        _, _, te, tr, _ = env.step(action)
        if te or tr:
            env.reset()
    whole = n_steps / (time.perf_counter() - t0)
    t0 = time.perf_counter()
    for _ in range(n_steps):
        _, _, te, tr, _ = env.step(action)
        if te or tr:
            env.reset()
    steady = n_steps / (time.perf_counter() - t0)
    env.close()
    return whole, steady


def _vector(env_id: str, n_envs: int, n_steps: int, action: np.ndarray,
            **kwargs) -> tuple[float, float]:
    """(whole-episode rate, steady rate) of a native vector env, env-steps/s."""
    env = gym.make_vec(env_id, num_envs=n_envs, vectorization_mode="vector_entry_point",
                       **kwargs)
    t0 = time.perf_counter()
    env.reset(seed=0)
    for _ in range(n_steps):
        env.step(action)
    whole = n_envs * n_steps / (time.perf_counter() - t0)
    t0 = time.perf_counter()
    for _ in range(n_steps):
        env.step(action)
    steady = n_envs * n_steps / (time.perf_counter() - t0)
    env.close()
    return whole, steady


def _reset_ratio(n_envs: int, **kwargs) -> tuple[float, float]:
    """(seconds of one new-drive reset of n_envs cars, seconds of 1000 steps)."""
    env = gym.make_vec(ENV_ID, num_envs=n_envs, vectorization_mode="vector_entry_point",
                       **kwargs)
    action = np.zeros((n_envs, 2), np.float32)
    env.reset(seed=0)
    env.step(action)
    t0 = time.perf_counter()
    env.reset(seed=1)
    reset = time.perf_counter() - t0
    t0 = time.perf_counter()
    for _ in range(1000):
        env.step(action)
    steps = time.perf_counter() - t0
    env.close()
    return reset, steps


def _simulate_rate() -> float:
    dt, duration = 1e-3, 60.0
    front = road_env.iso8608_profile("C", 20.0, duration, dt, seed=0)
    rear = road_env.rear_wheel_profile(front, 20.0, dt, road_env.VehicleParams().wheelbase)
    road_env.simulate(front[:100], rear[:100], dt)
    t0 = time.perf_counter()
    road_env.simulate(front, rear, dt)
    return duration / (time.perf_counter() - t0)


_FIRST = ("import time; t0 = time.perf_counter(); import gymnasium as gym, road_env; "
          "env = gym.make('road_env/HalfCar-v0'); env.reset(seed=0); "
          "env.step(env.action_space.sample()); print(time.perf_counter() - t0)")


def _first_contact() -> tuple[float, float]:
    """Seconds of import + make + reset + step in a new process: numba cache empty, then
    after that first run (the registered default observation)."""
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        cold = float(subprocess.run([sys.executable, "-c", _FIRST], env=env, check=True,
                                    capture_output=True, text=True).stdout.split()[-1])
        warm = float(subprocess.run([sys.executable, "-c", _FIRST], env=env, check=True,
                                    capture_output=True, text=True).stdout.split()[-1])
    return cold, warm


def _best(runs: list[tuple[float, ...]]) -> tuple[float, ...]:
    return tuple(max(r[i] for r in runs) for i in range(len(runs[0])))


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3, help="timed runs per figure")
    parser.add_argument("--episodes", type=int, default=5,
                        help="episodes per whole-episode window (N = 1024; N <= 64: 2x)")
    parser.add_argument("--skip-first-contact", action="store_true",
                        help="skip the two new-process runs (about a minute)")
    args = parser.parse_args(argv)
    if args.repeats < 1 or args.episodes < 3:
        parser.error("--repeats must be >= 1 and --episodes >= 3")

    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"Python {platform.python_version()}, numpy {np.__version__}, "
          f"gymnasium {gym.__version__}; command: python benchmarks/speed.py "
          f"{' '.join(argv if argv is not None else sys.argv[1:])}")
    print(f"{'measure':38s} {'whole ep. /s':>13s} {'ref /s':>12s} {'ratio':>7s}  "
          f"{'steady /s':>12s} {'ref /s':>12s} {'ratio':>7s}")
    rates: dict[str, float] = {}  # whole-episode rates by row

    def row(name: str, ours: tuple[float, float], ref: tuple[float, float]) -> None:
        print(f"{name:38s} {ours[0]:13,.0f} {ref[0]:12,.0f} {ours[0] / ref[0]:7.3f}  "
              f"{ours[1]:12,.0f} {ref[1]:12,.0f} {ours[1] / ref[1]:7.3f}")

    kinds = [("single env", "Pendulum-v1", None)] + [
        (f"vector N={n}", "CartPole-v1", n) for n in (1, 64, 1024)]
    for kind, ref_id, n in kinds:
        steps = (args.episodes if n == 1024 else 2 * args.episodes) * 1000
        runs: dict[str, list[tuple[float, float]]] = {name: [] for name in ["ref", *MODES]}
        for _ in range(args.repeats):  # the reference and every mode in turn
            if n is None:
                runs["ref"].append(_single(ref_id, steps, np.zeros(1, np.float32)))
                for mode, kwargs in MODES.items():
                    runs[mode].append(_single(ENV_ID, steps, np.zeros(2, np.float32),
                                              **kwargs))
            else:
                runs["ref"].append(_vector(ref_id, n, steps, np.zeros(n, np.int64)))
                for mode, kwargs in MODES.items():
                    runs[mode].append(_vector(ENV_ID, n, steps, np.zeros((n, 2), np.float32),
                                              **kwargs))
        ref = _best(runs["ref"])
        for mode in MODES:
            best = _best(runs[mode])
            rates[f"{kind} {mode}"] = best[0]
            row(f"{kind}, {mode} / {ref_id}", best, ref)
    print()
    for kind in ("single env", "vector N=1", "vector N=64", "vector N=1024"):
        for mode in ("estimated", "semi-active", "randomised"):
            ratio = rates[f"{kind} {mode}"] / rates[f"{kind} blind"]
            print(f"{mode} / blind, {kind:13s} whole episodes: {ratio:6.3f}")
    for mode in ("blind", "estimated"):
        kwargs = MODES[mode]
        runs = [_reset_ratio(1024, **kwargs) for _ in range(args.repeats)]
        reset = min(r[0] for r in runs)
        stepping = min(r[1] for r in runs)
        print(f"reset of 1024 cars ({mode}, new drive, 10 s warm-up): {reset:6.2f} s = "
              f"{reset / stepping:5.2f} x the time of 1000 steps ({stepping:5.2f} s)")
    sim = max(_simulate_rate() for _ in range(args.repeats))
    print(f"simulate: {sim:,.0f} simulated s per wall s")
    if not args.skip_first_contact:
        cold, warm = _first_contact()
        print(f"first make + reset + step in a new process: {cold:5.1f} s with numba's cache "
              f"empty, {warm:4.1f} s after that")


if __name__ == "__main__":
    main()
