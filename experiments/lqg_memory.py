"""``python -m experiments.lqg_memory``: LQG's seat a_w later and later into a drive.

A steady-state Kalman filter forgets an error in its estimate at the rate of its slowest
error mode. With the road velocity as its only process noise, the filter of the benchmark's
LQG has modes of minutes (a common vertical velocity of the car, which the accelerometers see
only through its changes and the deflection sensors not at all), and its estimate drifts
over a drive; white accelerations on its velocity rows (``kalman_accel_noise``,
:data:`agents.lqg.KALMAN_ACCEL_NOISE`) make it forget within seconds.

``python -m experiments.lqg_memory --vehicle V [--burn-ins 10,20,40,80,160] [--episodes 3]
[--seed 0] [--episode-seconds 10] --out DIR`` scores, from rest, on held-out roads of classes
A, C and E at 20 m/s, each window of ``--episode-seconds`` after a burn-in of B s: passive
(the windows' own roughness), the tuned skyhook, the tuned LQG, and the tuned LQG with the
road velocity as its only process noise (``kalman_accel_noise = 0``, its other gains the
tuned ones). Writes ``results.md`` and
``results.json`` to ``--out`` (atomically) and prints the table: seat a_w, mean of the three
cells, per burn-in; and each LQG's slowest filter error mode.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from experiments._cli import add_protocol_arguments, check_protocol_arguments, command_line
from experiments._io import write_report

__all__ = ["measure", "main"]


def _controllers(vehicle: str) -> dict[str, Any]:
    from agents.baselines import make_controller

    return {"passive": make_controller("passive", vehicle=vehicle),
            "skyhook": make_controller("skyhook", vehicle=vehicle),
            "lqr": make_controller("lqr", vehicle=vehicle),
            "lqr, kalman_accel_noise 0": make_controller("lqr", vehicle=vehicle,
                                                        kalman_accel_noise=0.0)}


def measure(vehicle: str, burn_ins: Sequence[float], episodes: int = 3, seed: int = 0,
            episode_seconds: float = 10.0) -> list[dict[str, Any]]:
    """One row per controller: its seat a_w (mean over the cells) per burn-in."""
    from agents.evaluate import Protocol, rollout
    from agents.statistics import protocol_mean
    from agents.training import vehicle_settings

    rows = []
    for name, ctrl in _controllers(vehicle).items():
        row: dict[str, Any] = {"controller": name, "seat_a_w": {}}
        if name.startswith("lqr"):
            row["kalman_accel_noise"] = ctrl.kalman_accel_noise
            row["slowest_error_mode_s"] = ctrl.slowest_filter_mode()
        for burn in burn_ins:
            protocol = Protocol(classes=("A", "C", "E"), speeds=(20.0,), events=("none",),
                                episodes=episodes, seed=seed, episode_seconds=episode_seconds,
                                burn_in_seconds=float(burn),
                                env_kwargs=vehicle_settings(vehicle), vehicle=vehicle)
            res = rollout(ctrl, protocol, keep_traces=False)
            row["seat_a_w"][f"{float(burn):g}"] = protocol_mean(res, "seat_a_w", 3)
        rows.append(row)
    return rows


def table(rows: Sequence[dict[str, Any]]) -> str:
    """The rows as a markdown table."""
    burns = list(rows[0]["seat_a_w"])
    lines = ["| controller | velocity process noise | slowest filter mode | "
             + " | ".join(f"B = {b} s" for b in burns) + " |",
             "|---|---|---|" + "---|" * len(burns)]
    for r in rows:
        noise = f"{r['kalman_accel_noise']:g}" if "kalman_accel_noise" in r else ""
        mode = f"{r['slowest_error_mode_s']:.1f} s" if "slowest_error_mode_s" in r else ""
        lines.append(f"| {r['controller']} | {noise} | {mode} | "
                     + " | ".join(f"{r['seat_a_w'][b]:.3f}" for b in burns) + " |")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: measure and write the table."""
    parser = argparse.ArgumentParser(prog="python -m experiments.lqg_memory",
                                     description=__doc__.split("\n\n")[0])
    parser.add_argument("--burn-ins", default="10,20,40,80,160",
                        help="comma-separated burn-ins (s), each >= 0")
    add_protocol_arguments(parser, episodes=3, episode_seconds=10.0, roads="held-out roads")
    args = parser.parse_args(argv)
    check_protocol_arguments(parser, args)
    try:
        burn_ins = [float(b) for b in args.burn_ins.split(",") if b.strip()]
    except ValueError:
        parser.error(f"--burn-ins must be comma-separated numbers, got {args.burn_ins!r}")
    if not burn_ins or not all(np.isfinite(b) and b >= 0 for b in burn_ins):
        parser.error(f"--burn-ins must be finite numbers >= 0, got {args.burn_ins!r}")
    t0 = time.time()
    rows = measure(args.vehicle, burn_ins, args.episodes, args.seed, args.episode_seconds)
    command = command_line(parser, argv)
    text = (f"# LQG's seat a_w later and later into a drive\n\nCommand: `{command}`\n\n"
            f"Vehicle {args.vehicle}; from rest, held-out roads of classes A, C, E at 20 m/s, "
            f"{args.episodes} per class (seed {args.seed}); seat a_w (m/s^2, mean of the "
            f"three cells) of the {args.episode_seconds:g} s window after a burn-in of B s. "
            f"Velocity process noise: the Kalman filter's kalman_accel_noise (m s^-1.5); "
            f"slowest filter mode: the time constant of the slowest eigenvalue of its error "
            f"dynamics.\n\n{table(rows)}\n")
    print(text)
    write_report(Path(args.out), text,
                 {"command": command, "vehicle": args.vehicle, "rows": rows,
                  "seconds": round(time.time() - t0, 1)})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
