"""Training recipes in rl-zoo3's hyperparameter format: reading and checking them.

A recipe file (``hyperparams/ppo.yml`` and its siblings) maps an environment id to its
settings, as rl-zoo3 writes them::

    road_env/HalfCar-v0:
      n_envs: 64
      n_timesteps: !!float 2e6
      policy: MlpPolicy
      normalize: "{'norm_obs': True, 'norm_reward': True, 'gamma': 0.995}"
      env_wrapper:
        - agents.training.RandomRoadWrapper:
            classes: A,B,C,D,E
            speeds: "10:30"
      env_kwargs:
        w_travel: 0.2
      policy_kwargs: "dict(log_std_init=-2.0, net_arch=[64, 64], squash_output=True)"
      gamma: 0.995
      ...

``env_kwargs`` (rl-zoo3 passes them to ``gym.make``) may set only the reward's weights,
the warm-up drive and the road estimator of the estimated preview
(:data:`TRAINING_ENV_KEYS`): training choices, as the wrappers are.

``python -m rl_zoo3.train --algo ppo --env road_env/HalfCar-v0 --gym-packages road_env
--conf-file hyperparams/ppo.yml`` reads the same file. :func:`load_recipe` checks every
key, type and range before any training starts and returns a :class:`Recipe`.
"""

from __future__ import annotations

import ast
import inspect
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = ["ENV_ID", "Recipe", "load_recipe", "parse_recipe", "KNOWN_WRAPPERS", "ROADS_WRAPPER",
           "SCALED_REWARD_WRAPPER", "FEATURES_WRAPPER", "DROP_FLAGS_WRAPPER",
           "TRAINING_ENV_KEYS"]

ENV_ID = "road_env/HalfCar-v0"
ROADS_WRAPPER = "agents.training.RandomRoadWrapper"
SCALED_REWARD_WRAPPER = "agents.training.RoadScaledReward"
FEATURES_WRAPPER = "agents.features.MountVelocityWrapper"
DROP_FLAGS_WRAPPER = "agents.preview_flags.DropValidityFlagsWrapper"
KNOWN_WRAPPERS = (ROADS_WRAPPER, SCALED_REWARD_WRAPPER, DROP_FLAGS_WRAPPER,
                  FEATURES_WRAPPER)
"""The ``env_wrapper`` entries train.py knows (it runs their batched equivalents)."""

_ZOO_KEYS = ("n_envs", "n_timesteps", "policy", "normalize", "policy_kwargs", "env_wrapper",
             "env_kwargs", "noise_type", "noise_std")
_NOT_ALGO = {"self", "policy", "env", "verbose", "seed", "device", "tensorboard_log",
             "_init_setup_model", "policy_kwargs", "action_noise", "replay_buffer_class",
             "replay_buffer_kwargs", "rollout_buffer_class", "rollout_buffer_kwargs",
             "stats_window_size", "supported_action_spaces", "monitor_wrapper"}
_NORMALIZE_KEYS = {"norm_obs": bool, "norm_reward": bool, "gamma": float, "clip_obs": float,
                   "clip_reward": float, "epsilon": float}
_POLICY_KEYS = {"net_arch": (list, dict), "log_std_init": float, "squash_output": bool,
                "ortho_init": bool, "use_expln": bool, "full_std": bool,
                "activation_fn": type, "n_critics": int, "share_features_extractor": bool}
TRAINING_ENV_KEYS = {"w_comfort": float, "w_travel": float, "w_tyre_load": float,
                     "w_actuator": float, "termination_penalty": float,
                     "warmup_seconds": float, "estimator": str}
"""The ``env_kwargs`` a recipe may set: of the training and validation envs
(:class:`road_env.config.HalfCarConfig`), the reward's weights and ``warmup_seconds``, the
passive drive before each drive's first episode (0: every drive starts from rest, so
that the agent also meets the estimated preview before the estimator is ready); and
``estimator``, a registered road estimator
(:func:`road_env.estimator.available_estimators`) of the estimated preview, which the
agent then reads in training and in evaluation alike. The vehicle, the observation and the
episode come from train.py's options; evaluation always scores the environment's own
reward, from its own start (:class:`agents.evaluate.Protocol`)."""
_ACTIVATIONS = ("ReLU", "Tanh", "ELU", "LeakyReLU", "SiLU")
# (low, high, low_open, high_open) per algorithm argument
_RANGES: dict[str, tuple[float, float, bool, bool]] = {
    "gamma": (0.0, 1.0, True, False), "gae_lambda": (0.0, 1.0, False, False),
    "learning_rate": (0.0, float("inf"), True, True), "clip_range": (0.0, 1.0, True, False),
    "ent_coef": (0.0, float("inf"), False, True), "vf_coef": (0.0, float("inf"), False, True),
    "max_grad_norm": (0.0, float("inf"), True, True), "n_steps": (1, float("inf"), False, True),
    "batch_size": (1, float("inf"), False, True), "n_epochs": (1, float("inf"), False, True),
    "buffer_size": (1, float("inf"), False, True),
    "learning_starts": (0, float("inf"), False, True), "tau": (0.0, 1.0, True, False),
    "sde_sample_freq": (-1, float("inf"), False, True),
    "policy_delay": (1, float("inf"), False, True),
    "target_policy_noise": (0.0, float("inf"), False, True),
    "target_noise_clip": (0.0, float("inf"), False, True),
    "target_kl": (0.0, float("inf"), True, True),
}


@dataclass(frozen=True)
class Recipe:
    """A checked recipe: what train.py builds the model and its environments from."""

    algo: str
    n_envs: int
    n_timesteps: int
    policy: str = "MlpPolicy"
    normalize: dict[str, Any] | None = None
    policy_kwargs: dict[str, Any] = field(default_factory=dict)
    env_wrappers: tuple[tuple[str, dict[str, Any]], ...] = ()
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    algo_kwargs: dict[str, Any] = field(default_factory=dict)
    noise: tuple[str, float] | None = None
    source: str = ""

    def wrapper_kwargs(self, name: str) -> dict[str, Any] | None:
        """The kwargs of the ``env_wrapper`` entry ``name`` (a KNOWN_WRAPPERS path), or
        None if the recipe has none."""
        for path, kwargs in self.env_wrappers:
            if path == name:
                return kwargs
        return None

    def model_kwargs(self) -> dict[str, Any]:
        """Keyword arguments of the SB3 algorithm (schedules and noise built)."""
        kwargs = dict(self.algo_kwargs)
        lr = kwargs.get("learning_rate")
        if isinstance(lr, str):
            start = float(lr[4:])
            kwargs["learning_rate"] = _Linear(start)
        kwargs["policy_kwargs"] = dict(self.policy_kwargs)
        return kwargs

    def as_record(self) -> dict[str, Any]:
        """JSON-able form (config.json)."""
        pk = {k: (f"nn.{v.__name__}" if isinstance(v, type) else v)
              for k, v in self.policy_kwargs.items()}
        return {"algo": self.algo, "n_envs": self.n_envs, "n_timesteps": self.n_timesteps,
                "policy": self.policy, "normalize": self.normalize, "policy_kwargs": pk,
                "env_wrapper": [{p: k} for p, k in self.env_wrappers],
                "env_kwargs": self.env_kwargs,
                "algo_kwargs": self.algo_kwargs,
                "noise": list(self.noise) if self.noise else None, "source": self.source}


class _Linear:
    """rl-zoo3's ``lin_<value>`` schedule: ``value * progress_remaining``."""

    def __init__(self, start: float) -> None:
        self.start = start

    def __call__(self, progress_remaining: float) -> float:
        return self.start * progress_remaining


def _algo_class(algo: str) -> type:
    from stable_baselines3 import PPO, SAC, TD3

    classes = {"ppo": PPO, "sac": SAC, "td3": TD3}
    if algo not in classes:
        raise ValueError(f"algo {algo!r} is unknown; allowed: {list(classes)}")
    return classes[algo]


def _where(source: str, key: str) -> str:
    return f"{source}: {key}" if source else key


def _literal(text: Any, key: str, source: str) -> Any:
    """A Python literal or ``dict(k=literal, ...)`` given as a string (rl-zoo3's form);
    ``nn.<Activation>`` names are allowed as values."""
    if not isinstance(text, str):
        return text
    try:
        node = ast.parse(text, mode="eval").body
    except SyntaxError:
        raise ValueError(f"{_where(source, key)} = {text!r} is not a Python literal or "
                         "dict(...) expression") from None

    def value(n: ast.AST) -> Any:
        if isinstance(n, ast.Attribute) and isinstance(n.value, ast.Name) \
                and n.value.id == "nn":
            if n.attr not in _ACTIVATIONS:
                raise ValueError(f"{_where(source, key)}: nn.{n.attr} is not allowed; "
                                 f"allowed: {['nn.' + a for a in _ACTIVATIONS]}")
            import torch.nn as nn

            return getattr(nn, n.attr)
        if isinstance(n, ast.Call) and isinstance(n.func, ast.Name) and n.func.id == "dict" \
                and not n.args:
            return {kw.arg: value(kw.value) for kw in n.keywords}
        if isinstance(n, ast.Dict):
            return {value(k): value(v) for k, v in zip(n.keys, n.values, strict=True)}
        if isinstance(n, ast.List):
            return [value(e) for e in n.elts]
        try:
            return ast.literal_eval(n)
        except ValueError:
            raise ValueError(f"{_where(source, key)} = {text!r}: only literals, dict(...) "
                             "and nn.<Activation> are allowed") from None

    return value(node)


def _check_type(key: str, value: Any, expected: type | tuple[type, ...], source: str) -> Any:
    if expected is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if expected is type:
        if not isinstance(value, type):
            raise ValueError(f"{_where(source, key)} must be nn.<Activation>, got {value!r}")
        return value
    if (expected is int and isinstance(value, bool)) or not isinstance(value, expected):
        names = (expected.__name__ if isinstance(expected, type)
                 else " or ".join(t.__name__ for t in expected))
        raise ValueError(f"{_where(source, key)} must be {names}, got {value!r}")
    return value


def _check_range(key: str, value: Any, source: str) -> None:
    if key not in _RANGES or value is None or isinstance(value, str):
        return
    lo, hi, lo_open, hi_open = _RANGES[key]
    bad = value < lo or value > hi or (lo_open and value == lo) or (hi_open and value == hi)
    if bad:
        interval = f"{'(' if lo_open else '['}{lo}, {hi}{')' if hi_open else ']'}"
        raise ValueError(f"{_where(source, key)} = {value!r} is out of range; allowed: "
                         f"{interval}")


def _algo_arguments(cls: type) -> dict[str, Any]:
    """``{argument: default}`` of the algorithm's constructor that a recipe may set."""
    sig = inspect.signature(cls.__init__)
    return {n: p.default for n, p in sig.parameters.items() if n not in _NOT_ALGO}


def _check_algo_value(key: str, value: Any, default: Any, source: str) -> Any:
    if key == "learning_rate" and isinstance(value, str):
        if not value.startswith("lin_"):
            raise ValueError(f"{_where(source, key)} = {value!r}: a number or 'lin_<number>'")
        try:
            start = float(value[4:])
        except ValueError:
            raise ValueError(f"{_where(source, key)} = {value!r}: a number or "
                             "'lin_<number>'") from None
        _check_range(key, start, source)
        return value
    if key == "train_freq":
        ok = (isinstance(value, int) and not isinstance(value, bool) and value >= 1) or (
            isinstance(value, list) and len(value) == 2 and isinstance(value[0], int)
            and value[0] >= 1 and value[1] in ("step", "episode"))
        if not ok:
            raise ValueError(f"{_where(source, key)} = {value!r}: an int >= 1 or "
                             "[int, 'step' | 'episode']")
        return tuple(value) if isinstance(value, list) else value
    if key == "gradient_steps":
        if isinstance(value, bool) or not isinstance(value, int) or (value < 1 and value != -1):
            raise ValueError(f"{_where(source, key)} = {value!r}: an int >= 1, or -1")
        return value
    if key in ("ent_coef",) and isinstance(value, str):
        if not value.startswith("auto"):
            raise ValueError(f"{_where(source, key)} = {value!r}: a number or 'auto[_<init>]'")
        return value
    if isinstance(default, bool):
        value = _check_type(key, value, bool, source)
    elif isinstance(default, int) and key not in ("learning_rate",):
        value = _check_type(key, value, int, source)
    elif isinstance(default, float) or key == "learning_rate":
        value = _check_type(key, value, float, source)
    elif default is None and key == "target_kl" and value is not None:
        value = _check_type(key, value, float, source)
    elif key == "clip_range":
        value = _check_type(key, value, float, source)
    _check_range(key, value, source)
    return value


def _check_mapping(name: str, value: Any, kinds: dict[str, Any], source: str,
                   what: str) -> dict[str, Any]:
    """``value`` as a dict of known keys of checked types (ValueError naming the key)."""
    if not isinstance(value, dict):
        raise ValueError(f"{_where(source, name)} must be {what}, got {value!r}")
    out = {}
    for k, v in value.items():
        if k not in kinds:
            raise ValueError(f"{_where(source, name)}: unknown key {k!r}; allowed: "
                             f"{sorted(kinds)}")
        out[k] = _check_type(f"{name}.{k}", v, kinds[k], source)
    return out


def parse_recipe(algo: str, entry: dict[str, Any], source: str = "") -> Recipe:
    """Check one environment's entry of a recipe file and return it as a :class:`Recipe`.

    Raises
    ------
    ValueError
        An unknown key, a wrong type or an out-of-range value, naming the key, the value
        and what is allowed.
    """
    cls = _algo_class(algo)
    if not isinstance(entry, dict):
        raise ValueError(f"{source or 'recipe'} must map keys to values, got {entry!r}")
    arguments = _algo_arguments(cls)
    allowed = sorted(set(_ZOO_KEYS) | set(arguments))
    unknown = sorted(set(entry) - set(allowed))
    if unknown:
        raise ValueError(f"{_where(source, unknown[0])}: unknown key for {algo}; "
                         f"allowed: {allowed}")
    n_envs = entry.get("n_envs", 1)
    if isinstance(n_envs, bool) or not isinstance(n_envs, int) or n_envs < 1:
        raise ValueError(f"{_where(source, 'n_envs')} must be an int >= 1, got {n_envs!r}")
    steps = entry.get("n_timesteps", 1_000_000)
    if isinstance(steps, bool) or not isinstance(steps, int | float) or steps < 1 \
            or steps != int(steps):
        raise ValueError(f"{_where(source, 'n_timesteps')} must be a whole number >= 1, "
                         f"got {steps!r}")
    policy = entry.get("policy", "MlpPolicy")
    if policy != "MlpPolicy":
        raise ValueError(f"{_where(source, 'policy')} = {policy!r}; allowed: ['MlpPolicy']")
    normalize = _literal(entry.get("normalize", False), "normalize", source)
    if normalize is True:
        normalize = {}
    if normalize is False:
        normalize = None
    if normalize is not None:
        normalize = _check_mapping("normalize", normalize, _NORMALIZE_KEYS, source,
                                   "a bool or a dict")
        if "gamma" in normalize:
            _check_range("gamma", normalize["gamma"], source)
    policy_kwargs = _literal(entry.get("policy_kwargs", {}), "policy_kwargs", source)
    policy_kwargs = _check_mapping("policy_kwargs", policy_kwargs, _POLICY_KEYS, source,
                                   "a dict")
    net = policy_kwargs.get("net_arch")
    sizes = (net if isinstance(net, list) else
             [s for part in (net or {}).values() for s in part] if isinstance(net, dict) else [])
    if any(isinstance(s, bool) or not isinstance(s, int) or s < 1 for s in sizes):
        raise ValueError(f"{_where(source, 'policy_kwargs.net_arch')} must hold ints >= 1, "
                         f"got {net!r}")
    wrappers = []
    raw = entry.get("env_wrapper", [])
    for item in [raw] if isinstance(raw, str | dict) else list(raw):
        path, kwargs = (item, {}) if isinstance(item, str) else (
            next(iter(item.items())) if isinstance(item, dict) and len(item) == 1
            else (None, None))
        if path not in KNOWN_WRAPPERS or not isinstance(kwargs, dict | type(None)):
            raise ValueError(f"{_where(source, 'env_wrapper')}: {item!r} is not allowed; "
                             f"allowed: {list(KNOWN_WRAPPERS)} (optionally with a dict of "
                             "keyword arguments)")
        if path == DROP_FLAGS_WRAPPER and kwargs:
            raise ValueError(f"{_where(source, 'env_wrapper')}: {path} takes no arguments, "
                             f"got {kwargs!r}")
        if any(path == p for p, _ in wrappers):
            raise ValueError(f"{_where(source, 'env_wrapper')}: {path} is listed twice; "
                             "each wrapper may appear once")
        wrappers.append((path, dict(kwargs or {})))
    order = [p for p, _ in wrappers]
    if DROP_FLAGS_WRAPPER in order and FEATURES_WRAPPER in order and (
            order.index(DROP_FLAGS_WRAPPER) > order.index(FEATURES_WRAPPER)):
        raise ValueError(f"{_where(source, 'env_wrapper')}: {DROP_FLAGS_WRAPPER} must come "
                         f"before {FEATURES_WRAPPER} (it reads the environment's own "
                         "observation)")
    env_kwargs = _check_mapping("env_kwargs",
                                _literal(entry.get("env_kwargs", {}), "env_kwargs", source),
                                TRAINING_ENV_KEYS, source, "a dict")
    if "estimator" in env_kwargs:
        from road_env.estimator import available_estimators

        if env_kwargs["estimator"] not in available_estimators():
            raise ValueError(f"{_where(source, 'env_kwargs.estimator')} = "
                             f"{env_kwargs['estimator']!r} is not a registered estimator; "
                             f"allowed: {available_estimators()}")
    for k, v in env_kwargs.items():
        if k != "estimator" and not (math.isfinite(v) and v >= 0.0):
            raise ValueError(f"{_where(source, 'env_kwargs.' + k)} = {v!r} is out of range; "
                             "allowed: a finite number >= 0")
    noise = None
    if "noise_type" in entry or "noise_std" in entry:
        kind = entry.get("noise_type", "normal")
        if kind != "normal":
            raise ValueError(f"{_where(source, 'noise_type')} = {kind!r}; allowed: ['normal']")
        std = _check_type("noise_std", entry.get("noise_std", 0.1), float, source)
        if not std > 0:
            raise ValueError(f"{_where(source, 'noise_std')} must be > 0, got {std!r}")
        noise = (kind, std)
    algo_kwargs = {k: _check_algo_value(k, v, arguments[k], source)
                   for k, v in entry.items() if k in arguments}
    return Recipe(algo=algo, n_envs=n_envs, n_timesteps=int(steps), policy=policy,
                  normalize=normalize, policy_kwargs=policy_kwargs,
                  env_wrappers=tuple(wrappers), env_kwargs=env_kwargs,
                  algo_kwargs=algo_kwargs, noise=noise,
                  source=source)


def load_recipe(path: str | Path, algo: str, env_id: str = ENV_ID) -> Recipe:
    """The recipe of ``env_id`` in the rl-zoo3 file ``path``, checked (ValueError)."""
    import yaml

    path = Path(path)
    if not path.is_file():
        raise ValueError(f"hyperparameter file {str(path)!r} does not exist")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ValueError(f"hyperparameter file {str(path)!r} is not YAML: {exc}") from None
    if not isinstance(data, dict) or env_id not in data:
        keys = sorted(data) if isinstance(data, dict) else []
        raise ValueError(f"hyperparameter file {str(path)!r} has no entry {env_id!r}; "
                         f"it has {keys}")
    return parse_recipe(algo, data[env_id], source=f"{path.name}[{env_id}]")


def builder(recipe: Recipe) -> Callable[..., Any]:
    """The SB3 algorithm class of the recipe."""
    return _algo_class(recipe.algo)
