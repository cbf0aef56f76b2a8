"""``python -m experiments.preview_swap``: the estimated-preview agents of a family driven
with the true rear preview in place of their estimate, and with no preview.

The estimated agents of a family score worse than its blind ones on the evaluation
protocol. This asks whether their policy or their input is the cause: the same agents, on
the same held-out roads, are given the oracle observation's rear-preview entries (the true
rear road ahead, the same layout: the estimated observation is the oracle's without its
front-preview entries, :func:`road_env.observation.observation_layout`) instead of the
estimate. If they then drive as the family's oracle agents do, what they learned is sound
and the estimate's error is what costs them; if not, the training is. Where the family's
``oracle_rear`` agents are shipped (trained on those true entries, the estimated layout),
their row shows what training on a perfect estimate gives, without the oracle's front-wheel
look-ahead. The same agents are also driven with their preview read as a flat road (every
rear-preview entry and the front entry 0, the masks as the env gives them): if they then
drive better than with their estimate, the weights they learned on the estimated entries
cost more than the entries bring; if they drive as well, the entries bring them nothing.
The ``oracle_rear`` agents are driven so too; and with the estimator's entries high-passed
(``"wheel_eom_delay_hp"``: ``preview_hp`` =
:data:`estimators.online.HIGH_PASSED_PREVIEW_HZ`), which attenuates the slowest part of
the estimate's error and of the entries alike.

``python -m experiments.preview_swap --vehicle V [--family ppo_linear_comfort] [--episodes 5]
[--seed 0] [--episode-seconds 10] --out DIR`` runs the shipped agents of
``agents/shipped/V/<family>-{blind,oracle,estimated}-s*``; a family without blind or oracle
agents of its own that varies another by its name (``<recipe>_<variant>``) has that
recipe's in their rows, as in the evaluation's statistics
(:func:`agents.statistics.base_recipe`). Writes ``results.md`` and
``results.json`` to ``--out`` (atomically) and prints the table: per road class, seat a_w,
actuator force RMS, suspension travel RMS and the environment's return per episode, means
over the cells and the family's seeds.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from experiments._cli import add_protocol_arguments, check_protocol_arguments, command_line
from experiments._io import publish_table

ROOT = Path(__file__).resolve().parent.parent
SHIPPED = ROOT / "agents" / "shipped"
HIGH_PASSED = "wheel_eom_delay_hp"
"""The estimator of the high-passed row (:func:`estimators.online.high_passed_preview`)."""


class _EstimatedAgentView:
    """An ``"estimated"`` agent driven with other preview inputs: ``observation`` and
    ``estimator`` say what the evaluation runs; :meth:`_inputs` turns that observation into
    the one the agent reads. Refuses an agent it does not fit (``ValueError``)."""

    observation = "estimated"
    takes: tuple[str, ...] = ("estimated",)
    """The observation modes of the agents the view fits."""

    def __init__(self, agent: Any) -> None:
        if agent.observation not in self.takes:
            raise ValueError(f"{agent.name!r} has the {agent.observation!r} observation; "
                             f"{type(self).__name__} takes an "
                             f"{' or '.join(repr(m) for m in self.takes)} agent")
        self.agent, self.actuation, self.name = agent, agent.actuation, agent.name
        self.estimator = agent.estimator

    def _inputs(self, observation: np.ndarray) -> np.ndarray:
        return observation

    def predict(self, observation: np.ndarray, state: Any = None,
                episode_start: np.ndarray | None = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        return self.agent.predict(self._inputs(observation), state=state,
                                  episode_start=episode_start, deterministic=deterministic)


class TruePreview(_EstimatedAgentView):
    """An ``"estimated"`` agent run on the ``"oracle"`` observation: its own entries taken
    from it, so the rear-preview entries it reads are the true road's."""

    observation = "oracle"

    def __init__(self, agent: Any) -> None:
        from road_env.observation import observation_layout

        super().__init__(agent)
        self.estimator = None
        own = observation_layout("estimated", agent.preview_steps, agent.actuation)
        oracle = observation_layout("oracle", agent.preview_steps, agent.actuation)
        if [n for n, *_ in oracle[:len(own)]] != [n for n, *_ in own]:
            raise ValueError("the estimated observation is not the start of the oracle one")
        self.n = len(own)

    def _inputs(self, observation: np.ndarray) -> np.ndarray:
        return np.asarray(observation)[..., :self.n]


class NoPreview(_EstimatedAgentView):
    """An ``"estimated"`` or ``"oracle_rear"`` agent (the same layout) whose preview reads as
    a flat road: the rear-preview entries and the front entry of its observation set to 0
    (the masks unchanged), on its own observation mode."""

    takes = ("estimated", "oracle_rear")

    def __init__(self, agent: Any) -> None:
        from road_env.observation import observation_layout

        super().__init__(agent)
        self.observation = agent.observation
        layout = observation_layout("estimated", agent.preview_steps, agent.actuation)
        self.entries = np.array([k for k, (name, *_) in enumerate(layout)
                                 if (name.startswith("rear_preview_")
                                     and not name.startswith("rear_preview_valid_"))
                                 or name == "front_road_now_minus_rear_road_now"])

    def _inputs(self, observation: np.ndarray) -> np.ndarray:
        obs = np.array(observation, copy=True)
        obs[..., self.entries] = 0.0
        return obs


class HighPassedPreview(_EstimatedAgentView):
    """An ``"estimated"`` agent of the default estimator run with that estimator's entries
    high-passed (:data:`HIGH_PASSED`, its other options unchanged)."""

    def __init__(self, agent: Any) -> None:
        from road_env.config import DEFAULT_ESTIMATOR

        super().__init__(agent)
        if agent.estimator != DEFAULT_ESTIMATOR:
            raise ValueError(f"{agent.name!r} reads estimator {agent.estimator!r}; "
                             f"HighPassedPreview takes an 'estimated' agent of "
                             f"{DEFAULT_ESTIMATOR!r}")
        self.estimator = HIGH_PASSED


def _summary(results: Sequence[dict[str, Any]], classes: np.ndarray) -> dict[str, Any]:
    """Per class and overall: mean seat a_w, force RMS, suspension travel RMS and return
    over the cells and the runs."""
    out: dict[str, Any] = {}
    for key in [*sorted(set(classes.tolist())), "all"]:
        vals = {m: [] for m in ("seat_a_w", "force_rms", "travel_rms", "return")}
        for res in results:
            sel = (np.ones_like(res["cell"], dtype=bool) if key == "all"
                   else np.isin(res["cell"], np.flatnonzero(classes == key)))
            for m in vals:
                vals[m].append(float(np.nanmean(res["metrics"][m][sel])))
        out[key] = {m: float(np.mean(v)) for m, v in vals.items()}
    return out


def reference_dirs(vehicle: str, family: str, mode: str) -> tuple[str, list[Path]]:
    """``(recipe, directories)`` of the shipped ``mode`` agents a family's estimated agents
    are compared with: the family's own, else those of the recipe it varies
    (:func:`agents.statistics.base_recipe`); no directories when neither is shipped."""
    from agents.evaluate import shipped_agents
    from agents.statistics import base_recipe

    dirs = sorted((SHIPPED / vehicle).glob(f"{family}-{mode}-s*"))
    if dirs or mode == "estimated":
        return family, dirs
    recipes = [f.rpartition("-")[0] for f in shipped_agents(vehicle) if f.endswith(f"-{mode}")]
    base = base_recipe(family, recipes)
    if base is None:
        return family, []
    return base, sorted((SHIPPED / vehicle).glob(f"{base}-{mode}-s*"))


def run(vehicle: str, family: str, episodes: int = 5, seed: int = 0,
        episode_seconds: float = 10.0, burn_in_seconds: float | None = None,
        warmup_seconds: float = 0.0) -> list[dict[str, Any]]:
    """Rows: passive, the family's blind and oracle agents (those of the recipe it varies
    where it has none, :func:`reference_dirs`), its oracle_rear agents (the
    estimated entries, true) where they are shipped, as trained and with their preview read
    as 0, its estimated agents, the estimated
    agents with the true preview, with their preview read as 0 and with the entries
    high-passed (:class:`HighPassedPreview`); ``burn_in_seconds``
    (default: the evaluation command's) and ``warmup_seconds`` as in
    :class:`agents.evaluate.Protocol`."""
    from agents.baselines import make_controller
    from agents.evaluate import EVALUATION_BURN_IN_SECONDS, Protocol, rollout
    from agents.training import TrainedAgent, vehicle_settings

    burn = EVALUATION_BURN_IN_SECONDS if burn_in_seconds is None else burn_in_seconds
    protocol = Protocol(episodes=episodes, seed=seed, episode_seconds=episode_seconds,
                        burn_in_seconds=burn, warmup_seconds=warmup_seconds,
                        env_kwargs=vehicle_settings(vehicle))
    classes = np.array([c[0] for c in protocol.cells()])
    rows = [{"name": "passive", "what": "reference", "runs": 1,
             **_summary([rollout(make_controller("passive"), protocol, keep_traces=False)],
                        classes)}]
    groups = (("blind", "{whose} blind agents", None, ""),
              ("oracle", "{whose} oracle agents (true preview)", None, ""),
              ("oracle_rear", "{whose} oracle_rear agents (trained on the true rear "
                              "preview)", None, ""),
              ("oracle_rear", "the same agents with their preview read as 0", NoPreview,
               " with no preview"),
              ("estimated", "the family's estimated agents (their estimate)", None, ""),
              ("estimated", "the same agents given the true rear preview", TruePreview,
               " given the true preview"),
              ("estimated", "the same agents with their preview read as 0", NoPreview,
               " with no preview"),
              ("estimated", f"the same agents with the entries high-passed ({HIGH_PASSED})",
               HighPassedPreview, f" with {HIGH_PASSED}"))
    for mode, what, wrap, suffix in groups:
        recipe, dirs = reference_dirs(vehicle, family, mode)
        if not dirs and mode == "oracle_rear":
            continue
        if not dirs:
            raise ValueError(f"no shipped {family}-{mode} agents for {vehicle!r} in "
                             f"{SHIPPED / vehicle}")
        results = []
        for d in dirs:
            agent = TrainedAgent(d)
            results.append(rollout(wrap(agent) if wrap else agent, protocol,
                                   keep_traces=False))
        name = f"{recipe}-{mode}{suffix}"
        whose = "the family's" if recipe == family else f"the recipe it varies ({recipe})'s"
        rows.append({"name": name, "what": what.format(whose=whose), "runs": len(dirs),
                     **_summary(results, classes)})
    return rows


def table(rows: Sequence[dict[str, Any]]) -> str:
    """Markdown table of the rows."""
    from agents.report import three_digits

    keys = [k for k in rows[0] if k not in ("name", "what", "runs")]
    head = "| agents | runs | " + " | ".join(
        f"{'all' if k == 'all' else 'class ' + k} a_w / force / travel / return"
        for k in keys) + " |"
    lines = [head, "|---|---|" + "---|" * len(keys)]
    for r in rows:
        cells = " | ".join(f"{r[k]['seat_a_w']:.3f} / {r[k]['force_rms']:.0f} N / "
                           f"{1e3 * r[k]['travel_rms']:.1f} mm / "
                           f"{three_digits(r[k]['return'])}" for k in keys)
        lines.append(f"| {r['name']} | {r['runs']} | {cells} |")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Command line."""
    parser = argparse.ArgumentParser(prog="python -m experiments.preview_swap",
                                     description=__doc__.split("\n\n")[0])
    parser.add_argument("--family", default="ppo_linear_comfort",
                        help="recipe of the shipped agents (<family>-<mode>-s<seed>)")
    add_protocol_arguments(parser, episodes=5, episode_seconds=10.0, roads="held-out roads")
    parser.add_argument("--burn-in-seconds", type=float, default=None,
                        help="driving under the controller before the scored window (s; "
                             "default: agents.evaluate's)")
    parser.add_argument("--warmup-seconds", type=float, default=0.0,
                        help="passive drive before each episode's burn-in (s; default 0, "
                             "from rest, as agents.evaluate)")
    args = parser.parse_args(argv)
    from agents.evaluate import EVALUATION_BURN_IN_SECONDS
    from agents.report import scored_after
    from agents.training import one_torch_thread

    check_protocol_arguments(parser, args)
    for name in ("burn_in_seconds", "warmup_seconds"):
        value = getattr(args, name)
        if value is not None and not (math.isfinite(value) and value >= 0):
            parser.error(f"--{name.replace('_', '-')} must be >= 0, got {value}")
    for mode in ("blind", "oracle", "estimated"):
        if not reference_dirs(args.vehicle, args.family, mode)[1]:
            parser.error(f"--family {args.family!r}: no shipped {args.family}-{mode}-s* "
                         f"agents for {args.vehicle}"
                         + ("" if mode == "estimated" else
                            ", nor of a recipe it varies (<recipe>_<variant>)"))
    burn = EVALUATION_BURN_IN_SECONDS if args.burn_in_seconds is None else args.burn_in_seconds
    one_torch_thread()
    t0 = time.time()
    rows = run(args.vehicle, args.family, args.episodes, args.seed, args.episode_seconds, burn,
               args.warmup_seconds)
    about = (f"Vehicle {args.vehicle}; the evaluation protocol's held-out roads "
            f"({args.episodes} episode(s) of {args.episode_seconds:g} s per cell, seed "
            f"{args.seed}; scored after {scored_after(args.warmup_seconds, burn)}); seat a_w "
            f"[m/s^2], actuator force RMS, suspension travel RMS (both "
            f"corners) and the environment's return per episode, means over the cells "
            f"and the runs.")
    publish_table(Path(args.out),
                  "Estimated-preview agents given the true preview, and no preview",
                  command_line(parser, argv), about, table(rows),
                  {"vehicle": args.vehicle, "family": args.family, "rows": rows,
                   "seconds": round(time.time() - t0, 1)})
    return 0


if __name__ == "__main__":
    sys.exit(main())
