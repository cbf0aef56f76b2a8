"""``python -m experiments.reward_weights``: train.py runs scored by the criterion the
classical controllers are tuned by, on the roads they are tuned on.

The classical controllers' gains are chosen by :func:`agents.tuning.score` (the change of
seat a_w against passive, with penalties for tyre load above +10 % and for more time beyond
the rattle space than passive) on training-range roads (:mod:`agents.tuning`). A learned
agent maximises its training reward instead, whose weights (``w_comfort``, ``w_travel``, ...;
a recipe's ``env_kwargs``) set the trade it learns. This command scores agents trained with
different weights by that same criterion on that same protocol, beside the tuned LQG and the
added damper, so that a weight is chosen as the controllers' gains are, never on the
held-out evaluation roads.

``python -m experiments.reward_weights --vehicle passenger_car_25ms --agents RUN ...
[--episodes 2] [--seed 0] [--episode-seconds 5] --out DIR`` writes ``results.md`` and
``results.json`` to ``--out`` (atomically) and prints the table. Each agent is scored as
kept by train.py (``model.zip``, the best on its validation roads).
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from experiments._cli import add_protocol_arguments, check_protocol_arguments, command_line
from experiments._io import write_report

REFERENCES = ("lqr", "added-damping")
"""Tuned classical controllers scored beside the agents."""
WEIGHTS = ("w_comfort", "w_travel", "w_tyre_load", "w_actuator")
"""The training reward's weights a run reports."""


def _weights(agent: Any) -> dict[str, float]:
    """The training reward's weights of an agent's recipe (the environment's where the
    recipe sets none)."""
    from agents.hyperparams import parse_recipe
    from road_env.config import HalfCarConfig

    recipe = parse_recipe(agent.config["algo"], agent.config.get("hyperparams", {}))
    defaults = HalfCarConfig()
    return {k: float(recipe.env_kwargs.get(k, getattr(defaults, k)))
            for k in WEIGHTS}


def score_all(vehicle: str, agents: Sequence[str | Path], episodes: int = 2, seed: int = 0,
              episode_seconds: float = 5.0) -> list[dict[str, Any]]:
    """Rows of the table: passive, the references, then each agent."""
    from agents.baselines import make_controller
    from agents.evaluate import rollout
    from agents.statistics import paired_change, protocol_mean
    from agents.training import TrainedAgent
    from agents.tuning import score, tuning_protocol

    protocol = tuning_protocol(vehicle, episodes, seed, episode_seconds)
    n_cells = len(protocol.cells())
    passive = rollout(make_controller("passive"), protocol, keep_traces=False)

    def row(name: str, what: str, res: dict[str, Any], **more: Any) -> dict[str, Any]:
        return {"name": name, "what": what,
                "seat_a_w": protocol_mean(res, "seat_a_w", n_cells),
                "d_seat_a_w": paired_change(res, passive, "seat_a_w", n_cells)[2],
                "d_tyre_load": paired_change(res, passive, "tyre_load_rms", n_cells)[2],
                "travel_over": protocol_mean(res, "travel_over", n_cells),
                "return": protocol_mean(res, "return", n_cells),
                "score": score(res, passive, n_cells), **more}

    rows = [row("passive", "reference", passive)]
    for name in REFERENCES:
        res = rollout(make_controller(name, vehicle=vehicle), protocol, keep_traces=False)
        rows.append(row(name, "tuned classical controller", res))
    for path in agents:
        agent = TrainedAgent(path)
        res = rollout(agent, protocol, keep_traces=False)
        rows.append(row(Path(path).name, agent.family, res, weights=_weights(agent),
                        seed=int(agent.config["seed"]),
                        learning_rate=str(agent.config["hyperparams"].get("learning_rate"))))
    return rows


def table(rows: Sequence[dict[str, Any]]) -> str:
    """The rows as a markdown table: each run's training seed, its learning rate where the
    runs' differ, and a column for each weight that some run trained with at another value
    than the environment's."""
    from road_env.config import HalfCarConfig

    defaults = HalfCarConfig()
    runs = [r for r in rows if "weights" in r]
    shown = [k for k in WEIGHTS if any(r["weights"][k] != getattr(defaults, k) for r in runs)]
    rates = len({r["learning_rate"] for r in runs}) > 1
    lines = ["| run | what | seed | " + ("learning rate | " if rates else "")
             + "".join(f"{k} | " for k in shown)
             + "seat a_w | Δ seat a_w | Δ tyre load | over rattle | return | tuning score |",
             "|---|---|---|" + "---|" * (len(shown) + rates) + "---|---|---|---|---|---|"]
    for r in rows:
        run = "weights" in r
        cells = (f"{r['seed']} | " if run else " | ") + (
            (f"{r['learning_rate']} | " if run else " | ") if rates else "")
        cells += "".join(f"{r['weights'][k]:g} | " if run else " | " for k in shown)
        lines.append(
            f"| {r['name']} | {r['what']} | {cells}"
            f"{r['seat_a_w']:.3f} | {100 * r['d_seat_a_w']:+.1f} % "
            f"| {100 * r['d_tyre_load']:+.1f} % | {100 * r['travel_over']:.1f} % "
            f"| {r['return']:.1f} | {r['score']:+.3f} |")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: score the runs and write the table."""
    from agents.evaluate import EVALUATION_BURN_IN_SECONDS

    parser = argparse.ArgumentParser(prog="python -m experiments.reward_weights",
                                     description=__doc__.split("\n\n")[0])
    parser.add_argument("--agents", nargs="+", required=True, help="train.py run directories")
    add_protocol_arguments(parser, episodes=2, episode_seconds=5.0, roads="training roads")
    args = parser.parse_args(argv)
    check_protocol_arguments(parser, args)
    for path in args.agents:
        if not (Path(path) / "config.json").is_file():
            parser.error(f"--agents: {path!r} is not a train.py run directory (no config.json)")
    t0 = time.time()
    rows = score_all(args.vehicle, args.agents, args.episodes, args.seed, args.episode_seconds)
    command = command_line(parser, argv)
    text = (f"# Runs scored by the classical controllers' tuning criterion\n\nCommand: "
            f"`{command}`\n\nVehicle {args.vehicle}; the tuning protocol of agents.tuning "
            f"(training-range roads, {args.episodes} episode(s) of {args.episode_seconds:g} s "
            f"per cell after a {EVALUATION_BURN_IN_SECONDS:g} s burn-in, seed {args.seed}). "
            f"Tuning score = Δ seat a_w + 10 max(0, Δ tyre load - 0.1) + 10 max(0, over rattle "
            f"- passive's), lower is better; return: the environment's own reward per "
            f"episode.\n\n{table(rows)}\n")
    write_report(Path(args.out), text,
                 {"command": command, "vehicle": args.vehicle, "rows": rows,
                  "seconds": round(time.time() - t0, 1)})
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
