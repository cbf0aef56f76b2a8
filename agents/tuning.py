"""Gain search of the classical controllers on training roads.

``python -m agents.tuning [--vehicles paper,...] [--episodes K] [--seed S]`` reruns the
search on each benchmark vehicle (:data:`agents.training.VEHICLES`, all by default) and
writes the chosen gains, with the date, the command and every score, to
``agents/tuned_gains.json`` under the vehicle's name (atomically, keeping the other
vehicles'); :func:`agents.baselines.make_controller` uses them.

Procedure. Each candidate runs :func:`agents.evaluate.rollout` on the evaluation protocol's
cells (classes A, C, E x 10, 20, 30 m/s x none, bump, pothole) but on roads of the
*training* seed range (:func:`agents.training.tuning_seeds`), never on the held-out
evaluation roads, with ``K`` episodes of ``--episode-seconds`` per cell, each scored after
the evaluation's burn-in (:data:`agents.evaluate.EVALUATION_BURN_IN_SECONDS`, from rest;
:func:`tuning_protocol`). The score is the evaluation's criterion, lower is better:

.. math::

    \\text{score} = \\Delta a_w + 10 \\max(0, \\Delta F_{tyre} - 0.1)
                   + 10 \\max(0, o - o_{passive})

with ``Delta a_w`` and ``Delta F_tyre`` the protocol-average paired changes of seat a_w and
tyre-load RMS against passive (as in :func:`agents.statistics.compare`) and ``o`` the
fraction of time beyond the rattle space. The grids (N s/m for the hook laws and the added
damper; cost weights for LQR, with ``w_travel = w_tyre = 1``, and its Kalman filter's
velocity process noise, m s^-1.5) are below; the candidate with the lowest score per
controller is kept. ``lqr-preview`` uses the gains of ``lqr`` (its feedback part and filter).

The grid of the velocity process noise holds only values whose filter forgets its start
within a quarter of the burn-in (slowest error mode <= 5 s on every benchmark vehicle,
:meth:`agents.lqg.LQG.slowest_filter_mode`): a smaller noise would be scored before its
filter reaches its steady state, and the window would favour it over what it does on a
longer drive (``python -m experiments.lqg_memory``).
"""

from __future__ import annotations

import argparse
import itertools
import shlex
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from agents.baselines import CONTROLLERS, TUNED_GAINS_PATH, make_controller
from agents.evaluate import EVALUATION_BURN_IN_SECONDS, Protocol, rollout
from agents.lqg import LQG
from agents.statistics import paired_change, protocol_mean
from agents.training import VEHICLES, vehicle_settings, write_json_atomic

__all__ = ["GRIDS", "score", "tune", "tuning_protocol", "main"]

GRIDS: dict[str, dict[str, list[float]]] = {
    "added-damping": {"c_add": [250.0, 500.0, 1000.0, 1500.0, 2000.0, 3000.0, 4000.0, 6000.0,
                                8000.0]},
    "skyhook": {"c_sky": [1000.0, 2000.0, 4000.0, 8000.0, 12000.0, 16000.0, 24000.0,
                          32000.0]},
    "groundhook": {"c_gnd": [0.0, 25.0, 50.0, 100.0, 250.0, 500.0, 1000.0, 2000.0]},
    "hybrid": {"c_sky": [4000.0, 8000.0, 16000.0, 24000.0, 32000.0],
               "c_gnd": [0.0, 250.0, 500.0, 1000.0]},
    "lqr": {"w_seat": [1.0, 3.0, 10.0, 30.0, 100.0, 300.0, 1000.0],
            "w_u": [0.01, 0.1, 1.0, 3.0, 10.0],
            "kalman_accel_noise": [0.01, 0.03, 0.1]},
}


def tuning_protocol(vehicle: str, episodes: int = 2, seed: int = 0,
                    episode_seconds: float = 5.0) -> Protocol:
    """The protocol of the gain search on ``vehicle``: the evaluation's cells and burn-in
    (:data:`agents.evaluate.EVALUATION_BURN_IN_SECONDS`) on training-range roads."""
    return Protocol(episodes=episodes, seed=seed, episode_seconds=episode_seconds,
                    burn_in_seconds=EVALUATION_BURN_IN_SECONDS, roads="training",
                    env_kwargs=vehicle_settings(vehicle), vehicle=vehicle)


def score(result: dict[str, Any], passive: dict[str, Any], n_cells: int) -> float:
    """The tuning score of one rollout against the passive rollout on the same roads."""
    d_aw = paired_change(result, passive, "seat_a_w", n_cells)[2]
    d_tyre = paired_change(result, passive, "tyre_load_rms", n_cells)[2]
    over = protocol_mean(result, "travel_over", n_cells)
    over_p = protocol_mean(passive, "travel_over", n_cells)
    return float(d_aw + 10 * max(0.0, d_tyre - 0.1) + 10 * max(0.0, over - over_p))


def tune(protocol: Protocol, names: Sequence[str] = tuple(GRIDS)) -> dict[str, Any]:
    """Run the grid search on ``protocol``; returns ``{"gains": ..., "scores": ...}``.

    The controllers are built for ``protocol.vehicle``, with the vehicle parameters (and the
    LQG family's actuator lag) of ``protocol.env_kwargs`` where it sets them."""
    n_cells = len(protocol.cells())
    env = protocol.env_kwargs
    passive = rollout(make_controller("passive"), protocol, keep_traces=False)
    gains: dict[str, dict[str, float]] = {}
    scores: dict[str, list[dict[str, Any]]] = {}
    for name in names:
        grid = GRIDS[name]
        keys = list(grid)
        reads = ("params", "actuator_tau") if issubclass(CONTROLLERS[name][0], LQG) else (
            "params",)
        extra = {k: env[k] for k in reads if k in env}
        table = []
        for values in itertools.product(*(grid[k] for k in keys)):
            cand = dict(zip(keys, values, strict=True))
            ctrl = make_controller(name, tuned=False, vehicle=protocol.vehicle, **extra, **cand)
            res = rollout(ctrl, protocol, keep_traces=False)
            table.append({**cand, "score": score(res, passive, n_cells)})
        best = min(table, key=lambda r: r["score"])
        gains[name] = {k: best[k] for k in keys}
        scores[name] = table
        print(f"{name}: best {gains[name]} score {best['score']:+.4f}")
    return {"gains": gains, "scores": scores}


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: rerun the search and write ``agents/tuned_gains.json``."""
    import json

    parser = argparse.ArgumentParser(prog="python -m agents.tuning", description=__doc__)
    parser.add_argument("--vehicles", default=",".join(VEHICLES),
                        help=f"comma-separated, of {list(VEHICLES)}")
    parser.add_argument("--episodes", type=int, default=2, help="episodes per cell")
    parser.add_argument("--seed", type=int, default=0, help="selects the training roads")
    parser.add_argument("--episode-seconds", type=float, default=5.0)
    parser.add_argument("--out", default=str(TUNED_GAINS_PATH))
    args = parser.parse_args(argv)
    if args.episodes < 1 or args.seed < 0 or not args.episode_seconds > 0:
        parser.error("--episodes must be >= 1, --seed >= 0, --episode-seconds > 0")
    vehicles = [v.strip() for v in args.vehicles.split(",") if v.strip()]
    for v in vehicles:
        if v not in VEHICLES:
            parser.error(f"--vehicles: {v!r} is unknown; allowed: {list(VEHICLES)}")
    argv_list = list(sys.argv[1:] if argv is None else argv)
    out = Path(args.out)
    data = json.loads(out.read_text()) if out.exists() else {}
    data = {"vehicles": dict(data.get("vehicles", {}))}
    for vehicle in vehicles:
        protocol = tuning_protocol(vehicle, args.episodes, args.seed, args.episode_seconds)
        t0 = time.time()
        print(f"vehicle {vehicle}:")
        found = tune(protocol)
        data["vehicles"][vehicle] = {
            "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
            "command": "python -m agents.tuning " + shlex.join(argv_list),
            "procedure": "grid search, agents/tuning.py docstring; training-range road seeds",
            "measurement": protocol.measurement(),
            "protocol": {"classes": protocol.classes, "speeds": protocol.speeds,
                         "events": protocol.events, "episodes": protocol.episodes,
                         "seed": protocol.seed, "episode_seconds": protocol.episode_seconds,
                         "burn_in_seconds": protocol.burn_in_seconds},
            "seconds": round(time.time() - t0, 1),
            **found,
        }
        write_json_atomic(out, data)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
