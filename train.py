"""Train an active-suspension agent on ``road_env/HalfCar-v0`` with stable-baselines3.

``python train.py`` (the defaults are the demo: SAC, blind observation, about 4.5 minutes
on an idle two-core machine, then the comparison table against the classical controllers
and the shipped agents on a short evaluation protocol).

Every episode draws its road class, speed and event (``--road-classes``, ``--speeds``,
``--events``) on training road seeds; the EvalCallback scores the policy on fixed
validation roads and keeps the best model; the seeds of both are disjoint from those of
``python -m agents.evaluate`` (see :mod:`agents.training`). ``--out DIR`` receives:

* ``model.zip``: the best model on the validation roads (``final_model.zip``: the last);
* ``config.json``: every setting (``--vehicle``: ``paper`` or ``typical_passenger_car``,
  :class:`road_env.VehicleParams`), the command, the seeds; ``versions.json``: libraries;
* ``checkpoints/``: the last two checkpoints (model and, off-policy, replay buffer),
  written atomically, so ``--resume DIR`` continues a killed run from the last one with
  its step count and replay buffer;
* ``tb/``: TensorBoard logs; ``eval/``: validation curve (``evaluations.npz``) and the
  final evaluation (``results.csv``, ``results.md``, plots).
"""

from __future__ import annotations

import argparse
import json
import re
import shlex
import shutil
import sys
import time
import warnings
from pathlib import Path
from typing import Any

from agents.training import (
    ALGOS,
    OBSERVATIONS,
    VEHICLES,
    library_versions,
    make_env,
    parse_events,
    parse_road_classes,
    parse_speeds,
    resolve_estimator,
    train_seeds,
    validation_seeds,
    write_json_atomic,
)
from road_env.config import ACTUATIONS

DEMO_TIMESTEPS = 40_000
_CKPT = re.compile(r"^ckpt_(\d+)_steps\.zip$")
_VALIDATION_CELLS = [("A", 10.0, "none"), ("C", 20.0, "bump"), ("E", 30.0, "none"),
                     ("C", 10.0, "pothole"), ("E", 20.0, "bump"), ("A", 30.0, "pothole")]


def build_parser() -> argparse.ArgumentParser:
    """The command line of train.py."""
    p = argparse.ArgumentParser(prog="python train.py", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--algo", default="sac", help=f"one of {list(ALGOS)}")
    p.add_argument("--observation", default="blind",
                   help=f"one of {list(OBSERVATIONS)} (ica: the estimated preview of the "
                        f"paper's ICA, paper_ica; estimated: of wheel_eom_delay)")
    p.add_argument("--vehicle", default="paper", help=f"one of {list(VEHICLES)}")
    p.add_argument("--road-classes", default="A,B,C,D,E", help="ISO 8608 classes, A-H")
    p.add_argument("--speeds", default="10:30",
                   help="m/s: 'lo:hi' uniform or a comma list, within [1, 40]")
    p.add_argument("--events", default="none,bump,pothole", help="drawn per episode")
    p.add_argument("--timesteps", type=int, default=None,
                   help=f"total environment steps (default {DEMO_TIMESTEPS}, the demo size)")
    p.add_argument("--n-envs", type=int, default=1, help="SubprocVecEnv when above 1")
    p.add_argument("--seed", type=int, default=0, help="training seed (roads, networks)")
    p.add_argument("--out", default=None, help="output directory (default runs/ALGO-OBS-sSEED)")
    p.add_argument("--overwrite", action="store_true",
                   help="delete a previous run in --out first (for the demo)")
    p.add_argument("--resume", default=None, metavar="DIR",
                   help="continue the run in DIR from its last checkpoint")
    p.add_argument("--episode-seconds", type=float, default=10.0)
    p.add_argument("--net-arch", default="64,64", help="hidden layer sizes")
    p.add_argument("--algo-kwargs", default="{}", help="JSON of extra SB3 arguments")
    p.add_argument("--eval-freq", type=int, default=10_000, help="steps between validations")
    p.add_argument("--eval-episodes", type=int, default=6, help="validation roads")
    p.add_argument("--checkpoint-freq", type=int, default=10_000, help="steps between checkpoints")
    p.add_argument("--final-eval-episodes", type=int, default=1,
                   help="episodes per cell of the final evaluation (0: skip it)")
    p.add_argument("--eval-seed", type=int, default=0, help="seed of the final evaluation roads")
    p.add_argument("--no-compare", action="store_true",
                   help="final evaluation of this agent only (no classical/shipped)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--torch-threads", type=int, default=1, help="torch CPU threads")
    p.add_argument("--actuation", default="active", choices=list(ACTUATIONS))
    p.add_argument("--randomise", action="store_true", help="a vehicle of its own per drive")
    return p


def _fail(parser: argparse.ArgumentParser | None, msg: str) -> None:
    if parser is None:
        raise ValueError(msg)
    parser.error(msg)


def validate(args: argparse.Namespace, parser: argparse.ArgumentParser | None
             ) -> dict[str, Any]:
    """Check every input before any long work; returns the run configuration.

    Bad input exits through ``parser.error``, or raises ValueError when ``parser`` is None.
    """
    try:
        if args.algo not in ALGOS:
            raise ValueError(f"--algo {args.algo!r} is unknown; allowed: {list(ALGOS)}")
        if args.observation not in OBSERVATIONS:
            raise ValueError(
                f"--observation {args.observation!r} is unknown; allowed: {list(OBSERVATIONS)}")
        estimator = resolve_estimator(args.observation)
        if args.vehicle not in VEHICLES:
            raise ValueError(f"--vehicle {args.vehicle!r} is unknown; allowed: {list(VEHICLES)}")
        if args.actuation not in ACTUATIONS:
            raise ValueError(
                f"--actuation {args.actuation!r} is unknown; allowed: {list(ACTUATIONS)}")
        classes = parse_road_classes(args.road_classes)
        speed_kind, speeds = parse_speeds(args.speeds)
        events = parse_events(args.events)
        timesteps = DEMO_TIMESTEPS if args.timesteps is None else args.timesteps
        for name in ("timesteps", "n_envs", "eval_freq", "eval_episodes", "checkpoint_freq",
                     "torch_threads"):
            value = timesteps if name == "timesteps" else getattr(args, name)
            if value < 1:
                raise ValueError(f"--{name.replace('_', '-')} must be >= 1, got {value}")
        if args.final_eval_episodes < 0:
            raise ValueError(f"--final-eval-episodes must be >= 0, got {args.final_eval_episodes}")
        seeds = train_seeds(args.seed, args.n_envs)
        if not args.episode_seconds > 0:
            raise ValueError(f"--episode-seconds must be positive, got {args.episode_seconds}")
        try:
            net_arch = [int(v) for v in args.net_arch.split(",")]
        except ValueError:
            raise ValueError(f"--net-arch must be comma-separated ints, got {args.net_arch!r}"
                             ) from None
        try:
            algo_kwargs = json.loads(args.algo_kwargs)
        except json.JSONDecodeError as exc:
            raise ValueError(f"--algo-kwargs is not JSON: {exc}") from None
        if not isinstance(algo_kwargs, dict):
            raise ValueError(f"--algo-kwargs must be a JSON object, got {args.algo_kwargs!r}")
    except ValueError as exc:
        _fail(parser, str(exc))
    return {
        "algo": args.algo, "observation": args.observation, "estimator": estimator,
        "vehicle": args.vehicle,
        "road_classes": classes,
        "speed_kind": speed_kind, "speeds": speeds, "events": events,
        "timesteps": timesteps, "n_envs": args.n_envs, "seed": args.seed,
        "train_seeds": seeds, "episode_seconds": args.episode_seconds,
        "net_arch": net_arch, "algo_kwargs": algo_kwargs, "eval_freq": args.eval_freq,
        "eval_episodes": args.eval_episodes, "checkpoint_freq": args.checkpoint_freq,
        "final_eval_episodes": args.final_eval_episodes, "eval_seed": args.eval_seed,
        "env_kwargs": {"episode_seconds": args.episode_seconds, "actuation": args.actuation,
                       "params_distribution": "default" if args.randomise else None},
    }


def config_from_options(options: dict[str, Any]) -> dict[str, Any]:
    """The run configuration of train.py's options given as a dict (ValueError on bad input).

    Keys are the option names with underscores (``{"algo": "td3", "timesteps": 500}``);
    values are what the command line would parse them to; missing ones take the defaults.
    """
    defaults = vars(build_parser().parse_args([]))
    unknown = sorted(set(options) - set(defaults))
    if unknown:
        raise ValueError(f"unknown train.py options {unknown}; allowed: {sorted(defaults)}")
    return validate(argparse.Namespace(**{**defaults, **options}), None)


def latest_checkpoint(run_dir: Path) -> tuple[int, Path] | None:
    """``(steps, path)`` of the newest complete checkpoint in ``run_dir/checkpoints``."""
    found = []
    for f in (run_dir / "checkpoints").glob("ckpt_*_steps.zip"):
        m = _CKPT.match(f.name)
        if m:
            found.append((int(m.group(1)), f))
    return max(found) if found else None


def _make_callbacks(cfg: dict[str, Any], out: Path, eval_env: Any,
                    after_eval: Any = None) -> list[Any]:
    from stable_baselines3.common.callbacks import BaseCallback, EvalCallback

    class AtomicCheckpoint(BaseCallback):
        """Checkpoint every ``freq`` steps: replay buffer, then model, each renamed into
        place, so a checkpoint whose model file exists is complete; keeps the last two."""

        def __init__(self, freq: int, path: Path, replay: bool) -> None:
            super().__init__()
            self.freq, self.path, self.replay = freq, path, replay
            self._last = 0

        def _on_training_start(self) -> None:
            self.path.mkdir(parents=True, exist_ok=True)
            self._last = self.num_timesteps

        def _on_step(self) -> bool:
            if self.num_timesteps - self._last >= self.freq:
                self._last = self.num_timesteps
                save_checkpoint(self.model, self.path, self.replay)
            return True

    off_policy = cfg["algo"] in ("sac", "td3")
    n_envs = cfg["n_envs"]
    callbacks = [
        AtomicCheckpoint(cfg["checkpoint_freq"], out / "checkpoints", off_policy),
        EvalCallback(eval_env, n_eval_episodes=cfg["eval_episodes"],
                     eval_freq=max(1, cfg["eval_freq"] // n_envs),
                     best_model_save_path=str(out), log_path=str(out / "eval"),
                     deterministic=True, verbose=0, callback_after_eval=after_eval),
    ]
    return callbacks


def save_checkpoint(model: Any, path: Path, replay: bool) -> Path:
    """Write ``ckpt_<steps>_steps.zip`` (+ replay buffer) atomically; prune to the last two."""
    steps = model.num_timesteps
    path.mkdir(parents=True, exist_ok=True)
    if replay and getattr(model, "replay_buffer", None) is not None:
        tmp = path / f".ckpt_replay_buffer_{steps}_steps.tmp.pkl"
        model.save_replay_buffer(tmp)
        tmp.replace(path / f"ckpt_replay_buffer_{steps}_steps.pkl")
    tmp = path / f".ckpt_{steps}_steps.tmp.zip"
    model.save(tmp)
    final = path / f"ckpt_{steps}_steps.zip"
    tmp.replace(final)
    done = sorted(int(m.group(1)) for f in path.glob("ckpt_*_steps.zip")
                  if (m := _CKPT.match(f.name)))
    for old in done[:-2]:
        (path / f"ckpt_{old}_steps.zip").unlink(missing_ok=True)
        (path / f"ckpt_replay_buffer_{old}_steps.pkl").unlink(missing_ok=True)
    return final


def _build_envs(cfg: dict[str, Any], seed_offset: int) -> tuple[Any, Any]:
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    from agents.training import env_kwargs_for, vehicle_params

    extra = dict(cfg["env_kwargs"])
    if cfg.get("estimator") is not None:
        extra.setdefault("estimator", cfg["estimator"])
    env_kwargs = env_kwargs_for(cfg["observation"], **extra,
                                params=vehicle_params(cfg.get("vehicle", "paper")))
    seeds = train_seeds(cfg["seed"] + seed_offset, cfg["n_envs"])
    factories = [make_env(env_kwargs, classes=cfg["road_classes"], speed_kind=cfg["speed_kind"],
                          speeds=cfg["speeds"], events=cfg["events"], seed=s) for s in seeds]
    venv = SubprocVecEnv(factories) if cfg["n_envs"] > 1 else DummyVecEnv(factories)
    val = validation_seeds(cfg["seed"], cfg["eval_episodes"])
    roads = [(s, {"road_class": c, "speed": v, "event": e})
             for s, (c, v, e) in zip(val, [_VALIDATION_CELLS[i % len(_VALIDATION_CELLS)]
                                           for i in range(len(val))], strict=True)]
    eval_env = DummyVecEnv([make_env(env_kwargs, roads=roads)])
    return venv, eval_env


def train(cfg: dict[str, Any], out: Path, resume: bool, progress: bool,
          after_eval: Any = None) -> Any:
    """Build or resume the model and run ``learn``; returns the trained model.

    ``after_eval``: an SB3 callback run after each validation (the sweep's reporting).
    """
    import torch
    from stable_baselines3 import PPO, SAC, TD3

    torch.set_num_threads(cfg["torch_threads"])
    cls = {"sac": SAC, "td3": TD3, "ppo": PPO}[cfg["algo"]]
    log_path = out / "resume_log.json"
    log = json.loads(log_path.read_text()) if log_path.exists() else []
    ckpt = latest_checkpoint(out) if resume else None
    # After a resume the training envs start on fresh roads (seed offset per resume),
    # still from the training range.
    venv, eval_env = _build_envs(cfg, seed_offset=len(log) * cfg["n_envs"])
    if ckpt is not None:
        steps, path = ckpt
        model = cls.load(path, env=venv, device="cpu", tensorboard_log=str(out / "tb"))
        model.set_random_seed(cfg["seed"] + len(log) * cfg["n_envs"])
        rb = path.with_name(f"ckpt_replay_buffer_{steps}_steps.pkl")
        if cfg["algo"] in ("sac", "td3"):
            model.load_replay_buffer(rb)
        log.append({"resumed_from": steps, "checkpoint": path.name,
                    "time": time.strftime("%Y-%m-%dT%H:%M:%S")})
        write_json_atomic(log_path, log)
    else:
        kwargs: dict[str, Any] = {"policy_kwargs": {"net_arch": cfg["net_arch"]}}
        if cfg["algo"] in ("sac", "td3"):
            kwargs["buffer_size"] = 100_000
        kwargs.update(cfg["algo_kwargs"])
        model = cls("MlpPolicy", venv, seed=cfg["seed"], device="cpu", verbose=0,
                    tensorboard_log=str(out / "tb"), **kwargs)
    remaining = cfg["timesteps"] - model.num_timesteps
    callbacks = _make_callbacks(cfg, out, eval_env, after_eval)
    if remaining > 0:
        with warnings.catch_warnings():
            # SubprocVecEnv training with a DummyVecEnv validation env is intended (the
            # validation roads are few); SB3 warns about the differing types.
            warnings.filterwarnings("ignore", message="Training and eval env are not of the same")
            model.learn(total_timesteps=remaining, callback=callbacks,
                        reset_num_timesteps=ckpt is None, progress_bar=progress,
                        tb_log_name=cfg["algo"])
        save_checkpoint(model, out / "checkpoints", cfg["algo"] in ("sac", "td3"))
    venv.close()
    eval_env.close()
    return model


def final_evaluation(out: Path, cfg: dict[str, Any], compare: bool) -> str:
    """Evaluate the trained agent (and the classical controllers and shipped agents)."""
    from agents.evaluate import (
        Protocol,
        default_controllers,
        evaluate,
        resolve_controllers,
        write_results,
    )

    env = {k: v for k, v in cfg["env_kwargs"].items()  # the run's actuation and vehicles
           if k in ("actuation", "params_distribution") and v is not None}
    controllers = resolve_controllers(default_controllers(env.get("actuation", "active")),
                                      env) if compare else {}
    agent = resolve_controllers([str(out)], env)
    controllers = {**controllers, **{f"this run ({k})": v for k, v in agent.items()}}
    protocol = Protocol(episodes=cfg["final_eval_episodes"], seed=cfg["eval_seed"],
                        episode_seconds=cfg["episode_seconds"], env_kwargs=env)
    results = evaluate(controllers, protocol)
    cmd = (f"python -m agents.evaluate --controllers {','.join(n for n in controllers)} "
           f"--episodes {protocol.episodes} --seed {protocol.seed}")
    return write_results(results, protocol, out / "eval", command=cmd)


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit code (argparse exits with 2 on bad input)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    argv_list = list(sys.argv[1:] if argv is None else argv)
    resume = args.resume is not None
    if resume:
        out = Path(args.resume)
        cfg_path = out / "config.json"
        if not cfg_path.exists():
            _fail(parser, f"--resume {out}: no config.json there (not a train.py run)")
        if latest_checkpoint(out) is None:
            _fail(parser, f"--resume {out}: no checkpoint in {out / 'checkpoints'}")
        cfg = json.loads(cfg_path.read_text())
        if args.timesteps is not None:
            if args.timesteps < 1:
                _fail(parser, f"--timesteps must be >= 1, got {args.timesteps}")
            cfg["timesteps"] = args.timesteps
        try:
            resolve_estimator(cfg["observation"], cfg.get("estimator"))
        except ValueError as exc:
            _fail(parser, str(exc))
    else:
        cfg = validate(args, parser)
        out = Path(args.out or f"runs/{cfg['algo']}-{cfg['observation']}-s{cfg['seed']}")
        if args.overwrite and (out / "config.json").exists():
            shutil.rmtree(out)
        if latest_checkpoint(out) is not None:
            _fail(parser, f"--out {out} already holds a run; use --resume {out} or another --out")
        cfg["command"] = "python train.py " + shlex.join(argv_list)
        cfg["name"] = f"{cfg['algo']}-{cfg['observation']}"
        cfg["torch_threads"] = args.torch_threads
        prepare_run(cfg, out)
    cfg.setdefault("torch_threads", args.torch_threads)
    return run(cfg, out, resume, progress=not args.no_progress, compare=not args.no_compare)


def prepare_run(cfg: dict[str, Any], out: Path) -> None:
    """Create the run directory of a new run: ``config.json`` and ``versions.json``."""
    out.mkdir(parents=True, exist_ok=True)
    write_json_atomic(out / "config.json", cfg)
    write_json_atomic(out / "versions.json", library_versions())


def run(cfg: dict[str, Any], out: Path, resume: bool, progress: bool = True,
        compare: bool = True, after_eval: Any = None) -> int:
    """Train (or resume) the run in ``out``, write the models and ``run.json``, and evaluate.

    The one training path of train.py and of the sweeps (:mod:`agents.sweep`); ``out``
    must hold the run's ``config.json`` (:func:`prepare_run`).
    """
    t0 = time.time()
    model = train(cfg, out, resume, progress=progress, after_eval=after_eval)
    elapsed = time.time() - t0
    tmp = out / ".final_model.tmp.zip"
    model.save(tmp)
    tmp.replace(out / "final_model.zip")
    best = out / "best_model.zip"
    shutil.copyfile(best if best.exists() else out / "final_model.zip", out / ".model.tmp")
    (out / ".model.tmp").replace(out / "model.zip")
    run = {"num_timesteps": int(model.num_timesteps), "train_seconds_this_session": elapsed}
    write_json_atomic(out / "run.json", run)
    print(f"trained {model.num_timesteps} steps in {elapsed:.0f} s; wrote {out / 'model.zip'}")
    if cfg["final_eval_episodes"] > 0:
        table = final_evaluation(out, cfg, compare=compare)
        print(table)
        print(f"evaluation written to {out / 'eval'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
