"""Gain search of the classical controllers on training roads.

``python -m agents.tuning [--vehicles paper,...] [--episodes K] [--seed S]`` reruns the
search on each benchmark vehicle (:data:`agents.training.VEHICLES`, all by default) and
writes the chosen gains, with the date, the command and every score, to
``agents/tuned_gains.json`` under the vehicle's name (atomically, keeping the other
vehicles'); :func:`agents.baselines.make_controller` uses them.

Procedure. Each candidate runs :func:`agents.evaluate.rollout` on the evaluation protocol's
cells (classes A, C, E x 10, 20, 30 m/s x none, bump, pothole) but on roads of the
*training* seed range (:func:`agents.training.tuning_seeds`), never on the held-out
evaluation roads, with ``K`` episodes of ``--episode-seconds`` per cell. The score is the
evaluation's criterion, lower is better:

.. math::

    \\text{score} = \\Delta a_w + 10 \\max(0, \\Delta F_{tyre} - 0.1)
                   + 10 \\max(0, o - o_{passive})

with ``Delta a_w`` and ``Delta F_tyre`` the protocol-average paired changes of seat a_w and
tyre-load RMS against passive (as in :func:`agents.statistics.compare`) and ``o`` the
fraction of time beyond the rattle space. The grids (N s/m for the hook laws and the added
damper; cost weights for LQR, with ``w_travel = w_tyre = 1``) are below; the candidate
with the lowest score per controller is kept. ``lqr-preview`` uses the weights of ``lqr``
(its feedback part).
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

from agents.baselines import TUNED_GAINS_PATH, make_controller
from agents.evaluate import Protocol, rollout
from agents.statistics import paired_change, protocol_mean
from agents.training import VEHICLES, vehicle_settings, write_json_atomic

__all__ = ["GRIDS", "score", "tune", "main"]

GRIDS: dict[str, dict[str, list[float]]] = {
    "added-damping": {"c_add": [250.0, 500.0, 1000.0, 1500.0, 2000.0, 3000.0, 4000.0, 6000.0,
                                8000.0]},
    "skyhook": {"c_sky": [1000.0, 2000.0, 4000.0, 8000.0, 12000.0, 16000.0, 24000.0,
                          32000.0]},
    "groundhook": {"c_gnd": [0.0, 25.0, 50.0, 100.0, 250.0, 500.0, 1000.0, 2000.0]},
    "hybrid": {"c_sky": [4000.0, 8000.0, 16000.0, 24000.0, 32000.0],
               "c_gnd": [0.0, 250.0, 500.0, 1000.0]},
    "lqr": {"w_seat": [1.0, 3.0, 10.0, 30.0, 100.0, 300.0, 1000.0],
            "w_u": [0.01, 0.1, 1.0, 3.0, 10.0]},
}


def score(result: dict[str, Any], passive: dict[str, Any], n_cells: int) -> float:
    """The tuning score of one rollout against the passive rollout on the same roads."""
    d_aw = paired_change(result, passive, "seat_a_w", n_cells)[2]
    d_tyre = paired_change(result, passive, "tyre_load_rms", n_cells)[2]
    over = protocol_mean(result, "travel_over", n_cells)
    over_p = protocol_mean(passive, "travel_over", n_cells)
    return float(d_aw + 10 * max(0.0, d_tyre - 0.1) + 10 * max(0.0, over - over_p))


def tune(protocol: Protocol, names: Sequence[str] = tuple(GRIDS)) -> dict[str, Any]:
    """Run the grid search on ``protocol`` (its vehicle: ``protocol.env_kwargs``); returns
    ``{"gains": ..., "scores": ...}``."""
    n_cells = len(protocol.cells())
    params = protocol.env_kwargs.get("params")
    extra = {} if params is None else {"params": params}
    passive = rollout(make_controller("passive"), protocol, keep_traces=False)
    gains: dict[str, dict[str, float]] = {}
    scores: dict[str, list[dict[str, Any]]] = {}
    for name in names:
        grid = GRIDS[name]
        keys = list(grid)
        table = []
        for values in itertools.product(*(grid[k] for k in keys)):
            cand = dict(zip(keys, values, strict=True))
            res = rollout(make_controller(name, tuned=False, **extra, **cand), protocol,
                          keep_traces=False)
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
        protocol = Protocol(episodes=args.episodes, seed=args.seed,
                            episode_seconds=args.episode_seconds, roads="training",
                            env_kwargs=vehicle_settings(vehicle))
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
                         "seed": protocol.seed, "episode_seconds": protocol.episode_seconds},
            "seconds": round(time.time() - t0, 1),
            **found,
        }
        write_json_atomic(out, data)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
