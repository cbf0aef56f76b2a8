"""Cost of a road estimator (default ``wheel_eom_delay``), measured in one process.

Run with ``python benchmarks/estimator_speed.py [--estimator NAME] [--fit-shelf HZ,GAIN]
[--baseline NAME] [--batch N]``. Prints, for the estimator (with ``--fit-shelf``: with that
``fit_shelf``, an option of ``wheel_eom_delay``) and, when it is another one, the baseline
(``wheel_eom_delay``):

* estimator-only time per ``update`` call (n_envs = 1, one member per call as the single
  env does, amortised over a 60 s episode of recorded noisy samples, so the periodic
  refits are included), and per member for a batch of ``--batch`` (1024) updated together
  (amortised over the first 20 s, which include the warm-up's solves and delay moves);
* the single env's steps/s with ``observation="estimated"`` (this estimator) and with
  ``"blind"`` (same road, noise and zero actions), and their ratio (target >= 0.5);

then the estimator's costs as multiples of the baseline's. Each figure is the best of
``--repeats`` timed runs; the runs alternate between the estimators and the env modes, so
that a shared machine's load reaches all of them alike.
"""

from __future__ import annotations

import argparse
import functools
import time
from collections.abc import Callable
from typing import Any

import numpy as np

import road_env
from road_env.estimator import resolve_estimator
from road_env.half_car_env import HalfCarEnv
from road_env.observation import N_SENSORS

DT = 0.01


def _record(seconds: float) -> tuple[np.ndarray, np.ndarray]:
    """Noisy sensors and forces of a random-policy class-C episode at 25 m/s."""
    env = HalfCarEnv(observation="blind", road_class="C", speed=25.0,
                     episode_seconds=seconds, sensor_noise=1.0)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    n = round(seconds / DT) + 1
    sens = np.empty((n, N_SENSORS))
    force = np.empty((n, 2))
    sens[0], force[0] = env.core.sensors[0], env.core.actuator_force[0]
    for k in range(1, n):
        env.step(rng.uniform(-1, 1, 2).astype(np.float32))
        sens[k], force[k] = env.core.sensors[0], env.core.actuator_force[0]
    return sens, force


def estimator_us(factory: Callable[..., Any], sens: np.ndarray, force: np.ndarray,
                 n_envs: int, repeats: int) -> float:
    """Best amortised microseconds per member and update over the recorded samples."""
    params = road_env.VehicleParams()
    idx = np.arange(n_envs)
    s_row = np.empty((n_envs, 9))
    f_row = np.empty((n_envs, 2))
    best = np.inf
    for _ in range(repeats):
        est = factory(n_envs=n_envs, sim_dt=1e-3, control_dt=DT, params=params,
                      preview_steps=10)
        est.reset(idx)
        speed = np.full(n_envs, 25.0 * 0.97)  # a 3 % odometry bias
        t0 = time.perf_counter()
        for s, f in zip(sens, force, strict=True):
            s_row[:] = s
            f_row[:] = f
            est.update(idx, s_row, f_row, speed)
        best = min(best, time.perf_counter() - t0)
    return best / (len(sens) * n_envs) * 1e6


def env_rate(observation: str, steps: int, factory: Callable[..., Any]) -> float:
    kw = {"estimator": factory} if observation == "estimated" else {}
    env = HalfCarEnv(observation=observation, road_class="C", speed=25.0,
                     episode_seconds=steps * DT, sensor_noise=1.0, **kw)
    env.reset(seed=0)
    action = np.zeros(2, dtype=np.float32)
    t0 = time.perf_counter()
    for _ in range(steps):
        env.step(action)
    return steps / (time.perf_counter() - t0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--steps", type=int, default=3000, help="env steps per timed run")
    parser.add_argument("--estimator", default="wheel_eom_delay", help="registered name")
    parser.add_argument("--fit-shelf", default=None, metavar="HZ,GAIN",
                        help="measure the estimator with fit_shelf=(HZ, GAIN)")
    parser.add_argument("--baseline", default="wheel_eom_delay",
                        help="registered name the estimator's costs are compared with")
    parser.add_argument("--batch", type=int, default=1024, help="batch size (1024)")
    args = parser.parse_args()
    factories = {args.baseline: resolve_estimator(args.baseline)}
    label = args.estimator
    factory = resolve_estimator(args.estimator)
    if args.fit_shelf is not None:
        try:
            corner, gain = (float(v) for v in args.fit_shelf.split(","))
        except ValueError:
            parser.error(f"--fit-shelf must be HZ,GAIN, e.g. 2,0.25; got {args.fit_shelf!r}")
        factory = functools.partial(factory, fit_shelf=(corner, gain))
        try:  # a bad value, or an estimator without the option: an error before any timing
            factory(n_envs=1, sim_dt=1e-3, control_dt=DT, params=road_env.VehicleParams(),
                    preview_steps=10)
        except (TypeError, ValueError) as err:
            parser.error(f"--fit-shelf {args.fit_shelf} with --estimator {args.estimator}: "
                         f"{err}")
        label = f"{args.estimator} fit_shelf={corner:g},{gain:g}"
    factories = {label: factory, **factories}
    names = list(factories)
    sens, force = _record(60.0)
    for name in names:  # compile / load the kernels, the solves' too
        estimator_us(factories[name], sens[:1100], force[:1100], 1, 1)
        env_rate("estimated", 10, factories[name])
    one = dict.fromkeys(names, np.inf)
    batch = dict.fromkeys(names, np.inf)
    rates = dict.fromkeys(["blind", *names], 0.0)
    for _ in range(args.repeats):
        for name in names:
            one[name] = min(one[name], estimator_us(factories[name], sens, force, 1, 1))
            batch[name] = min(batch[name], estimator_us(factories[name], sens[:2000],
                                                        force[:2000], args.batch, 1))
        rates["blind"] = max(rates["blind"], env_rate("blind", args.steps, factories[names[0]]))
        for name in names:
            rates[name] = max(rates[name], env_rate("estimated", args.steps, factories[name]))
    for name in names:
        print(f"estimator {name}")
        print(f"  update, n_envs=1:   {one[name]:7.2f} us per update (target <= 20)")
        print(f"  update, n_envs={args.batch}: {batch[name]:7.2f} us per member and update")
        print(f"  env steps/s: blind {rates['blind']:9.0f}   estimated {rates[name]:9.0f}   "
              f"ratio estimated/blind {rates[name] / rates['blind']:.2f} (target >= 0.5)")
    if len(names) > 1:
        est, base = names
        print(f"{est} / {base}: {one[est] / one[base]:.2f}x per update at n_envs=1, "
              f"{batch[est] / batch[base]:.2f}x per member at n_envs={args.batch}, "
              f"{rates[base] / rates[est]:.2f}x the env's time per estimated step")


if __name__ == "__main__":
    main()
