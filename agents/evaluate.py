"""Evaluation protocol: every controller and agent on the same held-out roads.

``python -m agents.evaluate --controllers NAMES --episodes K --seed S --out DIR``

``--actuation semi_active`` evaluates the semi-active controllers (by default
:data:`agents.baselines.SEMI_ACTIVE_CONTROLLERS`) on the environment's semi-active dampers;
``--randomise`` gives every episode a vehicle of its own
(``params_distribution="default"``; the same vehicles for every controller), and the
metrics use each episode's vehicle.

Protocol. Road classes A, C, E x speeds 10, 20, 30 m/s x events none, bump, pothole (the
event's defaults of ``road_env``: 5 cm high, 0.5 m long, reached by the front wheel 2 s into
the scored window) = 27 cells, ``K`` episodes per cell (10 s scored after 20 s of burn-in
driven by the same controller from rest, see :class:`Protocol` and
:data:`EVALUATION_BURN_IN_SECONDS`; ``--warmup-seconds 10`` drives the registered id's
passive warm-up first), each on its own road seed from the
evaluation
range of :mod:`agents.training` (disjoint from every training and validation seed); the
seed ``S`` selects them. Every controller sees the same roads (same seeds, same options).
All episodes of a controller run as one batch of :class:`road_env.core.HalfCarCore` (the
core of the environment: member i is exactly ``env.reset(seed=s_i, options=cell_i)``), and
the controller's ``predict`` receives the batch of observations of its mode.

Measurement: the registered id's (:data:`road_env.config.REGISTERED_MEASUREMENT`: sensor
noise x1, the measured speed biased per drive within +-2 % and noisy by 0.5 % per step),
the same draws for every controller on a road; ``--noise-free`` measures exactly.

Metrics per episode (from the true state at each control step):

* ``seat_a_w``, ``seat_vdv``: :func:`road_env.comfort.iso2631` of the seat acceleration
  ``z_d''``, resampled to ``control_dt / 2`` (polyphase, exact below the 50 Hz Nyquist of
  the 10 ms control step; ISO 2631 needs steps <= 5 ms);
* ``body_acc_rms``: RMS of the body heave acceleration ``z_b''`` (m/s^2);
* ``travel_rms``, ``travel_max`` (m) over both suspensions, ``travel_over``: fraction of
  time beyond the rattle space (0.1 m);
* ``tyre_load_rms``: RMS of the dynamic tyre force over the static load (Eq. 6-7), both
  wheels; ``lift_off``: fraction of time a tyre would leave the road (dynamic force <=
  -static load);
* ``force_rms`` (N) and ``power_abs`` (W, mean of ``|u_1 dl_1'| + |u_2 dl_2'|``);
* ``return``: the environment's own reward summed over the scored window (the
  registered weights; what the learned agents are trained on before any training-time
  scaling);
* ``terminated``: the episode hit the bump stop (metrics over the steps it ran).

Statistics (:mod:`agents.statistics`): per controller and cell the mean and 95 %
confidence half-width over the K episodes; paired changes (same road) against passive and
the best classical controller with at most the same information; across training seeds
(rliable) the vehicle's benchmark recipe (:mod:`agents.benchmark`; ``--benchmark``) first,
then every family. Tables and files: :mod:`agents.report`; plots: :mod:`agents.plots`.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from agents.baselines import CONTROLLERS, SEMI_ACTIVE_CONTROLLERS, make_controller
from agents.benchmark import BENCHMARK_RECIPES, benchmark_recipe
from agents.report import format_table, learned_families, write_results
from agents.statistics import compare, summarise
from agents.sweep import expand_sweeps
from agents.training import (
    VEHICLES,
    TrainedAgent,
    evaluation_seeds,
    load_agent,
    one_torch_thread,
    parse_events,
    parse_road_classes,
    parse_speeds,
    tuning_seeds,
    vehicle_settings,
)
from road_env.config import ACTUATIONS, REGISTERED_KWARGS, REGISTERED_MEASUREMENT
from road_env.estimator import resolve_estimator as estimator_factory
from road_env.layout import DOF, N_DOF
from road_env.validation import check_choice, check_positive

EVALUATION_BURN_IN_SECONDS = 20.0
"""The evaluation command's burn-in (s): the online road estimator's 10 s warm-up, then the
5 s its preview takes to settle under a policy that drives on it from rest (measured:
``docs/evaluation.md``, The start of the drive), with 5 s of margin."""
REGISTERED_WARMUP_SECONDS = REGISTERED_KWARGS["warmup_seconds"]
"""The registered id's passive warm-up drive (s), on which the learned agents train: the
evaluation command's ``--warmup-seconds`` for that condition (its default is 0, from rest)."""

__all__ = [
    "Protocol",
    "METRICS",
    "SHIPPED_DIR",
    "shipped_agents",
    "rollout",
    "evaluate",
    "resolve_controllers",
    "summarise",
    "compare",
    "write_results",
    "format_table",
    "main",
]

SHIPPED_DIR = Path(__file__).with_name("shipped")
EVENT_TIME = 2.0  # [s] into the scored window, when the front wheel reaches the event
METRICS = ("seat_a_w", "seat_vdv", "body_acc_rms", "travel_rms", "travel_max", "travel_over",
           "tyre_load_rms", "lift_off", "force_rms", "power_abs", "return", "terminated")
SEAT = DOF.index("seat")
BODY = DOF.index("body_bounce")
DEFAULT_CONTROLLERS = ("passive", "added-damping", "skyhook", "groundhook", "hybrid", "lqr",
                       "lqr-preview", "lqr-preview-estimated", "lqr-preview-ica")


@dataclass(frozen=True)
class Protocol:
    """The evaluation cells and episodes.

    Parameters
    ----------
    classes, speeds, events : sequences
        Cell axes (default A/C/E, 10/20/30 m/s, none/bump/pothole).
    episodes : int
        Episodes (roads) per cell.
    seed : int
        Selects the held-out road seeds.
    episode_seconds : float
        Episode length (s).
    burn_in_seconds : float
        Driving before the scored window (s), every controller alike and under its own
        control: each episode runs ``burn_in_seconds + episode_seconds`` and only the last
        ``episode_seconds`` are scored, so no controller is scored on its filters' start-up.
        Events happen ``EVENT_TIME`` s into the scored window. The default, 10 s, is the
        tuning protocol's (:mod:`agents.tuning`); the evaluation command uses
        :data:`EVALUATION_BURN_IN_SECONDS`.
    warmup_seconds : float
        The environment's passive drive before the episode (``HalfCarConfig.warmup_seconds``):
        0 (the default) starts each episode from rest, every controller running with the
        car from its start; :data:`REGISTERED_WARMUP_SECONDS` drives the registered id's
        warm-up first, the start the learned agents train on, on which the online road
        estimator identifies the car before any controller acts. From rest the estimator
        identifies the car while the controller drives on its estimate, which the burn-in
        must outlast (:data:`EVALUATION_BURN_IN_SECONDS`); after the warm-up LQG starts
        mid-drive from a zero estimate, which its Kalman filter forgets within seconds
        (``docs/evaluation.md``, The start of the drive).
    env_kwargs : dict
        Further ``HalfCarConfig`` arguments (e.g. ``actuation``). The measurement is the
        registered id's (:data:`road_env.config.REGISTERED_MEASUREMENT`: sensor noise x1,
        the speed measured with a per-drive bias within +-2 % and 0.5 % noise) unless
        ``env_kwargs`` sets ``sensor_noise``, ``speed_bias_range`` or ``speed_noise``.
    roads : str
        "evaluation" (held-out seeds, the default) or "training" (the seeds of the gain
        search of :mod:`agents.tuning`, from the training range).
    vehicle : str
        The benchmark vehicle's name (:data:`agents.training.VEHICLES`; its settings are in
        ``env_kwargs``): the classical controllers take the gains tuned for it.
    """

    classes: tuple[str, ...] = ("A", "C", "E")
    speeds: tuple[float, ...] = (10.0, 20.0, 30.0)
    events: tuple[str, ...] = ("none", "bump", "pothole")
    episodes: int = 5
    seed: int = 0
    episode_seconds: float = 10.0
    burn_in_seconds: float = 10.0
    warmup_seconds: float = 0.0
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    roads: str = "evaluation"
    vehicle: str = "paper"

    def measurement(self) -> dict[str, float]:
        """``sensor_noise``, ``speed_bias_range`` and ``speed_noise`` of the episodes."""
        return {k: self.env_kwargs.get(k, v) for k, v in REGISTERED_MEASUREMENT.items()}

    def cells(self) -> list[tuple[str, float, str]]:
        """``[(road_class, speed, event), ...]`` in a fixed order."""
        return [(c, float(s), e) for c in self.classes for s in self.speeds for e in self.events]

    def members(self) -> tuple[list[int], list[dict[str, Any]], list[int]]:
        """Seeds, reset options and cell index of every episode of the protocol."""
        cells = self.cells()
        check_choice("roads", self.roads, ("evaluation", "training"))
        draw = evaluation_seeds if self.roads == "evaluation" else tuning_seeds
        seeds = draw(self.seed, len(cells) * self.episodes)
        options, cell_idx = [], []
        for ci, (c, s, e) in enumerate(cells):
            for _ in range(self.episodes):
                options.append({"road_class": c, "speed": s, "event": e,
                                "event_time": self.burn_in_seconds + EVENT_TIME})
                cell_idx.append(ci)
        return seeds, options, cell_idx


def protocol_core(policy: Any, protocol: Protocol, observation: str | None = None
                  ) -> tuple[Any, list[int]]:
    """The batch of every episode of ``protocol`` for ``policy``, reset at its start: a
    :class:`road_env.core.HalfCarCore` of the policy's observation, estimator and the
    protocol's settings, and each member's cell index. ValueError if ``observation`` is
    given and is not the policy's, if the policy commands another actuation, or if the
    protocol's ``env_kwargs`` set the warm-up."""
    from gymnasium.utils import seeding

    from road_env.config import HalfCarConfig
    from road_env.core import HalfCarCore

    mode = policy.observation
    if observation is not None and observation != mode:
        raise ValueError(
            f"{getattr(policy, 'name', policy)!r} was made for the {mode!r} observation; it "
            f"cannot be evaluated with {observation!r}")
    actuation = protocol.env_kwargs.get("actuation", "active")
    if getattr(policy, "actuation", actuation) != actuation:
        raise ValueError(
            f"{getattr(policy, 'name', policy)!r} commands the {policy.actuation!r} actuation; "
            f"it cannot be evaluated with actuation={actuation!r}")
    seeds, options, cell_idx = protocol.members()
    kwargs = {**protocol.env_kwargs, **protocol.measurement()}
    if "warmup_seconds" in kwargs:
        raise ValueError("set the protocol's warm-up by Protocol.warmup_seconds, not "
                         f"env_kwargs (got warmup_seconds={kwargs['warmup_seconds']!r})")
    kwargs["warmup_seconds"] = protocol.warmup_seconds
    cfg = HalfCarConfig(observation=mode, estimator=getattr(policy, "estimator", None),
                        episode_seconds=protocol.burn_in_seconds + protocol.episode_seconds,
                        **kwargs)
    core = HalfCarCore(cfg, len(seeds))
    rngs = [seeding.np_random(s)[0] for s in seeds]
    settings = [core.check_options(o) for o in options]
    core.reset(list(range(len(seeds))), rngs, settings)
    return core, cell_idx


def rollout(policy: Any, protocol: Protocol, observation: str | None = None,
            keep_traces: bool = True) -> dict[str, Any]:
    """Run ``policy`` on every episode of ``protocol`` as one batch; per-episode metrics.

    Parameters
    ----------
    policy : object with ``predict`` and ``observation``
        A controller of :mod:`agents.baselines` or a :class:`agents.training.TrainedAgent`.
    protocol : Protocol
    observation : str, optional
        The mode to run; must equal ``policy.observation`` (ValueError otherwise).
    keep_traces : bool
        Keep the seat acceleration traces (n_steps, n_episodes).

    Returns
    -------
    dict
        ``metrics`` {name: (n_episodes,)}, ``cell`` (n_episodes,), ``seat_acc`` traces,
        ``dt``, ``observation`` (the mode), ``estimator`` (the one that ran, or None).
    """
    from scipy.signal import resample_poly

    from road_env.comfort import iso2631

    core, cell_idx = protocol_core(policy, protocol, observation)
    mode, cfg, n = policy.observation, core.config, core.n
    steps = core.n_steps
    # The true state at each control step, read through the core's accessors.
    rec_x = np.zeros((steps, n, N_DOF))
    rec_v = np.zeros((steps, n, N_DOF))
    rec_a = np.zeros((steps, n, N_DOF))
    rec_u = np.zeros((steps, n, 2))
    rec_r = np.zeros((steps, n))
    road = np.zeros((steps, n, 2))
    valid = np.zeros((steps, n), dtype=bool)
    active = np.ones(n, dtype=bool)
    terminated = np.zeros(n, dtype=bool)
    start = np.ones(n, dtype=bool)
    if hasattr(policy, "reset"):
        policy.reset()
    for t in range(steps):
        action, _ = policy.predict(core.obs.copy(), state=None, episode_start=start,
                                   deterministic=True)
        start = np.zeros(n, dtype=bool)
        action = np.ascontiguousarray(np.asarray(action, dtype=np.float64).reshape(n, 2))
        rec_r[t] = np.where(active, core.step(action, active), 0.0)
        ok = active & (core.status == 0)
        rec_x[t], rec_v[t] = core.displacement, core.velocity
        rec_a[t], rec_u[t] = core.acceleration, core.actuator_force
        road[t] = core.road_now()
        valid[t] = ok
        terminated |= active & (core.status != 0)
        active = ok
    dt = cfg.control_dt
    up = max(1, math.ceil(dt / 0.005 - 1e-9))
    out = {m: np.zeros(n) for m in METRICS}
    from road_env.params import GRAVITY
    from road_env.simulation import SENSOR_CHANNELS, sensor_rows, tyre_force

    burn = round(protocol.burn_in_seconds / cfg.control_dt)
    rec_x, rec_v, rec_a, rec_u = rec_x[burn:], rec_v[burn:], rec_a[burn:], rec_u[burn:]
    road, valid, rec_r = road[burn:], valid[burn:], rec_r[burn:]
    for i in range(n):
        m = valid[:, i]
        if m.sum() < 2:
            for name in METRICS:
                out[name][i] = math.nan
            out["terminated"][i] = 1.0
            continue
        x, v, acc, u = rec_x[m, i], rec_v[m, i], rec_a[m, i], rec_u[m, i]
        p = core.car_params[i]
        static = np.array(p.static_tyre_loads(GRAVITY))
        seat = acc[:, SEAT]
        rep = iso2631(resample_poly(seat, up, 1) if up > 1 else seat, dt / up)
        sens = sensor_rows(np.ascontiguousarray(x), np.ascontiguousarray(v),
                           np.ascontiguousarray(acc), p.l_1, p.l_2)
        defl = SENSOR_CHANNELS.index("suspension_deflection_front")
        rate = SENSOR_CHANNELS.index("suspension_rate_front")
        d, dd = sens[:, defl:defl + 2], sens[:, rate:rate + 2]  # front, rear
        tyre = tyre_force(x, road[m, i], p) / static
        out["seat_a_w"][i] = rep.a_w
        out["seat_vdv"][i] = rep.vdv
        out["body_acc_rms"][i] = math.sqrt(float(np.mean(acc[:, BODY] ** 2)))
        out["travel_rms"][i] = math.sqrt(float(np.mean(d**2)))
        out["travel_max"][i] = float(np.max(np.abs(d)))
        out["travel_over"][i] = float(np.mean(np.max(np.abs(d), axis=1) > cfg.rattle_space))
        out["tyre_load_rms"][i] = math.sqrt(float(np.mean(tyre**2)))
        out["lift_off"][i] = float(np.mean(np.min(tyre, axis=1) <= -1.0))
        out["force_rms"][i] = math.sqrt(float(np.mean(u**2)))
        out["power_abs"][i] = float(np.mean(np.sum(np.abs(u * dd), axis=1)))
        out["return"][i] = float(np.sum(rec_r[:, i]))
        out["terminated"][i] = float(terminated[i])
    result: dict[str, Any] = {"metrics": out, "cell": np.asarray(cell_idx), "dt": dt,
                              "observation": mode, "estimator": cfg.estimator,
                              "rattle_space": cfg.rattle_space}
    if keep_traces:
        result["seat_acc"] = np.where(valid, rec_a[:, :, SEAT], np.nan)
    return result


def resolve_controllers(names: Sequence[str], protocol_kwargs: dict | None = None,
                        vehicle: str = "paper") -> dict[str, Any]:
    """Controllers and agents by name or path, built before any rollout (errors early).

    A name of :data:`agents.baselines.CONTROLLERS` builds that controller (the gains tuned
    for ``vehicle``); a name of ``agents/shipped/<vehicle>`` loads that agent; anything else must be
    an agent directory written by ``train.py``, labelled ``<algo>-<mode>-s<seed>``. Every
    controller has a ``family`` (an agent's ``<algo>-<mode>``, a controller's name): the
    runs that :mod:`agents.aggregate` pools.

    Raises
    ------
    ValueError
        Unknown name or not an agent directory; lists the allowed names.
    """
    protocol_kwargs = protocol_kwargs or {}
    out: dict[str, Any] = {}
    for raw in names:
        name = raw.strip()
        if not name:
            continue
        if name in CONTROLLERS:
            keys = ("max_force", "preview_steps", "control_dt", "params")
            if name in SEMI_ACTIVE_CONTROLLERS:
                keys += ("damper_min", "damper_max")
            kw = {k: protocol_kwargs[k] for k in keys if k in protocol_kwargs}
            ctrl = make_controller(name, vehicle=vehicle, **kw)
            if ctrl.estimator is not None:
                estimator_factory(ctrl.estimator)  # available, or a ValueError now
            out[name] = ctrl
            continue
        path = Path(name)
        shipped_dir = SHIPPED_DIR / vehicle
        if not (path / "config.json").exists() and (shipped_dir / name / "config.json").exists():
            path = shipped_dir / name
        if (path / "config.json").exists():
            agent = load_agent(path)
            if agent.estimator is not None:
                estimator_factory(agent.estimator)
            seed = agent.config.get("seed")
            label = (path.name if path.parent == shipped_dir
                     else agent.family if seed is None else f"{agent.family}-s{seed}")
            if label in out:
                raise ValueError(f"two agents are labelled {label!r} ({name}); evaluate "
                                 "runs of different seeds, or in separate commands")
            out[label] = agent
            continue
        shipped = [a for agents in shipped_agents(vehicle).values() for a in agents]
        raise ValueError(
            f"unknown controller {name!r}; allowed: {sorted(CONTROLLERS)}, shipped agents "
            f"{sorted(shipped)}, or the directory of an agent trained by train.py")
    if not out:
        raise ValueError("no controllers given")
    actuation = protocol_kwargs.get("actuation", "active")
    wrong = [k for k, c in out.items() if getattr(c, "actuation", actuation) != actuation]
    if wrong:
        raise ValueError(f"{wrong} command another actuation than {actuation!r} "
                         f"(--actuation); semi-active: {list(SEMI_ACTIVE_CONTROLLERS)}")
    return out


def evaluate(controllers: dict[str, Any], protocol: Protocol) -> dict[str, dict[str, Any]]:
    """:func:`rollout` of every controller on the same protocol (each result with the
    controller's ``family`` and, for a trained agent, its ``train_seed``)."""
    return {name: {**rollout(ctrl, protocol), "family": getattr(ctrl, "family", name),
                   "train_seed": getattr(ctrl, "config", {}).get("seed")}
            for name, ctrl in controllers.items()}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m agents.evaluate",
        description="Evaluate controllers and trained agents on held-out roads.")
    parser.add_argument("--controllers", default=None,
                        help="comma-separated names, agent directories or sweep storage "
                             "directories (python -m agents.sweep; their finished trials) "
                             "(default: the classical controllers and every shipped agent)")
    parser.add_argument("--episodes", type=int, default=5, help="episodes per cell")
    parser.add_argument("--seed", type=int, default=0, help="selects the held-out roads")
    parser.add_argument("--out", default="results/eval", help="output directory")
    parser.add_argument("--classes", default="A,C,E")
    parser.add_argument("--speeds", default="10,20,30")
    parser.add_argument("--events", default="none,bump,pothole")
    parser.add_argument("--episode-seconds", type=float, default=10.0)
    parser.add_argument("--burn-in-seconds", type=float, default=EVALUATION_BURN_IN_SECONDS,
                        help="driving under the controller before the scored window (s)")
    parser.add_argument("--warmup-seconds", type=float, default=0.0,
                        help="passive drive before each episode's burn-in (s; default 0, "
                             f"from rest; the registered id's, on which the agents train: "
                             f"{REGISTERED_WARMUP_SECONDS:g})")
    parser.add_argument("--actuation", default="active",
                        help="\"active\" or \"semi_active\" (the semi-active controllers)")
    parser.add_argument("--vehicle", default="paper", choices=VEHICLES,
                        help="the benchmark vehicle (agents.training.vehicle_settings)")
    parser.add_argument("--randomise", action="store_true",
                        help="a vehicle of its own per episode (params_distribution=\"default\")")
    parser.add_argument("--noise-free", action="store_true",
                        help="exact sensors and speed (default: the registered id's "
                             "measurement, sensor noise x1 and the odometry-like speed)")
    parser.add_argument("--benchmark", default=None,
                        help="the recipe whose families the report puts first, beside the "
                             "classical controllers (default: the vehicle's benchmark "
                             "recipe, agents.benchmark.BENCHMARK_RECIPES; \"none\": no such "
                             "section)")
    parser.add_argument("--benchmark-only", action="store_true",
                        help="evaluate the classical controllers and the benchmark recipe's "
                             "agents only (not the ablations)")
    parser.add_argument("--no-plots", action="store_true")
    return parser


def default_controllers(actuation: str = "active", vehicle: str = "paper",
                        recipe: str | None = None) -> list[str]:
    """Classical controllers plus every agent shipped for ``vehicle``
    (``agents/shipped/<vehicle>/``), or with ``recipe`` only the agents of that recipe's
    families (:func:`agents.report.learned_families`: a mode it has no agents of from the
    recipe it varies); the semi-active controllers for ``actuation="semi_active"``."""
    if actuation == "semi_active":
        return list(SEMI_ACTIVE_CONTROLLERS)
    shipped = shipped_agents(vehicle)
    keep = set(shipped)
    if recipe is not None:
        families = learned_families(sorted(shipped))
        if recipe not in families:
            raise ValueError(f"recipe {recipe!r} has no agents shipped for {vehicle!r}; "
                             f"allowed: {sorted(families)}")
        keep = set(families[recipe].values())
    return list(DEFAULT_CONTROLLERS) + sorted(a for f, agents in shipped.items() if f in keep
                                              for a in agents)


def shipped_agents(vehicle: str) -> dict[str, list[str]]:
    """``{family: [agent, ...]}`` of the agents shipped for ``vehicle``, each a directory
    ``agents/shipped/<vehicle>/<family>-s<seed>`` with its ``config.json``, in name order."""
    out: dict[str, list[str]] = {}
    for p in sorted((SHIPPED_DIR / vehicle).glob("*")):
        if (p / "config.json").exists():
            out.setdefault(p.name.rpartition("-s")[0], []).append(p.name)
    return out


def benchmark_only(args: argparse.Namespace, protocol: Protocol) -> str | None:
    """The recipe ``--benchmark-only`` restricts the shipped agents to (None without it);
    ValueError naming the flags where it cannot apply."""
    if not args.benchmark_only:
        return None
    if args.controllers or args.benchmark == "none":
        raise ValueError("--benchmark-only evaluates the benchmark recipe's agents: it takes "
                         "no --controllers and no --benchmark none")
    if protocol.env_kwargs["actuation"] != "active":
        raise ValueError(f"--benchmark-only evaluates the benchmark's agents, which drive "
                         f"the active actuators; got --actuation "
                         f"{protocol.env_kwargs['actuation']!r}")
    recipe = args.benchmark or benchmark_recipe(protocol.vehicle)
    if recipe is None:
        raise ValueError(f"--benchmark-only: vehicle {protocol.vehicle!r} has no benchmark "
                         f"recipe; allowed vehicles: {sorted(BENCHMARK_RECIPES)}")
    return recipe


def protocol_from_args(args: argparse.Namespace) -> Protocol:
    """Validated :class:`Protocol` from parsed arguments (ValueError on bad input)."""
    if args.episodes < 1:
        raise ValueError(f"--episodes must be >= 1, got {args.episodes}")
    if args.seed < 0:
        raise ValueError(f"--seed must be >= 0, got {args.seed}")
    kind, speeds = parse_speeds(args.speeds)
    if kind != "list":
        raise ValueError(f"--speeds must be a comma list for evaluation, got {args.speeds!r}")
    check_positive("--episode-seconds", args.episode_seconds, "s")
    for flag, value in (("--burn-in-seconds", args.burn_in_seconds),
                        ("--warmup-seconds", args.warmup_seconds)):
        if not (math.isfinite(value) and value >= 0):
            raise ValueError(f"{flag} must be >= 0, got {value}")
    env_kwargs: dict[str, Any] = {
        "actuation": check_choice("--actuation", args.actuation, ACTUATIONS),
        **vehicle_settings(args.vehicle)}
    if args.randomise:
        env_kwargs["params_distribution"] = "default"
    if args.noise_free:
        env_kwargs.update(sensor_noise=0.0, speed_bias_range=0.0, speed_noise=0.0)
    return Protocol(classes=tuple(parse_road_classes(args.classes)), speeds=tuple(speeds),
                    events=tuple(parse_events(args.events)), episodes=args.episodes,
                    seed=args.seed, episode_seconds=args.episode_seconds,
                    burn_in_seconds=args.burn_in_seconds,
                    warmup_seconds=args.warmup_seconds, env_kwargs=env_kwargs,
                    vehicle=args.vehicle)


def main(argv: Sequence[str] | None = None) -> int:
    """Command line entry point; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        protocol = protocol_from_args(args)
        only = benchmark_only(args, protocol)
        try:
            names = (args.controllers.split(",") if args.controllers
                     else default_controllers(protocol.env_kwargs["actuation"],
                                              protocol.vehicle, only))
        except ValueError as exc:
            raise ValueError(f"--benchmark {only!r}: {exc}") from None
        names = expand_sweeps(names, args.vehicle)  # a sweep's --storage: its finished trials
        controllers = resolve_controllers(names, protocol.env_kwargs, protocol.vehicle)
        benchmark = (benchmark_recipe(protocol.vehicle) if args.benchmark is None
                     else None if args.benchmark == "none" else args.benchmark)
        recipes = set(learned_families([getattr(c, "family", n)
                                        for n, c in controllers.items()]))
        if args.benchmark not in (None, "none") and benchmark not in recipes:
            raise ValueError(f"--benchmark {benchmark!r} is not the recipe of any agent "
                             f"evaluated; allowed: {sorted(recipes)} or "
                             "\"none\"")
        skipped = [n for n in names if n.strip() and n.strip() not in controllers
                   and Path(n.strip()).name not in controllers]
        if skipped:
            print(f"note: {skipped} listed under other labels", file=sys.stderr)
    except (ValueError, NotImplementedError) as exc:
        parser.error(str(exc))
    if any(isinstance(c, TrainedAgent) for c in controllers.values()):
        one_torch_thread()
    results = evaluate(controllers, protocol)
    argv_list = list(sys.argv[1:] if argv is None else argv)
    command = "python -m agents.evaluate " + " ".join(argv_list)
    table = write_results(results, protocol, Path(args.out), command=command,
                          plots=not args.no_plots, benchmark=benchmark)
    print(table)
    extra = "" if args.no_plots else " and the plots"
    print(f"wrote {Path(args.out) / 'results.csv'}, results.md{extra}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
