"""``python -m experiments.cold_start``: the estimated-preview agents of a family at the
start of a drive from rest, before and after the online estimator becomes ready.

After the registered id's passive warm-up (10 s) the online road estimator is ready when an
episode starts, so an agent trained on that start never meets the estimated preview of an
estimator that is not ready yet: every entry 0 and every validity flag 0
(:func:`road_env.observation.write_estimate`). The evaluation starts from rest
(:class:`agents.evaluate.Protocol`), where the agent meets that input for the estimator's
first seconds. This drives a family's shipped estimated agents from rest on training-range
roads (no held-out seed):

* as the environment observes them;
* with the validity flags, while the estimator is not ready, set as a ready estimator sets
  them (the entries still 0, a flat road ahead): the input the agent met in training
  (not for agents whose input leaves the flags out, :mod:`agents.preview_flags`, where it
  would repeat the row above);
* after the registered warm-up, the start the agents train on;

beside the family's blind agents from rest, where shipped. Per 5-s window of the drive it
reports the actuator force RMS, and the return over the evaluation's scored window (the
window's last ``--episode-seconds``, after ``--burn-in-seconds`` of driving).

``python -m experiments.cold_start --vehicle V [--family ppo_linear_comfort] [--classes
A,C,E] [--speed 20] [--episodes 3] [--seed 0] [--burn-in-seconds 20] [--episode-seconds 10]
--out DIR`` writes ``results.md`` and ``results.json`` (atomically) and prints the table.
"""

from __future__ import annotations

import argparse
import math
import re
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from experiments._cli import add_protocol_arguments, check_protocol_arguments, command_line
from experiments._io import publish_table

if TYPE_CHECKING:
    from agents.evaluate import Protocol

ROOT = Path(__file__).resolve().parent.parent
SHIPPED = ROOT / "agents" / "shipped"
WINDOW_SECONDS = 5.0
"""Length of the windows the force RMS is reported over (s)."""


def flag_columns(preview_steps: int, actuation: str) -> np.ndarray:
    """Columns of the estimated observation holding the rear preview's validity flags."""
    from agents.preview_flags import flag_filter

    return flag_filter("estimated", preview_steps, actuation).dropped


def ready_flags(obs: np.ndarray, flags: np.ndarray, n_valid: np.ndarray) -> np.ndarray:
    """``obs`` with the validity flags of every member whose flags are all 0 (its estimator
    not ready) set as a ready estimator sets them: entry ``m`` (1-based) valid while
    ``m <= n_valid``. Members with a flag set are returned unchanged."""
    out = np.array(obs, copy=True)
    unready = ~out[:, flags].any(axis=1)
    steps = np.arange(1, flags.size + 1)
    out[np.ix_(unready, flags)] = (steps[None, :] <= n_valid[unready, None]).astype(out.dtype)
    return out


def drive(agent: Any, protocol: Protocol, with_ready_flags: bool = False) -> dict[str, Any]:
    """``agent`` over every episode of ``protocol`` as one batch from the protocol's start;
    ``with_ready_flags`` feeds it :func:`ready_flags` of the observation. Returns
    ``force_rms`` (n_windows,), the actuator force RMS per window over both actuators and
    every episode, and ``return``, the mean over the episodes of the return over the
    scored window (after ``protocol.burn_in_seconds``)."""
    from agents.evaluate import protocol_core

    if with_ready_flags and agent.observation != "estimated":
        raise ValueError(f"with_ready_flags rewrites the estimated preview's flags; "
                         f"{agent.name!r} has the {agent.observation!r} observation")
    core, _ = protocol_core(agent, protocol)
    cfg, n = core.config, core.n
    flags = (flag_columns(agent.preview_steps, agent.actuation) if with_ready_flags
             else None)
    steps = core.n_steps
    burn = round(protocol.burn_in_seconds / cfg.control_dt)
    force = np.zeros((steps, n, 2))
    scored = np.zeros(n)
    if hasattr(agent, "reset"):
        agent.reset()
    start = np.ones(n, dtype=bool)
    for t in range(steps):
        obs = core.obs.copy()
        if flags is not None:
            obs = ready_flags(obs, flags, core.n_valid)
        action, _ = agent.predict(obs, episode_start=start, deterministic=True)
        start = np.zeros(n, dtype=bool)
        action = np.ascontiguousarray(np.asarray(action, dtype=np.float64).reshape(n, 2))
        reward = core.step(action, core.all_active)
        if np.any(core.status != 0):
            raise RuntimeError(f"{agent.name}: a drive failed at step {t}: "
                               f"{core.error_message(int(np.flatnonzero(core.status)[0]))}")
        force[t] = core.actuator_force
        if t >= burn:
            scored += reward
    w = round(WINDOW_SECONDS / cfg.control_dt)
    rms = np.array([math.sqrt(float(np.mean(force[k:k + w] ** 2)))
                    for k in range(0, steps, w)])
    return {"force_rms": rms, "return": float(np.mean(scored)),
            "seconds": steps * cfg.control_dt}


def run(vehicle: str, family: str, classes: Sequence[str], speed: float, episodes: int,
        seed: int, burn_in_seconds: float, episode_seconds: float) -> list[dict[str, Any]]:
    """The rows of the table (see the module docstring) per road class, means over the
    family's seeds."""
    from agents.evaluate import REGISTERED_WARMUP_SECONDS, Protocol
    from agents.training import TrainedAgent, vehicle_settings

    def protocol(road_class: str, warmup: float) -> Protocol:
        return Protocol(classes=(road_class,), speeds=(float(speed),), events=("none",),
                        episodes=episodes, seed=seed, burn_in_seconds=burn_in_seconds,
                        episode_seconds=episode_seconds, warmup_seconds=warmup,
                        env_kwargs=vehicle_settings(vehicle), roads="training",
                        vehicle=vehicle)

    warm = float(REGISTERED_WARMUP_SECONDS)
    if not sorted((SHIPPED / vehicle).glob(f"{family}-estimated-s*")):
        raise ValueError(f"no shipped {family}-estimated agents for {vehicle!r} in "
                         f"{SHIPPED / vehicle}")
    groups = [("estimated", "from rest, as observed", 0.0, False),
              ("estimated", "from rest, validity flags as when ready", 0.0, True),
              ("estimated", f"after the {warm:g} s warm-up", warm, False),
              ("blind", "from rest", 0.0, False)]
    rows = []
    for road_class in classes:
        for mode, start, warmup, with_flags in groups:
            dirs = sorted((SHIPPED / vehicle).glob(f"{family}-{mode}-s*"))
            if not dirs:
                continue
            agents = [TrainedAgent(d) for d in dirs]
            if with_flags and all(a.flags is not None for a in agents):
                continue  # the agents drop the flags: the row would repeat "as observed"
            runs = [drive(a, protocol(road_class, warmup), with_flags) for a in agents]
            force = np.array([r["force_rms"] for r in runs])
            rows.append({"name": f"{family}-{mode}", "class": road_class, "start": start,
                         "runs": len(dirs), "warmup_seconds": warmup,
                         "seconds": runs[0]["seconds"],
                         "force_rms": force.mean(axis=0).tolist(),
                         "force_rms_max": force.max(axis=0).tolist(),
                         "return": float(np.mean([r["return"] for r in runs]))})
    return rows


def table(rows: Sequence[dict[str, Any]]) -> str:
    """Markdown table: force RMS per window (mean over the runs; the largest run's in
    brackets) and the scored window's return."""
    from agents.report import three_digits

    n = len(rows[0]["force_rms"])
    end = rows[0]["seconds"]
    head = ("| class | agents | start | runs | " + " | ".join(
        f"{k * WINDOW_SECONDS:g}-{min((k + 1) * WINDOW_SECONDS, end):g} s" for k in range(n))
        + " | return, scored window |")
    lines = [head, "|---|---|---|---|" + "---|" * (n + 1)]
    for r in rows:
        cells = " | ".join(f"{m:.0f} ({x:.0f})" for m, x in
                           zip(r["force_rms"], r["force_rms_max"], strict=True))
        lines.append(f"| {r['class']} | {r['name']} | {r['start']} | {r['runs']} | {cells} | "
                     f"{three_digits(r['return'])} |")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Command line."""
    from agents.evaluate import EVALUATION_BURN_IN_SECONDS
    from agents.training import one_torch_thread, parse_road_classes

    parser = argparse.ArgumentParser(prog="python -m experiments.cold_start",
                                     description=__doc__.split("\n\n")[0])
    parser.add_argument("--family", default="ppo_linear_comfort",
                        help="recipe of the shipped agents (<family>-<mode>-s<seed>)")
    parser.add_argument("--classes", default="A,C,E", help="road classes, comma-separated")
    parser.add_argument("--speed", type=float, default=20.0, help="m/s")
    add_protocol_arguments(parser, episodes=3, episode_seconds=10.0,
                           roads="training-range roads")
    parser.add_argument("--burn-in-seconds", type=float, default=EVALUATION_BURN_IN_SECONDS,
                        help="driving before the scored window (s; default: "
                             "agents.evaluate's)")
    args = parser.parse_args(argv)
    check_protocol_arguments(parser, args)
    try:
        classes = parse_road_classes(args.classes)
    except ValueError as err:
        parser.error(str(err))
    if not (math.isfinite(args.speed) and args.speed > 0):
        parser.error(f"--speed must be a finite number > 0, got {args.speed}")
    if not (math.isfinite(args.burn_in_seconds) and args.burn_in_seconds >= 0):
        parser.error(f"--burn-in-seconds must be a finite number >= 0, got "
                     f"{args.burn_in_seconds}")
    if not re.fullmatch(r"[A-Za-z0-9_]+", args.family):
        parser.error(f"--family must be a recipe's name (letters, digits and _), got "
                     f"{args.family!r}")
    if not list((SHIPPED / args.vehicle).glob(f"{args.family}-estimated-s*")):
        parser.error(f"--family {args.family!r}: no shipped {args.family}-estimated-s* "
                     f"agents for {args.vehicle}")
    one_torch_thread()
    t0 = time.time()
    rows = run(args.vehicle, args.family, classes, args.speed, args.episodes, args.seed,
               args.burn_in_seconds, args.episode_seconds)
    about = (f"Vehicle {args.vehicle}; training-range roads (seed {args.seed}) of classes "
            f"{', '.join(classes)} at {args.speed:g} m/s, {args.episodes} per class, no "
            f"event; each drive {args.burn_in_seconds + args.episode_seconds:g} s from its "
            f"start. Actuator force RMS [N] per {WINDOW_SECONDS:g}-s window of the drive "
            f"(both actuators; the mean over the runs, the largest run's in brackets) and "
            f"the environment's return over the last {args.episode_seconds:g} s, the mean "
            f"over the episodes and the runs.")
    publish_table(Path(args.out), "Estimated-preview agents at the start of a drive",
                  command_line(parser, argv), about, table(rows),
                  {"vehicle": args.vehicle, "family": args.family, "rows": rows,
                   "seconds": round(time.time() - t0, 1)})
    return 0


if __name__ == "__main__":
    sys.exit(main())
