"""Train an active-suspension agent on ``road_env/HalfCar-v0`` with stable-baselines3.

``python train.py`` trains PPO on the blind observation with the recipe of
``hyperparams/ppo.yml`` (rl-zoo3's format, :mod:`agents.hyperparams`), then prints the
comparison table against the classical controllers and the shipped agents of the
vehicle's benchmark recipe (:mod:`agents.benchmark`) on a short evaluation protocol.
``--algo`` picks the algorithm and its recipe, ``--hyperparams`` another file; the command
line overrides the recipe's ``n_envs`` (``--n-envs``), ``n_timesteps``
(``--timesteps``), ``net_arch`` (``--net-arch``) and any algorithm argument
(``--algo-kwargs``), checked as the file is.

The ``n_envs`` cars are one batch (:class:`agents.vec_env.HalfCarVecEnv`, one process);
``--vec-env subproc`` or ``dummy`` builds SB3's vector envs of single envs instead. Every
drive draws its road class, speed and event (the recipe's ``RandomRoadWrapper`` entry, or
``--road-classes``, ``--speeds``, ``--events``, ``--episodes-per-drive``) on training road
seeds; the EvalCallback scores the policy on fixed validation roads and keeps the best
model; the seeds of both are disjoint from those of ``python -m agents.evaluate`` (see
:mod:`agents.training`). A recipe's ``env_kwargs`` (the reward's weights, the warm-up
drive and the estimator, :data:`agents.hyperparams.TRAINING_ENV_KEYS`) set the training and
validation envs; the final evaluation, like ``agents.evaluate``, scores the environment's
own reward from its own start, with the agent's estimator.
``--out DIR`` receives:

* ``model.zip``: the best model on the validation roads (``final_model.zip``: the last),
  with ``vecnormalize.pkl`` (``final_vecnormalize.pkl``), the observation normalisation it
  acts on, when the recipe normalises;
* ``config.json``: every setting (``--vehicle``: ``paper`` or ``typical_passenger_car``,
  :class:`road_env.VehicleParams`), the command, the seeds; ``versions.json``: libraries;
* ``checkpoints/``: the last two checkpoints (model, normalisation and, off-policy, replay
  buffer), written atomically, so ``--resume DIR`` continues a killed run from the last one with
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

from agents.hyperparams import (
    DROP_FLAGS_WRAPPER,
    ENV_ID,
    FEATURES_WRAPPER,
    ROADS_WRAPPER,
    SCALED_REWARD_WRAPPER,
    Recipe,
    load_recipe,
    parse_recipe,
)
from agents.training import (
    ALGOS,
    OBSERVATIONS,
    VEHICLES,
    RoadDraws,
    check_episodes_per_drive,
    env_kwargs_for,
    library_versions,
    make_env,
    resolve_estimator,
    train_seeds,
    validation_seeds,
    vehicle_settings,
    write_json_atomic,
)
from road_env.config import ACTUATIONS, REGISTERED_KWARGS, HalfCarConfig

ROOT = Path(__file__).resolve().parent
RECIPES = ROOT / "hyperparams"
VEC_ENVS = ("batched", "subproc", "dummy")
_CKPT = re.compile(r"^ckpt_(\d+)_steps\.zip$")
_VALIDATION_CELLS = [("A", 10.0, "none"), ("C", 20.0, "bump"), ("E", 30.0, "none"),
                     ("C", 10.0, "pothole"), ("E", 20.0, "bump"), ("A", 30.0, "pothole")]
_ROAD_DEFAULTS = {"classes": "A,B,C,D,E", "speeds": "10:30", "events": "none,bump,pothole",
                  "episodes_per_drive": 1}


def build_parser() -> argparse.ArgumentParser:
    """The command line of train.py."""
    p = argparse.ArgumentParser(prog="python train.py", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--algo", default="ppo", help=f"one of {list(ALGOS)}")
    p.add_argument("--hyperparams", default=None, metavar="FILE",
                   help="rl-zoo3 hyperparameter file (default hyperparams/ALGO.yml); a "
                        "relative path not found here is read from the checkout")
    p.add_argument("--observation", default="blind",
                   help=f"one of {list(OBSERVATIONS)} (ica: the estimated preview of the "
                        f"paper's ICA, paper_ica; estimated: of wheel_eom_delay)")
    p.add_argument("--vehicle", default="paper", help=f"one of {list(VEHICLES)}")
    p.add_argument("--road-classes", default=None,
                   help=f"ISO 8608 classes, A-H (default: the recipe's, else "
                        f"{_ROAD_DEFAULTS['classes']})")
    p.add_argument("--speeds", default=None,
                   help="m/s: 'lo:hi' uniform or a comma list, within [1, 40] (default: the "
                        f"recipe's, else {_ROAD_DEFAULTS['speeds']})")
    p.add_argument("--events", default=None, help="drawn per drive (default: the recipe's, "
                   f"else {_ROAD_DEFAULTS['events']})")
    p.add_argument("--episodes-per-drive", type=int, default=None,
                   help="episodes of one drawn drive (default: the recipe's, else 1)")
    p.add_argument("--timesteps", type=int, default=None,
                   help="total environment steps (default: the recipe's n_timesteps)")
    p.add_argument("--n-envs", type=int, default=None,
                   help="cars trained at once (default: the recipe's n_envs)")
    p.add_argument("--vec-env", default="batched", help=f"one of {list(VEC_ENVS)}")
    p.add_argument("--seed", type=int, default=0, help="training seed (roads, networks)")
    p.add_argument("--out", default=None, help="output directory (default runs/ALGO-OBS-sSEED)")
    p.add_argument("--overwrite", action="store_true",
                   help="delete a previous run in --out first (for the demo)")
    p.add_argument("--resume", default=None, metavar="DIR",
                   help="continue the run in DIR from its last checkpoint")
    p.add_argument("--episode-seconds", type=float, default=10.0)
    p.add_argument("--net-arch", default=None, help="hidden layer sizes (default: the recipe's)")
    p.add_argument("--algo-kwargs", default="{}",
                   help="JSON of recipe keys that override the file's")
    p.add_argument("--eval-freq", type=int, default=100_000, help="steps between validations")
    p.add_argument("--eval-episodes", type=int, default=6, help="validation roads")
    p.add_argument("--checkpoint-freq", type=int, default=200_000,
                   help="steps between checkpoints")
    p.add_argument("--final-eval-episodes", type=int, default=1,
                   help="episodes per cell of the final evaluation (0: skip it)")
    p.add_argument("--eval-seed", type=int, default=0, help="seed of the final evaluation roads")
    p.add_argument("--no-compare", action="store_true",
                   help="final evaluation of this agent only (no classical/shipped)")
    p.add_argument("--no-progress", action="store_true",
                   help="no progress bar (a line per validation instead)")
    p.add_argument("--torch-threads", type=int, default=1, help="torch CPU threads")
    p.add_argument("--actuation", default="active", choices=list(ACTUATIONS))
    p.add_argument("--randomise", action="store_true", help="a vehicle of its own per drive")
    return p


def _fail(parser: argparse.ArgumentParser | None, msg: str) -> None:
    if parser is None:
        raise ValueError(msg)
    parser.error(msg)


def _recipe_entry(args: argparse.Namespace) -> tuple[str, dict[str, Any]]:
    """The recipe file's path and its entry with the command line's overrides merged in."""
    import yaml

    path = Path(args.hyperparams) if args.hyperparams else RECIPES / f"{args.algo}.yml"
    if not path.is_absolute() and not path.exists() and (ROOT / path).exists():
        path = ROOT / path  # a checkout-relative recipe, read from anywhere (sweep trials)
    load_recipe(path, args.algo)  # the file itself is checked first, naming its keys
    entry = dict(yaml.safe_load(path.read_text())[ENV_ID])
    try:
        overrides = json.loads(args.algo_kwargs)
    except json.JSONDecodeError as exc:
        raise ValueError(f"--algo-kwargs is not JSON: {exc}") from None
    if not isinstance(overrides, dict):
        raise ValueError(f"--algo-kwargs must be a JSON object, got {args.algo_kwargs!r}")
    entry.update(overrides)
    if args.net_arch is not None:
        try:
            net_arch = [int(v) for v in args.net_arch.split(",")]
        except ValueError:
            raise ValueError(f"--net-arch must be comma-separated ints, got {args.net_arch!r}"
                             ) from None
        kwargs = parse_recipe(args.algo, {"policy_kwargs": entry.get("policy_kwargs", {})}
                              ).policy_kwargs
        kwargs["net_arch"] = net_arch
        entry["policy_kwargs"] = _policy_kwargs_text(kwargs)
    for flag, key in (("n_envs", "n_envs"), ("timesteps", "n_timesteps")):
        value = getattr(args, flag)
        if value is not None:
            if value < 1:
                raise ValueError(f"--{flag.replace('_', '-')} must be >= 1, got {value}")
            entry[key] = value
    return str(path), entry


def _policy_kwargs_text(kwargs: dict[str, Any]) -> str:
    """``dict(k=v, ...)``, rl-zoo3's form of policy_kwargs."""
    parts = [f"{k}=nn.{v.__name__}" if isinstance(v, type) else f"{k}={v!r}"
             for k, v in kwargs.items()]
    return f"dict({', '.join(parts)})"


def _roads(args: argparse.Namespace, recipe: Recipe) -> dict[str, Any]:
    """Training roads: the command line over the recipe's RandomRoadWrapper over defaults."""
    from_recipe = recipe.wrapper_kwargs(ROADS_WRAPPER) or {}
    unknown = sorted(set(from_recipe) - set(_ROAD_DEFAULTS))
    if unknown:
        raise ValueError(f"{recipe.source}: env_wrapper {ROADS_WRAPPER}: unknown argument "
                         f"{unknown[0]!r}; allowed: {sorted(_ROAD_DEFAULTS)}")
    roads = {**_ROAD_DEFAULTS, **from_recipe}
    for flag, key in (("road_classes", "classes"), ("speeds", "speeds"), ("events", "events"),
                      ("episodes_per_drive", "episodes_per_drive")):
        if getattr(args, flag) is not None:
            roads[key] = getattr(args, flag)
    draws = RoadDraws.parse(roads["classes"], str(roads["speeds"]), roads["events"])
    return {**draws.as_record(),
            "episodes_per_drive": check_episodes_per_drive(roads["episodes_per_drive"])}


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
        if args.vehicle not in VEHICLES:
            raise ValueError(f"--vehicle {args.vehicle!r} is unknown; allowed: {list(VEHICLES)}")
        if args.actuation not in ACTUATIONS:
            raise ValueError(
                f"--actuation {args.actuation!r} is unknown; allowed: {list(ACTUATIONS)}")
        if args.vec_env not in VEC_ENVS:
            raise ValueError(f"--vec-env {args.vec_env!r} is unknown; allowed: {list(VEC_ENVS)}")
        source, entry = _recipe_entry(args)
        recipe = parse_recipe(args.algo, entry, source=f"{Path(source).name}[{ENV_ID}]")
        named = recipe.env_kwargs.get("estimator")
        if named is not None and args.observation != "estimated":
            raise ValueError(f"{Path(source).name}: env_kwargs.estimator = {named!r} runs only "
                             f"with --observation estimated, got --observation "
                             f"{args.observation!r}")
        estimator = resolve_estimator(args.observation, named)
        roads = _roads(args, recipe)
        for name in ("eval_freq", "eval_episodes", "checkpoint_freq", "torch_threads"):
            value = getattr(args, name)
            if value < 1:
                raise ValueError(f"--{name.replace('_', '-')} must be >= 1, got {value}")
        if args.final_eval_episodes < 0:
            raise ValueError(f"--final-eval-episodes must be >= 0, got {args.final_eval_episodes}")
        seeds = train_seeds(args.seed, recipe.n_envs)
        if not args.episode_seconds > 0:
            raise ValueError(f"--episode-seconds must be positive, got {args.episode_seconds}")
    except ValueError as exc:
        _fail(parser, str(exc))
    cfg = {
        "algo": args.algo, "observation": args.observation, "estimator": estimator,
        "vehicle": args.vehicle,
        "roads": roads, "hyperparams_file": source, "hyperparams": entry,
        "timesteps": recipe.n_timesteps, "n_envs": recipe.n_envs, "vec_env": args.vec_env,
        "seed": args.seed, "train_seeds": seeds, "episode_seconds": args.episode_seconds,
        "eval_freq": args.eval_freq,
        "eval_episodes": args.eval_episodes, "checkpoint_freq": args.checkpoint_freq,
        "final_eval_episodes": args.final_eval_episodes, "eval_seed": args.eval_seed,
        "env_kwargs": {"episode_seconds": args.episode_seconds, "actuation": args.actuation,
                       "params_distribution": "default" if args.randomise else None},
    }
    try:
        _check_env_settings(cfg, recipe, Path(source).name)
    except ValueError as exc:
        _fail(parser, str(exc))
    return cfg


def training_env_kwargs(cfg: dict[str, Any], recipe: Recipe) -> dict[str, Any]:
    """``gym.make`` keyword arguments of a run's training and validation envs: the vehicle's
    settings, the run's ``env_kwargs`` and estimator, then the recipe's ``env_kwargs``."""
    extra = dict(cfg["env_kwargs"])
    if cfg.get("estimator") is not None:
        extra.setdefault("estimator", cfg["estimator"])
    return env_kwargs_for(cfg["observation"],
                          **{**vehicle_settings(cfg.get("vehicle", "paper")), **extra,
                             **recipe.env_kwargs})


def _check_env_settings(cfg: dict[str, Any], recipe: Recipe, source: str) -> None:
    """The training env's configuration (the registered id's with
    :func:`training_env_kwargs`), checked whole before any run directory is made (for
    example, a warm-up or an episode that is not a whole number of control steps):
    ValueError naming the setting, and the recipe file when the recipe sets it."""
    settings = {**REGISTERED_KWARGS, **training_env_kwargs(cfg, recipe)}
    try:
        HalfCarConfig(**settings)
    except ValueError as exc:
        if any(k in str(exc) for k in recipe.env_kwargs):
            raise ValueError(f"{source}: env_kwargs: {exc}") from None
        raise


def builder_of(recipe: Recipe) -> Any:
    """The SB3 algorithm class of a recipe."""
    from agents.hyperparams import builder

    return builder(recipe)


def recipe_of(cfg: dict[str, Any]) -> Recipe:
    """The checked recipe of a run configuration."""
    return parse_recipe(cfg["algo"], cfg["hyperparams"],
                        source=f"{Path(cfg['hyperparams_file']).name}[{ENV_ID}]")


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
                    after_eval: Any = None, lines: bool = False) -> list[Any]:
    from stable_baselines3.common.callbacks import BaseCallback, CallbackList, EvalCallback

    class AtomicCheckpoint(BaseCallback):
        """Checkpoint every ``freq`` steps (:func:`save_checkpoint`); keeps the last two."""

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

    class SaveBestNormalisation(BaseCallback):
        """Beside the best model, the observation normalisation it was validated with."""

        def _on_step(self) -> bool:
            save_normalisation(self.model, out / "best_vecnormalize.pkl")
            return True

    class ProgressLines(BaseCallback):
        """A line per validation (the progress report when there is no progress bar)."""

        def __init__(self) -> None:
            super().__init__()
            self._t0 = time.time()
            self.validation: Any = None

        def _on_step(self) -> bool:
            parent = self.validation
            print(f"{self.num_timesteps:>10d} / {cfg['timesteps']} steps, "
                  f"{time.time() - self._t0:6.0f} s: validation return "
                  f"{parent.last_mean_reward:.1f} (best {parent.best_mean_reward:.1f})",
                  flush=True)
            return True

    printer = ProgressLines() if lines else None
    after = [c for c in (printer, after_eval) if c is not None]
    off_policy = cfg["algo"] in ("sac", "td3")
    validation = EvalCallback(eval_env, n_eval_episodes=cfg["eval_episodes"],
                              eval_freq=max(1, cfg["eval_freq"] // cfg["n_envs"]),
                              best_model_save_path=str(out), log_path=str(out / "eval"),
                              deterministic=True, verbose=0,
                              callback_on_new_best=SaveBestNormalisation(),
                              callback_after_eval=CallbackList(after) if after else None)
    if printer is not None:
        printer.validation = validation
    return [AtomicCheckpoint(cfg["checkpoint_freq"], out / "checkpoints", off_policy),
            validation]


def save_normalisation(model: Any, path: Path) -> bool:
    """Write the model's VecNormalize statistics to ``path`` atomically (False: none)."""
    from stable_baselines3.common.vec_env import VecNormalize

    venv = model.get_env()
    while venv is not None and not isinstance(venv, VecNormalize):
        venv = getattr(venv, "venv", None)
    if venv is None:
        return False
    tmp = path.with_name(f".{path.name}.tmp")
    venv.save(tmp)
    tmp.replace(path)
    return True


def save_checkpoint(model: Any, path: Path, replay: bool) -> Path:
    """Write ``ckpt_<steps>_steps.zip`` (+ replay buffer, + normalisation) atomically, the
    model last (a checkpoint whose model file exists is complete); prune to the last two."""
    steps = model.num_timesteps
    path.mkdir(parents=True, exist_ok=True)
    if replay and getattr(model, "replay_buffer", None) is not None:
        tmp = path / f".ckpt_replay_buffer_{steps}_steps.tmp.pkl"
        model.save_replay_buffer(tmp)
        tmp.replace(path / f"ckpt_replay_buffer_{steps}_steps.pkl")
    save_normalisation(model, path / f"ckpt_vecnormalize_{steps}_steps.pkl")
    tmp = path / f".ckpt_{steps}_steps.tmp.zip"
    model.save(tmp)
    final = path / f"ckpt_{steps}_steps.zip"
    tmp.replace(final)
    done = sorted(int(m.group(1)) for f in path.glob("ckpt_*_steps.zip")
                  if (m := _CKPT.match(f.name)))
    for old in done[:-2]:
        for name in (f"ckpt_{old}_steps.zip", f"ckpt_replay_buffer_{old}_steps.pkl",
                     f"ckpt_vecnormalize_{old}_steps.pkl"):
            (path / name).unlink(missing_ok=True)
    return final


def _build_envs(cfg: dict[str, Any], recipe: Recipe, seed_offset: int,
                normalisation: Path | None = None) -> tuple[Any, Any]:
    """The training envs (the recipe's wrappers and normalisation) and the validation env.

    ``normalisation``: VecNormalize statistics to continue from (a resume).
    """
    from stable_baselines3.common.vec_env import (
        DummyVecEnv,
        SubprocVecEnv,
        VecMonitor,
        VecNormalize,
    )

    from agents.vec_env import (
        HalfCarVecEnv,
        VecDropValidityFlags,
        VecMountVelocity,
        VecRoadScaledReward,
    )

    # The recipe's env_kwargs (reward weights, warm-up, estimator) set the training and
    # validation envs; the estimator is also the run's configuration's, which evaluation
    # reads.
    env_kwargs = training_env_kwargs(cfg, recipe)
    n = cfg["n_envs"]
    seeds = train_seeds(cfg["seed"] + seed_offset, n)
    roads = dict(cfg["roads"])
    per_drive = roads.pop("episodes_per_drive")
    draws = RoadDraws.parse(**roads)
    scaled = recipe.wrapper_kwargs(SCALED_REWARD_WRAPPER) is not None
    features = recipe.wrapper_kwargs(FEATURES_WRAPPER) is not None
    no_flags = recipe.wrapper_kwargs(DROP_FLAGS_WRAPPER) is not None
    batched = cfg.get("vec_env", "batched") == "batched"
    if batched:
        venv = VecMonitor(HalfCarVecEnv(n, draws=draws, episodes_per_drive=per_drive,
                                        **env_kwargs))
        if scaled:
            venv = VecRoadScaledReward(venv)
    else:
        factories = [make_env(env_kwargs, draws=draws, episodes_per_drive=per_drive, seed=s,
                              scaled_reward=scaled, features=features, no_flags=no_flags)
                     for s in seeds]
        venv = (SubprocVecEnv(factories) if cfg["vec_env"] == "subproc"
                else DummyVecEnv(factories))
    venv.seed(seeds[0])
    val = validation_seeds(cfg["seed"], cfg["eval_episodes"])
    fixed = [(s, {"road_class": c, "speed": v, "event": e})
             for s, (c, v, e) in zip(val, [_VALIDATION_CELLS[i % len(_VALIDATION_CELLS)]
                                           for i in range(len(val))], strict=True)]
    if cfg.get("vec_env", "batched") == "batched":
        # The validation scores the training reward (scaled inside the monitor); its
        # chain of wrappers is as deep as the training one (SB3 syncs the normalisation
        # level by level).
        eval_env = HalfCarVecEnv(len(fixed), roads=fixed, **env_kwargs)
        eval_env = VecMonitor(VecRoadScaledReward(eval_env) if scaled else eval_env)
        if no_flags:
            venv = VecDropValidityFlags(venv)
            eval_env = VecDropValidityFlags(eval_env)
        if features:
            dt = venv.unwrapped.venv.config.control_dt
            venv = VecMountVelocity(venv, dt)
            eval_env = VecMountVelocity(eval_env, dt)
    else:
        eval_env = DummyVecEnv([make_env(env_kwargs, roads=fixed, scaled_reward=scaled,
                                         features=features, no_flags=no_flags)])
    if recipe.normalize is not None:
        if normalisation is not None and normalisation.exists():
            venv = VecNormalize.load(str(normalisation), venv)
        else:
            venv = VecNormalize(venv, **recipe.normalize)
        eval_env = VecNormalize(eval_env, training=False, norm_reward=False,
                                **{k: v for k, v in recipe.normalize.items()
                                   if k not in ("norm_reward", "gamma")})
    return venv, eval_env


def train(cfg: dict[str, Any], out: Path, resume: bool, progress: bool,
          after_eval: Any = None) -> Any:
    """Build or resume the model and run ``learn``; returns the trained model.

    ``progress``: a progress bar on a terminal, else a line per validation.
    ``after_eval``: an SB3 callback run after each validation (the sweep's reporting).
    """
    import torch

    from agents.hyperparams import builder

    torch.set_num_threads(cfg["torch_threads"])
    recipe = recipe_of(cfg)
    cls = builder(recipe)
    log_path = out / "resume_log.json"
    log = json.loads(log_path.read_text()) if log_path.exists() else []
    ckpt = latest_checkpoint(out) if resume else None
    # After a resume the training envs start on fresh roads (seed offset per resume),
    # still from the training range.
    offset = len(log) * cfg["n_envs"]
    stats = (ckpt[1].with_name(f"ckpt_vecnormalize_{ckpt[0]}_steps.pkl")
             if ckpt is not None else None)
    venv, eval_env = _build_envs(cfg, recipe, seed_offset=offset, normalisation=stats)
    if ckpt is not None:
        steps, path = ckpt
        model = cls.load(path, env=venv, device="cpu", tensorboard_log=str(out / "tb"))
        model.set_random_seed(cfg["seed"] + offset)
        rb = path.with_name(f"ckpt_replay_buffer_{steps}_steps.pkl")
        if cfg["algo"] in ("sac", "td3"):
            model.load_replay_buffer(rb)
        log.append({"resumed_from": steps, "checkpoint": path.name,
                    "time": time.strftime("%Y-%m-%dT%H:%M:%S")})
        write_json_atomic(log_path, log)
    else:
        kwargs = recipe.model_kwargs()
        if recipe.noise is not None:
            import numpy as np
            from stable_baselines3.common.noise import NormalActionNoise

            kwargs["action_noise"] = NormalActionNoise(np.zeros(2), recipe.noise[1] * np.ones(2))
        model = cls(recipe.policy, venv, seed=cfg["seed"], device="cpu", verbose=0,
                    tensorboard_log=str(out / "tb"), **kwargs)
    remaining = cfg["timesteps"] - model.num_timesteps
    bar = progress and sys.stdout.isatty()
    callbacks = _make_callbacks(cfg, out, eval_env, after_eval, lines=progress and not bar)
    if remaining > 0:
        with warnings.catch_warnings():
            # Batched or SubprocVecEnv training with a DummyVecEnv validation env is
            # intended (the validation roads are few); SB3 warns about the differing types.
            warnings.filterwarnings("ignore", message="Training and eval env are not of the same")
            model.learn(total_timesteps=remaining, callback=callbacks,
                        reset_num_timesteps=ckpt is None, progress_bar=bar,
                        tb_log_name=cfg["algo"])
        save_checkpoint(model, out / "checkpoints", cfg["algo"] in ("sac", "td3"))
    venv.close()
    eval_env.close()
    return model


def final_evaluation(out: Path, cfg: dict[str, Any], compare: bool) -> str:
    """Evaluate the trained agent (and the classical controllers and the shipped agents of
    the vehicle's benchmark recipe, every shipped agent for a vehicle without one)."""
    from agents.benchmark import benchmark_recipe
    from agents.evaluate import (
        EVALUATION_BURN_IN_SECONDS,
        Protocol,
        default_controllers,
        evaluate,
        resolve_controllers,
        write_results,
    )

    vehicle = cfg.get("vehicle", "paper")
    env = {k: v for k, v in cfg["env_kwargs"].items()  # the run's actuation and vehicles
           if k in ("actuation", "params_distribution") and v is not None}
    env.update(vehicle_settings(vehicle))
    recipe = benchmark_recipe(vehicle) if env.get("actuation", "active") == "active" else None
    controllers = resolve_controllers(default_controllers(env.get("actuation", "active"),
                                                          vehicle, recipe),
                                      env, vehicle) if compare else {}
    agent = resolve_controllers([str(out)], env, vehicle)
    controllers = {**controllers, **{f"this run ({k})": v for k, v in agent.items()}}
    protocol = Protocol(episodes=cfg["final_eval_episodes"], seed=cfg["eval_seed"],
                        episode_seconds=cfg["episode_seconds"],
                        burn_in_seconds=EVALUATION_BURN_IN_SECONDS, env_kwargs=env,
                        vehicle=vehicle)
    results = evaluate(controllers, protocol)
    cmd = (f"python -m agents.evaluate --controllers {','.join(n for n in controllers)} "
           f"--episodes {protocol.episodes} --seed {protocol.seed}")
    return write_results(results, protocol, out / "eval", command=cmd,
                         benchmark=recipe if compare else None)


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
    normalised = save_normalisation(model, out / "final_vecnormalize.pkl")
    best = out / "best_model.zip"
    use_best = best.exists() and (not normalised or (out / "best_vecnormalize.pkl").exists())
    if normalised:
        src = out / ("best_vecnormalize.pkl" if use_best else "final_vecnormalize.pkl")
        shutil.copyfile(src, out / ".vecnormalize.tmp")
        (out / ".vecnormalize.tmp").replace(out / "vecnormalize.pkl")
    shutil.copyfile(best if use_best else out / "final_model.zip", out / ".model.tmp")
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
