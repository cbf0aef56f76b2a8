"""``python -m experiments.semi_active``: semi-active skyhook against a passive damper at the
same mean coefficient.

On the evaluation protocol of :mod:`agents.evaluate` (its cells, burn-in, held-out road
seeds and the registered id's measurement: sensor noise x1, the odometry-like speed) with
``actuation="semi_active"``: the clipped continuous skyhook
(:class:`agents.baselines.SemiSkyhook`), then a fixed damper
(:class:`agents.baselines.FixedDamper`) at the skyhook's mean commanded coefficient over the
scored part of its episodes, and the dampers at the range's bounds. Reports seat a_w, tyre
load RMS and the largest travel per controller, and the skyhook's paired change against the
same-mean damper with its stratified 95 % interval (:func:`agents.statistics.paired_change`).

Writes ``semi_active.md`` and ``semi_active.json`` to ``--out`` (atomically).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import numpy as np

from agents.baselines import FixedDamper, SemiSkyhook
from agents.evaluate import Protocol, rollout
from agents.statistics import paired_change, protocol_mean
from agents.training import VEHICLES, vehicle_params
from experiments._io import atomic_write_text
from road_env.config import HalfCarConfig

METRICS = ("seat_a_w", "tyre_load_rms", "travel_max")


class _Recording(SemiSkyhook):
    """The skyhook, keeping the coefficients it commands."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__(**kwargs)
        self.commanded: list[np.ndarray] = []

    def _act(self, obs: np.ndarray) -> np.ndarray:
        action = super()._act(obs)
        self.commanded.append(self.coefficient_of(action))
        return action


def run(vehicle: str = "typical_passenger_car", episodes: int = 5, seed: int = 0,
        passive_dampers: bool = True) -> dict:
    """The comparison; returns the results (see the module docstring)."""
    params = vehicle_params(vehicle)
    if not passive_dampers:
        params = dataclasses.replace(params, b_b1=0.0, b_b2=0.0)
    defaults = HalfCarConfig(actuation="semi_active")
    lo, hi = defaults.damper_min, defaults.damper_max
    protocol = Protocol(episodes=episodes, seed=seed,
                        env_kwargs={"params": params, "actuation": "semi_active"})
    n_cells = len(protocol.cells())
    sky = _Recording(damper_min=lo, damper_max=hi, params=params)
    results = {"semi-skyhook": rollout(sky, protocol)}
    burn = round(protocol.burn_in_seconds / defaults.control_dt)
    mean_c = float(np.mean(np.array(sky.commanded)[burn:]))
    same = f"damper at {mean_c:.0f} N s/m"
    for name, at in ((same, mean_c), ("damper-min", "min"), ("damper-max", "max")):
        results[name] = rollout(FixedDamper(at=at, damper_min=lo, damper_max=hi,
                                            params=params), protocol)
    out = {"vehicle": vehicle, "passive_dampers": passive_dampers, "episodes": episodes,
           "seed": seed, "cells": n_cells, "measurement": protocol.measurement(),
           "damper_range": [lo, hi],
           "skyhook_mean_coefficient": mean_c,
           "protocol_means": {name: {m: protocol_mean(r, m, n_cells) for m in METRICS}
                              for name, r in results.items()},
           "skyhook_vs_same_mean_damper": {}}
    for m in METRICS:
        _, _, change, half = paired_change(results["semi-skyhook"], results[same], m, n_cells)
        out["skyhook_vs_same_mean_damper"][m] = {"change": change, "ci95": half}
    return out


def markdown(res: dict) -> str:
    """The results as a markdown report."""
    meas = res["measurement"]
    lines = [f"# Semi-active skyhook against a passive damper ({res['vehicle']}"
             f"{'' if res['passive_dampers'] else ', its own dampers removed'})", "",
             f"Protocol: {res['cells']} cells x {res['episodes']} episodes, seed "
             f"{res['seed']}; sensor noise x{meas['sensor_noise']:g}, measured speed with a "
             f"per-drive bias within +-{100 * meas['speed_bias_range']:g} % and "
             f"{100 * meas['speed_noise']:g} % noise per step; damper range "
             f"{res['damper_range'][0]:.0f}-"
             f"{res['damper_range'][1]:.0f} N s/m; the skyhook's mean coefficient "
             f"{res['skyhook_mean_coefficient']:.0f} N s/m.", "",
             "| controller | seat a_w (m/s^2) | tyre load RMS | max travel (m) |",
             "|---|---|---|---|"]
    for name, m in res["protocol_means"].items():
        lines.append(f"| {name} | {m['seat_a_w']:.4f} | {m['tyre_load_rms']:.4f} | "
                     f"{m['travel_max']:.4f} |")
    lines += ["", "Skyhook against the damper at its mean coefficient, paired on the same "
              "roads (stratified 95 % interval):", ""]
    for metric, v in res["skyhook_vs_same_mean_damper"].items():
        lines.append(f"* {metric}: {100 * v['change']:+.1f} +- {100 * v['ci95']:.1f} %")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m experiments.semi_active",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--vehicle", default="typical_passenger_car", choices=VEHICLES)
    parser.add_argument("--episodes", type=int, default=5, help="episodes per cell")
    parser.add_argument("--seed", type=int, default=0, help="selects the held-out roads")
    parser.add_argument("--without-passive-dampers", action="store_true",
                        help="remove the vehicle's own dampers (b_b1 = b_b2 = 0)")
    parser.add_argument("--out", default="results/semi_active", help="output directory")
    args = parser.parse_args(argv)
    if args.episodes < 2 or args.seed < 0:
        parser.error(f"--episodes must be >= 2 and --seed >= 0, got {args.episodes}, "
                     f"{args.seed}")
    res = run(args.vehicle, args.episodes, args.seed, not args.without_passive_dampers)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    text = markdown(res)
    atomic_write_text(out / "semi_active.md", text)
    atomic_write_text(out / "semi_active.json", json.dumps(res, indent=2))
    print(text)


if __name__ == "__main__":
    main()
