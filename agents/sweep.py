"""Seed and hyperparameter sweeps of train.py, on one machine or a Ray cluster.

``python -m agents.sweep CONFIG --storage DIR [--address auto|HOST:PORT] [--resume]``

CONFIG is a small YAML file (``sweeps/*.yaml``, see ``docs/sweeps.md``)::

    name: seeds                      # optional, a label
    timesteps: 40000                 # the budget of every trial
    grid:                            # train.py options (underscores), each a list of values
      algo: [sac, td3]
      observation: [blind, oracle]
      vehicle: [paper, typical_passenger_car]
      seed: [0, 1, 2]
      algo_kwargs.learning_rate: [0.0003]   # one SB3 argument as a grid axis
    train: {eval_freq: 10000}        # train.py options shared by every trial
    search:                          # optional: a Tune search algorithm instead of the grid
      algorithm: optuna
      metric: mean_reward
      mode: max
      num_samples: 8
      space: {algo_kwargs.learning_rate: {loguniform: [1.0e-4, 1.0e-2]}}
      seed: 0                        # of the sampler's draws (optional, 0)
    resources_per_trial: {cpu: 1}
    max_concurrent_trials: 2
    max_failures: 2                  # restarts of a trial whose worker died

Ray Tune runs the trials; every trial calls :func:`train.run`, the training path of
``python train.py``, and writes a train.py run directory ``DIR/runs/<run>`` (config.json,
versions.json, checkpoints/, model.zip, run.json). At each validation the trial saves a
checkpoint and reports ``timesteps``, ``mean_reward`` and that checkpoint to Tune
(``DIR/tune``), so a trial whose worker is killed restarts from it, continuing its step
count (train.py's resume); a sweep whose driver was killed continues with ``--resume``
(``Tuner.restore``), and a trial whose run already reached its budget is not trained again.

Every input is checked before Ray starts (a trial's options through train.py's own
validation), and the per-trial resources against the cluster before any trial starts.
Paths are made absolute before Ray starts (Ray changes the trials' working directory).

This module imports Ray only inside the functions that need it: ``python -m agents.evaluate
DIR`` evaluates the finished trials of a sweep through :func:`expand_sweeps` without Ray.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import os
import shutil
import socket
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent  # the checkout holding train.py
SPEC_FILE = "sweep.json"
INSTALL_HINT = ('agents.sweep needs Ray Tune: pip install -e ".[cluster]" (from the checkout), '
                'or pip install "ray[tune]==2.60.*" optuna')
TOP_KEYS: dict[str, type | tuple[type, ...]] = {
    "name": str, "timesteps": int, "grid": dict, "train": dict, "search": dict,
    "resources_per_trial": dict, "max_concurrent_trials": int, "max_failures": int}
SEARCH_KEYS: dict[str, type | tuple[type, ...]] = {
    "algorithm": str, "metric": str, "mode": str, "num_samples": int, "space": dict,
    "seed": int}
SEARCH_ALGORITHMS = ("optuna",)
DISTRIBUTIONS = ("uniform", "loguniform", "randint", "choice")
RESOURCE_KEYS = ("cpu", "gpu")
# train.py options the sweep sets itself.
SWEEP_OWNED = ("out", "overwrite", "resume", "no_progress", "timesteps")
METRICS = ("timesteps", "mean_reward", "best_mean_reward")


class SweepError(ValueError):
    """Bad sweep input; the message names what is wrong."""


# ---------------------------------------------------------------------- config
def _train_module() -> Any:
    """train.py of this checkout (imported by absolute path: trials run elsewhere)."""
    if str(ROOT) not in sys.path:
        sys.path.insert(0, str(ROOT))
    import train

    return train


def _option_kinds() -> dict[str, type]:
    """``{option: type}`` of train.py's options (``bool`` for flags)."""
    return {a.dest: bool if a.nargs == 0 else (a.type or str)
            for a in _train_module().build_parser()._actions if a.dest != "help"}


def _type_name(t: type | tuple[type, ...]) -> str:
    return " or ".join(x.__name__ for x in (t if isinstance(t, tuple) else (t,)))


def _check_type(where: str, value: Any, kind: type | tuple[type, ...]) -> None:
    kinds = kind if isinstance(kind, tuple) else (kind,)
    if float in kinds:
        kinds = (*kinds, int)
    ok = isinstance(value, kinds) and not (isinstance(value, bool) and bool not in kinds)
    if not ok:
        raise SweepError(f"{where} must be {_type_name(kind)}, got {value!r}")


def _check_option(where: str, key: str, value: Any, kinds: dict[str, type]) -> None:
    """Type of one train.py option value (``algo_kwargs.X``: any YAML scalar or list)."""
    if key.startswith("algo_kwargs."):
        if isinstance(value, dict):
            raise SweepError(f"{where}: {key} must be a scalar or a list, got {value!r}")
        return
    if key in SWEEP_OWNED:
        raise SweepError(f"{where}: {key!r} is set by the sweep ('timesteps' is the top-level "
                         "budget); remove it")
    if key not in kinds:
        raise SweepError(f"{where}: unknown train.py option {key!r}; allowed: "
                         f"{sorted(k for k in kinds if k not in SWEEP_OWNED)} or algo_kwargs.NAME")
    if key == "net_arch" and isinstance(value, list):
        if not value or not all(isinstance(v, int) and not isinstance(v, bool) for v in value):
            raise SweepError(f"{where}: net_arch must be a list of ints, got {value!r}")
        return
    if key == "algo_kwargs" and isinstance(value, dict):
        return
    _check_type(f"{where}: {key}", value, kinds[key])


def _check_keys(where: str, data: dict, allowed: dict | Sequence[str]) -> None:
    unknown = sorted(set(data) - set(allowed))
    if unknown:
        raise SweepError(f"{where}: unknown key(s) {unknown}; allowed: {sorted(allowed)}")


def parse_spec(data: Any, source: str = "sweep config") -> dict[str, Any]:
    """Check a sweep description (the YAML's content) and fill the defaults.

    Raises
    ------
    SweepError
        Unknown key, wrong type, empty grid, a value train.py rejects; the message names it.
    """
    if not isinstance(data, dict):
        raise SweepError(f"{source} must be a mapping of {sorted(TOP_KEYS)}, got {data!r}")
    _check_keys(source, data, TOP_KEYS)
    for key in ("timesteps", "grid"):
        if key not in data:
            raise SweepError(f"{source}: {key!r} is required")
    for key, kind in TOP_KEYS.items():
        if key in data:
            _check_type(f"{source}: {key}", data[key], kind)
    spec = {"name": data.get("name", "sweep"), "timesteps": data["timesteps"],
            "grid": data["grid"], "train": data.get("train", {}), "search": data.get("search"),
            "resources_per_trial": {"cpu": 1, **data.get("resources_per_trial", {})},
            "max_concurrent_trials": data.get("max_concurrent_trials", 2),
            "max_failures": data.get("max_failures", 2)}
    for key in ("timesteps", "max_concurrent_trials"):
        if spec[key] < 1:
            raise SweepError(f"{source}: {key} must be >= 1, got {spec[key]}")
    if spec["max_failures"] < 0:
        raise SweepError(f"{source}: max_failures must be >= 0, got {spec['max_failures']}")
    res = spec["resources_per_trial"]
    _check_keys(f"{source}: resources_per_trial", res, RESOURCE_KEYS)
    for key, value in res.items():
        _check_type(f"{source}: resources_per_trial.{key}", value, float)
        if value < 0 or (key == "cpu" and value <= 0):
            raise SweepError(f"{source}: resources_per_trial.{key} must be positive, got {value}")
    kinds = _option_kinds()
    if not spec["grid"]:
        raise SweepError(f"{source}: grid is empty; give at least one option with a list of "
                         "values, e.g. grid: {seed: [0, 1]}")
    for key, values in spec["grid"].items():
        if not isinstance(values, list):
            raise SweepError(f"{source}: grid.{key} must be a list of values, got {values!r}")
        if not values:
            raise SweepError(f"{source}: grid.{key} is an empty list; the grid would have no "
                             "trial")
        for v in values:
            _check_option(f"{source}: grid.{key}", key, v, kinds)
    for key, value in spec["train"].items():
        if key in spec["grid"]:
            raise SweepError(f"{source}: {key!r} is both in grid and train")
        _check_option(f"{source}: train", key, value, kinds)
    if spec["search"] is not None:
        spec["search"] = _parse_search(spec["search"], source, kinds)
    for point in _check_points(spec):
        try:
            _train_module().config_from_options(trial_options(spec, point))
        except ValueError as exc:
            raise SweepError(f"{source}: the trial {point} is invalid: {exc}") from None
    return spec


def _parse_search(search: dict, source: str, kinds: dict[str, type]) -> dict[str, Any]:
    where = f"{source}: search"
    _check_keys(where, search, SEARCH_KEYS)
    for key, kind in SEARCH_KEYS.items():
        if key in search:
            _check_type(f"{where}.{key}", search[key], kind)
    out = {"algorithm": "optuna", "metric": "mean_reward", "mode": "max", "num_samples": 8,
           "space": {}, "seed": 0, **search}
    if out["algorithm"] not in SEARCH_ALGORITHMS:
        raise SweepError(f"{where}.algorithm {out['algorithm']!r} is unknown; allowed: "
                         f"{list(SEARCH_ALGORITHMS)}")
    if out["metric"] not in METRICS:
        raise SweepError(f"{where}.metric {out['metric']!r} is unknown; allowed: {list(METRICS)}")
    if out["mode"] not in ("max", "min"):
        raise SweepError(f"{where}.mode must be 'max' or 'min', got {out['mode']!r}")
    if out["num_samples"] < 1:
        raise SweepError(f"{where}.num_samples must be >= 1, got {out['num_samples']}")
    for key, dist in out["space"].items():
        if not (isinstance(dist, dict) and len(dist) == 1 and next(iter(dist)) in DISTRIBUTIONS):
            raise SweepError(f"{where}.space.{key} must be one of "
                             f"{[f'{{{d}: [...]}}' for d in DISTRIBUTIONS]}, got {dist!r}")
        (name, args), = dist.items()
        if not isinstance(args, list) or not args or (name != "choice" and len(args) != 2):
            raise SweepError(f"{where}.space.{key}: {name} needs "
                             f"{'a non-empty list' if name == 'choice' else '[low, high]'}, "
                             f"got {args!r}")
        if name != "choice" and not args[0] < args[1]:
            raise SweepError(f"{where}.space.{key}: {name} needs low < high, got {args!r}")
        for v in args:
            _check_option(f"{where}.space.{key}", key, v, kinds)
    return out


def _check_points(spec: dict[str, Any]) -> list[dict[str, Any]]:
    """The grid's points, plus the search space's first and last values on the first point."""
    points = grid_points(spec)
    space = spec["search"]["space"] if spec["search"] else {}
    for end in (0, -1):
        if space:
            points.append({**points[0], **{k: next(iter(d.values()))[end]
                                           for k, d in space.items()}})
    return points


def grid_points(spec: dict[str, Any]) -> list[dict[str, Any]]:
    """Every combination of the grid's values, in order."""
    keys = list(spec["grid"])
    return [dict(zip(keys, combo, strict=True))
            for combo in itertools.product(*(spec["grid"][k] for k in keys))]


def trial_options(spec: dict[str, Any], point: dict[str, Any]) -> dict[str, Any]:
    """train.py options (for :func:`train.config_from_options`) of one point of the sweep."""
    opts: dict[str, Any] = {}
    extra: dict[str, Any] = {}
    for key, value in {**spec["train"], **point}.items():
        if key.startswith("algo_kwargs."):
            extra[key.split(".", 1)[1]] = value
        else:
            opts[key] = value
    kwargs = opts.get("algo_kwargs", {})
    kwargs = json.loads(kwargs) if isinstance(kwargs, str) else dict(kwargs)
    opts["algo_kwargs"] = json.dumps({**kwargs, **extra})
    if isinstance(opts.get("net_arch"), list):
        opts["net_arch"] = ",".join(str(v) for v in opts["net_arch"])
    opts.setdefault("no_compare", True)
    opts.update(timesteps=spec["timesteps"], no_progress=True)
    return opts


def load_spec(path: str | Path) -> dict[str, Any]:
    """:func:`parse_spec` of a YAML file."""
    import yaml

    path = Path(path)
    if not path.is_file():
        raise SweepError(f"sweep config {path} does not exist")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise SweepError(f"{path} is not valid YAML: {exc}") from None
    return parse_spec(data, source=str(path))


# ---------------------------------------------------------------------- runs on disk
def run_is_finished(run_dir: Path) -> bool:
    """A run whose ``run.json`` reached the ``timesteps`` of its ``config.json``."""
    try:
        cfg = json.loads((run_dir / "config.json").read_text())
        done = json.loads((run_dir / "run.json").read_text())
    except (OSError, ValueError):
        return False
    return done.get("num_timesteps", 0) >= cfg["timesteps"] and (run_dir / "model.zip").exists()


def is_sweep_storage(path: str | Path) -> bool:
    """A ``--storage`` directory of :mod:`agents.sweep`."""
    return (Path(path) / SPEC_FILE).is_file()


def finished_runs(storage: str | Path) -> list[Path]:
    """The run directories of the sweep's finished trials, sorted by name."""
    return sorted(p for p in (Path(storage) / "runs").glob("*") if run_is_finished(p))


def expand_sweeps(names: Sequence[str], vehicle: str = "paper") -> list[str]:
    """Controller names with every sweep storage directory replaced by its finished runs
    trained on ``vehicle`` (the others are named in a note: evaluate them with their
    ``--vehicle``)."""
    out = []
    for name in names:
        if name.strip() and is_sweep_storage(name.strip()):
            runs = finished_runs(name.strip())
            if not runs:
                raise ValueError(f"sweep {name.strip()} has no finished trial yet")
            trained = {r: json.loads((r / "config.json").read_text()).get("vehicle", "paper")
                       for r in runs}
            out += [str(r) for r in runs if trained[r] == vehicle]
            other = sorted(set(trained.values()) - {vehicle})
            if other:
                print(f"note: {name.strip()} also has trials trained on {other}, left out "
                      f"of this evaluation on {vehicle!r}; evaluate them with --vehicle",
                      file=sys.stderr)
        else:
            out.append(name)
    return out


# ---------------------------------------------------------------------- the trial
def _link_into(files: Sequence[Path], dest: Path) -> None:
    for f in files:
        try:
            os.link(f, dest / f.name)
        except OSError:
            shutil.copy2(f, dest / f.name)


def _checkpoint_files(ckpt: Path) -> list[Path]:
    steps = ckpt.name.split("_")[1]
    rb = ckpt.with_name(f"ckpt_replay_buffer_{steps}_steps.pkl")
    return [f for f in (ckpt, rb) if f.exists()]


def _report(metrics: dict[str, Any], ckpt: Path | None) -> None:
    """``tune.report`` with the train.py checkpoint ``ckpt`` (and its replay buffer)."""
    from ray import tune

    if ckpt is None:
        tune.report(metrics)
        return
    with tempfile.TemporaryDirectory(prefix="road_env_ckpt_") as tmp:
        # The run directory's layout (checkpoints/ckpt_*), so train.latest_checkpoint reads it.
        (Path(tmp) / "checkpoints").mkdir()
        _link_into(_checkpoint_files(ckpt), Path(tmp) / "checkpoints")
        tune.report(metrics, checkpoint=tune.Checkpoint.from_directory(tmp))


def _restore_from(checkpoint: Any, run_dir: Path) -> None:
    """Copy Tune's checkpoint into the run's checkpoints/ unless the run has a newer one
    (on the same node it has: train.py checkpoints between validations too)."""
    if checkpoint is None:
        return
    train = _train_module()
    with checkpoint.as_directory() as d:
        theirs, mine = train.latest_checkpoint(Path(d)), train.latest_checkpoint(run_dir)
        if theirs and (mine is None or mine[0] < theirs[0]):
            (run_dir / "checkpoints").mkdir(parents=True, exist_ok=True)
            for f in (Path(d) / "checkpoints").iterdir():
                shutil.copy2(f, run_dir / "checkpoints" / f.name)


def _report_callback(run_dir: Path, replay: bool) -> Any:
    """SB3 callback for EvalCallback's ``callback_after_eval``: checkpoint, then report."""
    from stable_baselines3.common.callbacks import BaseCallback

    train = _train_module()

    class TuneReport(BaseCallback):
        report_seconds = 0.0  # checkpoints and reports of this session (Ray's overhead)

        def _on_step(self) -> bool:
            t0 = time.perf_counter()
            ckpt = train.save_checkpoint(self.model, run_dir / "checkpoints", replay)
            _report({"timesteps": int(self.model.num_timesteps),
                     "mean_reward": float(self.parent.last_mean_reward),
                     "best_mean_reward": float(self.parent.best_mean_reward),
                     "report_seconds": self.report_seconds}, ckpt)
            self.report_seconds += time.perf_counter() - t0
            return True

    return TuneReport()


def run_name(cfg: dict[str, Any], trial_id: str) -> str:
    """``FAMILY-VEHICLE-sSEED-TRIALID``: the run directory of a trial, FAMILY the agent
    family its run will load as (:func:`agents.training.run_family`: the recipe and the
    observation mode, ``ppo_linear-estimated`` for ``hyperparams/ppo_linear.yml``)."""
    from agents.training import run_family

    family = run_family(cfg, f"{cfg['algo']}-{cfg['observation']}")
    return f"{family}-{cfg['vehicle']}-s{cfg['seed']}-{trial_id}"


def _log_session(run_dir: Path, entry: dict[str, Any], new: bool) -> None:
    """Append (``new``) or complete the last entry of ``trial.json``, one per worker session."""
    from agents.training import write_json_atomic

    path = run_dir / "trial.json"
    log = json.loads(path.read_text()) if path.exists() else []
    log = [*log, entry] if new else [*log[:-1], {**log[-1], **entry}]
    write_json_atomic(path, log)


def trial(config: dict[str, Any], spec: dict[str, Any], runs: str) -> None:
    """Tune's function trainable: one train.py run in ``runs/<run_name>``."""
    import ray
    from ray import tune

    train = _train_module()
    ctx = tune.get_context()
    opts = trial_options(spec, config)
    cfg = train.config_from_options(opts)
    run_dir = Path(runs) / run_name(cfg, ctx.get_trial_id())
    if (run_dir / "config.json").exists():
        cfg = json.loads((run_dir / "config.json").read_text())
    else:
        cfg.update(command=f"python -m agents.sweep (trial {ctx.get_trial_name()})",
                   name=run_dir.name, torch_threads=opts.get("torch_threads", 1),
                   sweep={"trial_id": ctx.get_trial_id(), "point": config})
    _restore_from(tune.get_checkpoint(), run_dir)
    ckpt = train.latest_checkpoint(run_dir)
    finished = run_is_finished(run_dir)  # Tune's state may lag behind a killed driver's
    run_dir.mkdir(parents=True, exist_ok=True)
    _log_session(run_dir, {"pid": os.getpid(), "node_id": ray.get_runtime_context().get_node_id(),
                           "host": socket.gethostname(), "time": time.time(),
                           "from_steps": ckpt[0] if ckpt else 0, "trained": not finished},
                 new=True)
    if not finished:
        if ckpt is None:
            train.prepare_run(cfg, run_dir)
        train.run(cfg, run_dir, resume=ckpt is not None, progress=False,
                  compare=not opts["no_compare"],
                  after_eval=_report_callback(run_dir, cfg["algo"] in ("sac", "td3")))
    done = json.loads((run_dir / "run.json").read_text())
    _log_session(run_dir, {"end_time": time.time(), "cpu_seconds": time.process_time()},
                 new=False)
    last = train.latest_checkpoint(run_dir)
    _report({"timesteps": int(done["num_timesteps"]), "done": True, **_last_validation(run_dir)},
            last[1] if last else None)


def _last_validation(run_dir: Path) -> dict[str, float]:
    import numpy as np

    path = run_dir / "eval" / "evaluations.npz"
    if not path.exists():
        return {}
    rewards = np.load(path)["results"].mean(axis=1)
    return {"mean_reward": float(rewards[-1]), "best_mean_reward": float(rewards.max())}


# ---------------------------------------------------------------------- the driver
def _import_ray() -> Any:
    try:
        import ray
        from ray import tune  # noqa: F401
    except ImportError as exc:
        raise SweepError(f"{INSTALL_HINT} ({exc})") from None
    return ray


def _check_address(address: str) -> None:
    if address == "auto":
        return
    host, sep, port = address.rpartition(":")
    if not sep or not port.isdigit():
        raise SweepError(f"--address {address!r} must be 'auto' or HOST:PORT")
    host = host.removeprefix("ray://")
    try:
        socket.create_connection((host, int(port)), timeout=5).close()
    except OSError as exc:
        raise SweepError(f"--address {address}: no Ray cluster reachable there ({exc})") from None


def _check_resources(ray: Any, res: dict[str, float], where: str) -> None:
    nodes = [n["Resources"] for n in ray.nodes() if n.get("Alive")]
    for key, ray_key in (("cpu", "CPU"), ("gpu", "GPU")):
        need = res.get(key, 0)
        best = max((n.get(ray_key, 0) for n in nodes), default=0)
        if need > best:
            raise SweepError(f"resources_per_trial.{key} = {need} but the largest node of "
                             f"{where} has {best:g} {ray_key}; a trial could never start")


def _absolute_pythonpath() -> None:
    """PYTHONPATH of the Ray workers: absolute entries and the checkout first."""
    entries = [str(Path(p).resolve()) for p in os.environ.get("PYTHONPATH", "").split(os.pathsep)
               if p]
    os.environ["PYTHONPATH"] = os.pathsep.join(dict.fromkeys([str(ROOT), *entries]))


def _prepare_storage(storage: Path, spec: dict[str, Any], resume: bool) -> None:
    tune_dir = storage / "tune"
    if resume:
        if not is_sweep_storage(storage) or not tune_dir.is_dir():
            raise SweepError(f"--resume: {storage} holds no sweep to resume")
        stored = json.loads((storage / SPEC_FILE).read_text())["spec"]
        if stored != json.loads(json.dumps(spec)):
            changed = sorted(k for k in spec if stored.get(k) != json.loads(json.dumps(spec[k])))
            raise SweepError(f"--resume: the config differs from the sweep in {storage} in "
                             f"{changed}; resume with the same config or use another --storage")
        return
    if storage.exists() and any(storage.iterdir()):
        what = "another sweep" if is_sweep_storage(storage) else "other files"
        raise SweepError(f"--storage {storage} holds {what}; pass --resume to continue it, or "
                         "choose an empty directory")


def run_sweep(config: str | Path, storage: str | Path, address: str | None = None,
              resume: bool = False, command: str = "") -> Any:
    """Run (or with ``resume`` continue) the sweep of ``config`` in ``storage``.

    Starts a local Ray sized to the machine unless Ray is already initialised (tests) or
    ``address`` names a cluster to join. Returns Tune's ``ResultGrid``.

    Raises
    ------
    SweepError
        Bad input of any kind, before any trial starts.
    """
    ray = _import_ray()
    from ray import tune

    storage = Path(storage).expanduser().resolve()
    config = Path(config).expanduser().resolve()
    spec = load_spec(config)
    _prepare_storage(storage, spec, resume)
    res = spec["resources_per_trial"]
    started = False
    if not ray.is_initialized():
        _absolute_pythonpath()
        if address is None:
            cpus = os.cpu_count() or 1
            if res["cpu"] > cpus:
                raise SweepError(f"resources_per_trial.cpu = {res['cpu']} but this machine "
                                 f"has {cpus} CPUs; a trial could never start")
            ray.init(num_cpus=cpus, include_dashboard=False)
        else:
            _check_address(address)
            try:
                ray.init(address=address)
            except (ConnectionError, RuntimeError) as exc:
                raise SweepError(f"--address {address}: cannot join the Ray cluster "
                                 f"({exc})") from None
        started = True
    try:
        _check_resources(ray, res, "the Ray cluster" if address or not started else
                         "this machine")
        return _fit(tune, spec, storage, resume, command, config)
    finally:
        if started:
            ray.shutdown()


def _fit(tune: Any, spec: dict[str, Any], storage: Path, resume: bool, command: str,
         config: Path) -> Any:
    runs = storage / "runs"
    runs.mkdir(parents=True, exist_ok=True)
    resources = {"cpu": spec["resources_per_trial"]["cpu"],
                 "gpu": spec["resources_per_trial"].get("gpu", 0)}
    trainable = tune.with_resources(tune.with_parameters(trial, spec=spec, runs=str(runs)),
                                    resources)
    if resume:
        tuner = tune.Tuner.restore(str(storage / "tune"), trainable=trainable,
                                   resume_unfinished=True, resume_errored=True)
        return tuner.fit()
    from agents.training import write_json_atomic

    write_json_atomic(storage / SPEC_FILE, {"spec": spec, "config": str(config),
                                            "command": command,
                                            "time": time.strftime("%Y-%m-%dT%H:%M:%S")})
    search = spec["search"]
    tune_config: dict[str, Any] = {"max_concurrent_trials": spec["max_concurrent_trials"]}
    if search:
        from optuna.samplers import TPESampler
        from ray.tune.search.optuna import OptunaSearch

        space = {k: tune.choice(v) for k, v in spec["grid"].items()}
        for key, dist in search["space"].items():
            (name, args), = dist.items()
            space[key] = getattr(tune, name)(args) if name == "choice" else getattr(tune, name)(
                *args)
        sampler = TPESampler(seed=search["seed"])
        tune_config.update(search_alg=OptunaSearch(sampler=sampler), metric=search["metric"],
                           mode=search["mode"], num_samples=search["num_samples"])
    else:
        space = {k: tune.grid_search(v) for k, v in spec["grid"].items()}
    tuner = tune.Tuner(
        trainable, param_space=space, tune_config=tune.TuneConfig(**tune_config),
        run_config=tune.RunConfig(
            name="tune", storage_path=str(storage), verbose=1,
            failure_config=tune.FailureConfig(max_failures=spec["max_failures"]),
            checkpoint_config=tune.CheckpointConfig(num_to_keep=2)))
    return tuner.fit()


def summary(results: Any) -> tuple[str, int]:
    """A table of the trials and the number that failed."""
    lines = [f"{'trial':<28} {'status':<11} {'steps':>8} {'mean_reward':>12}"]
    failed = 0
    for r in results:
        m = r.metrics or {}
        ok = r.error is None and m.get("done")
        failed += not ok
        rew = m.get("mean_reward", math.nan)
        lines.append(f"{m.get('trial_id', '?'):<28} {'done' if ok else 'FAILED':<11} "
                     f"{m.get('timesteps', 0):>8} {rew:>12.2f}")
    return "\n".join(lines), failed


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m agents.sweep",
                                description="Seed and hyperparameter sweeps of train.py on one "
                                            "machine or a Ray cluster (Ray Tune).")
    p.add_argument("config", help="the sweep's YAML file (sweeps/*.yaml)")
    p.add_argument("--storage", required=True,
                   help="directory of the sweep: runs/ (train.py run dirs), tune/ (Ray)")
    p.add_argument("--address", default=None,
                   help="join a running Ray cluster ('auto' or HOST:PORT); default: start a "
                        "local Ray sized to this machine")
    p.add_argument("--resume", action="store_true",
                   help="continue the sweep in --storage (after the driver was killed)")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: 0 when every trial finished, 1 when some failed, 2 on bad input."""
    parser = build_parser()
    args = parser.parse_args(argv)
    argv_list = list(sys.argv[1:] if argv is None else argv)
    try:
        results = run_sweep(args.config, args.storage, address=args.address,
                            resume=args.resume,
                            command="python -m agents.sweep " + " ".join(argv_list))
    except SweepError as exc:
        parser.error(str(exc))
    table, failed = summary(results)
    print(table)
    storage = Path(args.storage).resolve()
    print(f"{len(finished_runs(storage))} finished runs in {storage / 'runs'}; evaluate them "
          f"with: python -m agents.evaluate --controllers {storage}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
