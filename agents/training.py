"""Glue between ``road_env`` and stable-baselines3: seeds, env factories, agents on disk.

Seeds. Every road is drawn from a generator seeded with one integer (``env.reset(seed=s)``
gives the same road as ``numpy.random.default_rng(s)``). The integers are split into three
disjoint ranges, so that training, validation (the EvalCallback during training) and the
evaluation of ``python -m agents.evaluate`` can never share a road seed, by construction:

==============  =========================  ==========================================
use             range                      derived from the user's seed S by
==============  =========================  ==========================================
training        [0, 2**30)                 ``S + rank`` for sub-env ``rank``;
                                           gain tuning: ``SeedSequence([S, 4])``
validation      [2**30, 2**31)             ``SeedSequence([S, 1])`` in that range
evaluation      [2**31, 2**32)             ``SeedSequence([S, 2])`` in that range
==============  =========================  ==========================================

The roads of later training episodes continue the generator of the first one (Gymnasium
resets without a seed), so they too come from a seed of the training range.

Heavy imports (torch, stable-baselines3) happen inside the functions that need them.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from road_env.config import OBSERVATIONS, resolve_observation
from road_env.road import ROAD_CLASSES

__all__ = [
    "ALGOS",
    "OBSERVATIONS",
    "VEHICLES",
    "vehicle_params",
    "vehicle_settings",
    "ACTUATOR_LAG_25MS",
    "TRAIN_SEED_RANGE",
    "VALIDATION_SEED_RANGE",
    "EVALUATION_SEED_RANGE",
    "SPEED_RANGE",
    "train_seeds",
    "validation_seeds",
    "evaluation_seeds",
    "tuning_seeds",
    "parse_road_classes",
    "parse_speeds",
    "parse_events",
    "resolve_estimator",
    "RoadDraws",
    "draws_generator",
    "check_episodes_per_drive",
    "RandomRoadWrapper",
    "road_reward_scale",
    "RoadScaledReward",
    "FixedRoadsWrapper",
    "make_env",
    "env_kwargs_for",
    "run_family",
    "TrainedAgent",
    "load_agent",
    "one_torch_thread",
    "library_versions",
    "write_json_atomic",
    "write_bytes_atomic",
    "write_text_atomic",
]

ALGOS = ("sac", "td3", "ppo")
# OBSERVATIONS (road_env.config): "blind", "oracle", "estimated", and "ica", the estimated
# mode with the paper's ICA.
VEHICLES = ("paper", "typical_passenger_car", "passenger_car_25ms")
"""The benchmark's vehicles (:func:`vehicle_settings`)."""
ACTUATOR_LAG_25MS = 0.025
"""[s] First-order lag of an electro-hydraulic suspension actuator: bandwidth about 6 Hz,
the order of the hydraulic active suspensions in production (e.g. Mercedes ABC, whose
actuator bandwidth is quoted at about 5 Hz)."""
EVENT_NAMES = ("none", "bump", "pothole")
TRAIN_SEED_RANGE = (0, 2**30)
VALIDATION_SEED_RANGE = (2**30, 2**31)
EVALUATION_SEED_RANGE = (2**31, 2**32)
SPEED_RANGE = (1.0, 40.0)  # [m/s] speeds accepted for training and evaluation


# ---------------------------------------------------------------------- seeds
def _check_seed(seed: object) -> int:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative int, got {seed!r}")
    return int(seed)


def train_seeds(seed: int, n_envs: int) -> list[int]:
    """Seeds of the ``n_envs`` training sub-envs: ``seed + rank``, all in the training range.

    Raises
    ------
    ValueError
        If ``seed + n_envs`` leaves ``[0, 2**30)``.
    """
    seed = _check_seed(seed)
    lo, hi = TRAIN_SEED_RANGE
    if seed + n_envs > hi:
        raise ValueError(f"seed must be in [0, {hi - n_envs}] for {n_envs} envs, got {seed}")
    return [seed + i for i in range(n_envs)]


def _range_seeds(seed: int, key: int, n: int, bounds: tuple[int, int]) -> list[int]:
    seed = _check_seed(seed)
    lo, hi = bounds
    state = np.random.SeedSequence([seed, key]).generate_state(max(n, 1), dtype=np.uint64)
    return [int(lo + int(s) % (hi - lo)) for s in state[:n]]


def validation_seeds(seed: int, n: int) -> list[int]:
    """``n`` road seeds of the validation range (EvalCallback during training)."""
    return _range_seeds(seed, 1, n, VALIDATION_SEED_RANGE)


def tuning_seeds(seed: int, n: int) -> list[int]:
    """``n`` road seeds of the *training* range for the gain search of :mod:`agents.tuning`."""
    return _range_seeds(seed, 4, n, TRAIN_SEED_RANGE)


def evaluation_seeds(seed: int, n: int) -> list[int]:
    """``n`` held-out road seeds of the evaluation range (``python -m agents.evaluate``)."""
    return _range_seeds(seed, 2, n, EVALUATION_SEED_RANGE)


# ---------------------------------------------------------------------- input checks
def parse_road_classes(value: str | Sequence[str]) -> list[str]:
    """Road classes from "A,B,C" or a list; ValueError naming the bad value and A-H."""
    items = value.split(",") if isinstance(value, str) else list(value)
    out = []
    for item in items:
        c = str(item).strip().upper()
        if c not in ROAD_CLASSES:
            raise ValueError(
                f"road class {item!r} is not an ISO 8608 class; allowed: {list(ROAD_CLASSES)}")
        out.append(c)
    if not out:
        raise ValueError("at least one road class is needed")
    return out


def parse_speeds(value: str | Sequence[float]) -> tuple[str, list[float]]:
    """Speeds from "10,20,30" (drawn from the list) or "10:30" (uniform in the interval).

    Returns ``("list", speeds)`` or ``("uniform", [lo, hi])``; ValueError for a value outside
    :data:`SPEED_RANGE` or a malformed string.
    """
    lo_ok, hi_ok = SPEED_RANGE
    kind = "list"
    try:
        if isinstance(value, str) and ":" in value:
            lo, hi = (float(v) for v in value.split(":"))
            speeds = [lo, hi]
            kind = "uniform"
            if not lo < hi:
                raise ValueError(f"speed interval {value!r} must have lo < hi")
        else:
            items = value.split(",") if isinstance(value, str) else list(value)
            speeds = [float(v) for v in items]
    except (TypeError, ValueError) as exc:
        if "lo < hi" in str(exc):
            raise
        raise ValueError(
            f"speeds must be a comma list like '10,20,30' or an interval like '10:30' (m/s), "
            f"got {value!r}") from None
    for s in speeds:
        if not (np.isfinite(s) and lo_ok <= s <= hi_ok):
            raise ValueError(f"speed {s!r} m/s is out of range; allowed: [{lo_ok}, {hi_ok}] m/s")
    if not speeds:
        raise ValueError("at least one speed is needed")
    return kind, speeds


def parse_events(value: str | Sequence[str]) -> list[str]:
    """Events from "none,bump,pothole"; ValueError naming the bad value."""
    items = value.split(",") if isinstance(value, str) else list(value)
    out = [str(v).strip() for v in items]
    for v in out:
        if v not in EVENT_NAMES:
            raise ValueError(f"event {v!r} is unknown; allowed: {list(EVENT_NAMES)}")
    return out


def resolve_estimator(observation: str, estimator: str | None = None) -> str | None:
    """The registered name of the road estimator that ``observation`` runs (None for blind
    and oracle; :func:`road_env.config.resolve_observation`), checked to be available.

    Raises
    ------
    ValueError
        Unknown mode, a combination the environment rejects, or an estimator that is not
        registered (lists the available ones).
    """
    if observation not in OBSERVATIONS:
        raise ValueError(f"observation {observation!r} is unknown; allowed: {list(OBSERVATIONS)}")
    _, name = resolve_observation(observation, estimator)
    if name is not None:
        from road_env.estimator import resolve_estimator as factory_of

        factory_of(name)
    return name


def vehicle_settings(name: str) -> dict[str, Any]:
    """Environment settings of a benchmark vehicle of :data:`VEHICLES` (ValueError else).

    * ``"paper"``: the paper's car as printed (1-3 % modal damping), ideal actuators;
    * ``"typical_passenger_car"``: :meth:`road_env.VehicleParams.typical_passenger_car`
      (the paper's masses and stiffnesses, realistic damping), ideal actuators;
    * ``"passenger_car_25ms"``: that car with a first-order actuator lag of
      :data:`ACTUATOR_LAG_25MS` (``actuator_tau``), an electro-hydraulic actuator.
    """
    from road_env.params import VehicleParams

    if name not in VEHICLES:
        raise ValueError(f"vehicle {name!r} is unknown; allowed: {list(VEHICLES)}")
    if name == "paper":
        return {"params": VehicleParams(), "actuator_tau": 0.0}
    tau = ACTUATOR_LAG_25MS if name == "passenger_car_25ms" else 0.0
    return {"params": VehicleParams.typical_passenger_car(), "actuator_tau": tau}


def vehicle_params(name: str) -> Any:
    """The :class:`road_env.VehicleParams` of a vehicle of :data:`VEHICLES`."""
    return vehicle_settings(name)["params"]


# ---------------------------------------------------------------------- wrappers
@dataclass(frozen=True)
class RoadDraws:
    """The training roads' distribution: what a new drive draws.

    The class uniformly from ``classes``, the speed from ``speeds`` (uniformly from the
    list, or uniformly in ``[lo, hi]`` for ``speed_kind="uniform"``), the event from
    ``events``, with the event time uniform in [1, 8] s.
    """

    classes: tuple[str, ...] = ("A",)
    speed_kind: str = "list"
    speeds: tuple[float, ...] = (20.0,)
    events: tuple[str, ...] = ("none",)

    def __post_init__(self) -> None:
        object.__setattr__(self, "classes", tuple(parse_road_classes(list(self.classes))))
        kind, speeds = parse_speeds(
            ":".join(map(str, self.speeds)) if self.speed_kind == "uniform" else
            ",".join(map(str, self.speeds)))
        if kind != self.speed_kind:
            raise ValueError(f"speed_kind must be 'list' or 'uniform' (two speeds), got "
                             f"{self.speed_kind!r} with speeds {self.speeds!r}")
        object.__setattr__(self, "speeds", tuple(speeds))
        object.__setattr__(self, "events", tuple(parse_events(list(self.events))))

    @classmethod
    def parse(cls, classes: str | Sequence[str] = "A", speeds: str | Sequence[float] = "20",
              events: str | Sequence[str] = "none") -> RoadDraws:
        """From train.py's strings: ``"A,C,E"``, ``"10:30"`` (uniform) or ``"10,20"``,
        ``"none,bump"`` (or lists); ValueError naming a bad value."""
        kind, values = parse_speeds(speeds)
        return cls(tuple(parse_road_classes(classes)), kind, tuple(values),
                   tuple(parse_events(events)))

    def as_record(self) -> dict[str, str]:
        """The strings :meth:`parse` takes."""
        sep = ":" if self.speed_kind == "uniform" else ","
        return {"classes": ",".join(self.classes),
                "speeds": sep.join(repr(float(v)) for v in self.speeds),
                "events": ",".join(self.events)}

    def draw(self, rng: np.random.Generator) -> dict[str, Any]:
        """Reset options of one drive, from ``rng``."""
        cls = self.classes[int(rng.integers(len(self.classes)))]
        if self.speed_kind == "uniform":
            speed = float(rng.uniform(self.speeds[0], self.speeds[1]))
        else:
            speed = self.speeds[int(rng.integers(len(self.speeds)))]
        event = self.events[int(rng.integers(len(self.events)))]
        options: dict[str, Any] = {"road_class": cls, "speed": speed, "event": event}
        if event != "none":
            options["event_time"] = float(rng.uniform(1.0, 8.0))
        return options


def draws_generator(seed: int) -> np.random.Generator:
    """The generator of a sub-env's road draws, from its reset seed: independent of the
    road, which the env draws from the seed itself."""
    return np.random.default_rng(np.random.SeedSequence([seed, 3]))


def check_episodes_per_drive(value: object) -> int:
    """``value`` as a positive int; ValueError naming ``episodes_per_drive``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"episodes_per_drive must be an int >= 1, got {value!r}")
    return int(value)


class RandomRoadWrapper(gym.Wrapper):
    """Training roads: every drive draws its road class, speed and event
    (:class:`RoadDraws` of ``classes``, ``speeds`` and ``events``, in :meth:`RoadDraws.parse`'s
    form).

    A drive lasts ``episodes_per_drive`` episodes (the env continues the car and its
    road between them, without a new warm-up), fewer if an episode terminates or the
    drive has a road event (a drive with an event is one episode). The draws come from
    :func:`draws_generator` of the reset seed; each drive draws the settings of the next
    one when it starts, the order :class:`agents.vec_env.HalfCarVecEnv` follows, so that
    its sub-env i equals this wrapper seeded ``seed + i``.
    """

    def __init__(self, env: gym.Env, classes: str | Sequence[str] = "A",
                 speeds: str | Sequence[float] = "20", events: str | Sequence[str] = "none",
                 episodes_per_drive: int = 1, seed: int = 0) -> None:
        super().__init__(env)
        self.roads = RoadDraws.parse(classes, speeds, events)
        self.episodes_per_drive = check_episodes_per_drive(episodes_per_drive)
        self._rng = draws_generator(seed)
        self._current: dict[str, Any] | None = None
        self._next: dict[str, Any] | None = None
        self._episodes = 0
        self._terminated = False

    def draw(self) -> dict[str, Any]:
        """Options of the next drive (advances the draws)."""
        return self.roads.draw(self._rng)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        if seed is not None:
            self._rng = draws_generator(seed)
        new_drive = (seed is not None or self._current is None or self._terminated
                     or options is not None or self._episodes >= self.episodes_per_drive
                     or self._current["event"] != "none")
        self._terminated = False
        if not new_drive:
            self._episodes += 1
            return self.env.reset()
        if seed is not None or self._current is None:
            self._current = self.draw()
        else:
            self._current = self._next
        self._next = self.draw()
        self._episodes = 1
        drawn = dict(self._current)
        if options:
            drawn.update(options)
        return self.env.reset(seed=seed, options=drawn)

    def step(self, action: Any):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._terminated = bool(terminated)
        return obs, reward, terminated, truncated, info


def road_reward_scale(road_class: str, speed: float) -> float:
    """``Gd(n0) v`` of a road over that of class C at 20 m/s.

    The squared responses of a linear car to an ISO 8608 road (seat acceleration,
    deflection, tyre force: every term of the reward) are proportional to the road's
    velocity PSD, ``(2 pi n0)^2 Gd(n0) v``; dividing the reward by this ratio puts drives
    of classes A to E (a factor 256 in ``Gd``) and of 10 to 30 m/s on one scale.
    """
    return ROAD_CLASSES[road_class] / ROAD_CLASSES["C"] * float(speed) / 20.0


class RoadScaledReward(gym.Wrapper):
    """Training reward over :func:`road_reward_scale` of the drive's road (a training
    choice: evaluation always scores the environment's own reward). ``info`` keeps the
    environment's reward as ``reward_unscaled``."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self._scale = 1.0

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        obs, info = self.env.reset(seed=seed, options=options)
        self._scale = road_reward_scale(info["road_class"], info["speed"])
        return obs, info

    def step(self, action: Any):
        obs, reward, terminated, truncated, info = self.env.step(action)
        info["reward_unscaled"] = reward
        return obs, reward / self._scale, terminated, truncated, info


class FixedRoadsWrapper(gym.Wrapper):
    """Cycle through fixed ``(seed, options)`` roads: the same episodes at every evaluation."""

    def __init__(self, env: gym.Env, roads: Sequence[tuple[int, dict[str, Any]]]) -> None:
        super().__init__(env)
        self.roads = list(roads)
        self._i = 0

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        road_seed, road_options = self.roads[self._i % len(self.roads)]
        self._i += 1
        return self.env.reset(seed=road_seed, options=dict(road_options))


def env_kwargs_for(observation: str, episode_seconds: float = 10.0,
                   **extra: Any) -> dict[str, Any]:
    """Keyword arguments of ``gym.make("road_env/HalfCar-v0", ...)`` for a mode (the
    environment resolves the mode's estimator; ``extra`` may name another, ``estimator=``)."""
    resolve_estimator(observation, extra.get("estimator"))
    kwargs: dict[str, Any] = {"observation": observation, "episode_seconds": episode_seconds}
    kwargs.update(extra)
    return kwargs


def make_env(env_kwargs: dict[str, Any], *, roads: Sequence[tuple[int, dict]] | None = None,
             draws: RoadDraws | None = None, episodes_per_drive: int = 1, seed: int = 0,
             monitor: bool = True, scaled_reward: bool = False,
             features: bool = False, no_flags: bool = False) -> Callable[[], gym.Env]:
    """A picklable factory of one wrapped env (for SB3's DummyVecEnv/SubprocVecEnv).

    ``roads`` (fixed ``(seed, options)`` roads) given: :class:`FixedRoadsWrapper`
    (validation); otherwise :class:`RandomRoadWrapper` over ``draws`` (training).
    With ``scaled_reward``, :class:`RoadScaledReward` wraps the training env above SB3's
    ``Monitor`` (which records the environment's reward) and the validation env below it
    (validation scores the training reward). ``monitor``: wrap in ``Monitor``.
    ``no_flags``: :class:`agents.preview_flags.DropValidityFlagsWrapper` above those;
    ``features``: :class:`agents.features.MountVelocityWrapper` outermost.
    """
    return _EnvFactory(dict(env_kwargs), None if roads is None else list(roads),
                       draws or RoadDraws(), check_episodes_per_drive(episodes_per_drive),
                       seed, monitor, scaled_reward, features, no_flags)


class _EnvFactory:
    def __init__(self, env_kwargs, roads, draws, episodes_per_drive, seed, monitor, scaled,
                 features, no_flags):
        self.args = (env_kwargs, roads, draws, episodes_per_drive, seed, monitor, scaled,
                     features, no_flags)

    def __call__(self) -> gym.Env:
        import road_env  # noqa: F401  (registers the env in a subprocess)

        (env_kwargs, roads, draws, episodes_per_drive, seed, monitor, scaled, feats,
         no_flags) = self.args
        env = gym.make("road_env/HalfCar-v0", **env_kwargs)
        if roads is not None:
            env = FixedRoadsWrapper(env, roads)
            # validation scores the training reward: scaled inside the Monitor
            env = RoadScaledReward(env) if scaled else env
        else:
            env = RandomRoadWrapper(env, **draws.as_record(),
                                    episodes_per_drive=episodes_per_drive, seed=seed)
        if monitor:
            from stable_baselines3.common.monitor import Monitor

            env = Monitor(env)
        if scaled and roads is None:
            env = RoadScaledReward(env)
        if no_flags:
            from agents.preview_flags import DropValidityFlagsWrapper

            env = DropValidityFlagsWrapper(env)
        if feats:
            from agents.features import MountVelocityWrapper

            env = MountVelocityWrapper(env)
        return env


# ---------------------------------------------------------------------- agents on disk
_NORMALISATION = {"model.zip": "vecnormalize.pkl", "best_model.zip": "best_vecnormalize.pkl",
                  "final_model.zip": "final_vecnormalize.pkl"}
"""The observation normalisation (SB3 VecNormalize statistics) written beside each model."""


def run_family(config: dict[str, Any], name: str) -> str:
    """``<recipe>-<observation>`` of a train.py run: the recipe its file's name (``ppo`` for
    ``hyperparams/ppo.yml``) when the run used the checkout's file as it is, budget included,
    else ``<recipe>_custom`` (so that runs of other settings are never pooled with the
    recipe's); ``name`` for a config without them."""
    import yaml

    from agents.hyperparams import ENV_ID

    if "observation" not in config or "algo" not in config:
        return name
    if "hyperparams_file" not in config:
        return f"{config['algo']}-{config['observation']}"
    stem = Path(config["hyperparams_file"]).stem
    recipe = Path(__file__).resolve().parent.parent / "hyperparams" / f"{stem}.yml"
    entry = (yaml.safe_load(recipe.read_text()).get(ENV_ID) if recipe.exists() else None)
    same = (entry is not None and config.get("hyperparams") == entry
            and float(config.get("timesteps", entry.get("n_timesteps", 0)))
            == float(entry.get("n_timesteps", 0)))
    return f"{stem if same else stem + '_custom'}-{config['observation']}"


class TrainedAgent:
    """A trained SB3 agent loaded from its directory, with the controllers' interface.

    The directory holds ``model.zip`` (or ``best_model.zip``) and ``config.json`` written
    by ``train.py``, and the observation normalisation the model acts on
    (``vecnormalize.pkl`` beside ``model.zip``) when its recipe normalises; ``observation``
    (the mode), ``estimator`` (the road estimator of the estimated mode, None otherwise) and
    ``preview_steps`` come from the config, and ``predict`` rejects an observation of
    another length with a ValueError; ``actuation`` is the environment's it was trained on.
    A config whose observation is ``"ica"`` must name its estimator (``"estimator"``, as
    train.py writes it): ValueError otherwise. The recipe's policy-side filters run in
    ``predict`` before the normalisation, as in training: the observation without the
    preview's validity flags (:mod:`agents.preview_flags`), then the mount-velocity
    features (:mod:`agents.features`).
    """

    def __init__(self, path: str | Path, model_file: str | None = None) -> None:
        path = Path(path)
        cfg_path = path / "config.json"
        if not cfg_path.exists():
            raise ValueError(f"{path} is not an agent directory: no config.json")
        self.config = json.loads(cfg_path.read_text())
        self.path = path
        env_kwargs = self.config.get("env_kwargs", {})
        observation = self.config["observation"]
        estimator = self.config.get("estimator", env_kwargs.get("estimator"))
        if observation == "ica" and estimator is None:
            raise ValueError(
                f"{cfg_path} says observation 'ica' without an estimator; observation 'ica' "
                f"runs estimator 'paper_ica': add \"estimator\" to the config (an agent trained "
                f"on the wheel_eom_delay preview has observation 'estimated')")
        self.observation, self.estimator = resolve_observation(observation, estimator)
        self.preview_steps = int(env_kwargs.get("preview_steps", 10))
        self.actuation = env_kwargs.get("actuation", "active")
        from agents.controller import obs_dim

        self.obs_dim = obs_dim(self.observation, self.preview_steps, self.actuation)
        candidates = [model_file] if model_file else ["model.zip", "best_model.zip"]
        files = [path / c for c in candidates if (path / c).exists()]
        if not files:
            raise ValueError(f"{path} holds no model file; looked for {candidates}")
        self.model_path = files[0]
        self.name = self.config.get("name", path.name)
        self.family = run_family(self.config, self.name)
        from agents.hyperparams import DROP_FLAGS_WRAPPER, FEATURES_WRAPPER, parse_recipe

        recipe = (parse_recipe(self.config["algo"], self.config["hyperparams"])
                  if "hyperparams" in self.config else None)
        self.features = recipe is not None and recipe.wrapper_kwargs(FEATURES_WRAPPER) is not None
        self.flags: Any = None
        if recipe is not None and recipe.wrapper_kwargs(DROP_FLAGS_WRAPPER) is not None:
            from agents.preview_flags import flag_filter

            self.flags = flag_filter(self.observation, self.preview_steps, self.actuation)
        self.control_dt = float(self.config.get("env_kwargs", {}).get("control_dt", 0.01))
        self._filter: Any = None
        from stable_baselines3 import PPO, SAC, TD3

        cls = {"sac": SAC, "td3": TD3, "ppo": PPO}[self.config["algo"]]
        self.model = cls.load(self.model_path, device="cpu")
        stats = self.model_path.with_name(_NORMALISATION.get(self.model_path.name, ""))
        self.normalisation = None
        if stats.name and stats.is_file():
            import pickle

            with open(stats, "rb") as fh:
                self.normalisation = pickle.load(fh)
            self.normalisation.training = False
        self._mean_action = _mean_action_path(self.model.policy)

    def _deterministic(self, obs: np.ndarray) -> np.ndarray:
        """The deterministic action of SB3's ``predict`` for a Gaussian (or gSDE) actor
        without squashing: the clipped mean of the action distribution, computed without
        building the distribution (the same torch operations on the same inputs)."""
        import torch as th
        from stable_baselines3.common.policies import BaseModel

        policy = self.model.policy
        if policy.training:
            policy.set_training_mode(False)
        obs_tensor, vectorized = policy.obs_to_tensor(obs)
        with th.no_grad():
            features = BaseModel.extract_features(policy, obs_tensor,
                                                  policy.pi_features_extractor)
            mean = policy.action_net(policy.mlp_extractor.forward_actor(features))
        space = policy.action_space
        actions = np.clip(mean.cpu().numpy().reshape((-1, *space.shape)), space.low,
                          space.high)
        return actions if vectorized else actions.squeeze(axis=0)

    def predict(self, observation: np.ndarray, state: Any = None,
                episode_start: np.ndarray | None = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        """SB3 ``predict``, after checking the observation length of the trained mode."""
        obs = np.asarray(observation)
        if obs.shape[-1:] != (self.obs_dim,) or obs.ndim not in (1, 2):
            raise ValueError(
                f"agent {self.name!r} was trained on the {self.observation!r} observation of "
                f"length {self.obs_dim}; got shape {obs.shape}")
        if self.flags is not None:
            obs = self.flags(obs)
        if self.features:
            from agents.features import MountVelocity

            batch = obs[None, :] if obs.ndim == 1 else obs
            if self._filter is None or self._filter.v.shape[0] != batch.shape[0]:
                self._filter = MountVelocity(batch.shape[0], self.control_dt)
            if episode_start is not None:
                self._filter.reset(np.asarray(episode_start, dtype=bool).reshape(-1))
            batch = self._filter.advance(batch)
            obs = batch[0] if obs.ndim == 1 else batch
        if self.normalisation is not None:
            obs = self.normalisation.normalize_obs(obs.astype(np.float32))
        if deterministic and state is None and self._mean_action:
            return self._deterministic(obs), None
        return self.model.predict(obs, state=state, episode_start=episode_start,
                                  deterministic=deterministic)

    def reset(self) -> None:
        """Forget the feature filter's state (the next call starts every member at rest)."""
        self._filter = None


def _mean_action_path(policy: Any) -> bool:
    """Whether ``policy``'s deterministic action is the clipped mean of its actor
    (:meth:`TrainedAgent._deterministic`): an SB3 actor-critic policy with a Box action
    space and a Gaussian or gSDE distribution, unsquashed."""
    from gymnasium import spaces
    from stable_baselines3.common.distributions import (
        DiagGaussianDistribution,
        StateDependentNoiseDistribution,
    )
    from stable_baselines3.common.policies import ActorCriticPolicy

    return (isinstance(policy, ActorCriticPolicy) and isinstance(policy.action_space, spaces.Box)
            and not policy.squash_output
            and isinstance(policy.action_dist,
                           (DiagGaussianDistribution, StateDependentNoiseDistribution)))


def load_agent(path: str | Path) -> TrainedAgent:
    """:class:`TrainedAgent` from a directory written by ``train.py``."""
    return TrainedAgent(path)


def one_torch_thread() -> None:
    """Run torch on one thread, as training does (``torch_threads``), for the policies'
    forward passes of an evaluation: over a batch of a few hundred cars a pass is a small
    matrix product, and torch's thread pool costs more than it shares, several times more
    beside another process (one agent over the evaluation protocol's 135 drives, two
    processes on two cores: 7.5 s on one thread, 21.6 s on two)."""
    import torch

    torch.set_num_threads(1)


# ---------------------------------------------------------------------- files
def library_versions() -> dict[str, str]:
    """Versions of the libraries a result depends on."""
    import importlib.metadata as md
    import platform

    out = {"python": platform.python_version()}
    for name in ("numpy", "scipy", "numba", "gymnasium", "stable-baselines3", "torch",
                 "road_env"):
        try:
            out[name] = md.version(name)
        except md.PackageNotFoundError:
            out[name] = "not installed"
    return out


def write_bytes_atomic(path: str | Path, data: bytes) -> None:
    """Write ``data`` to a temporary file beside ``path``, then ``os.replace`` it (mode 644):
    the file is never half-written, and a failed write leaves no temporary behind."""
    import os
    import tempfile

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_text_atomic(path: str | Path, text: str) -> None:
    """:func:`write_bytes_atomic` of ``text`` encoded as UTF-8."""
    write_bytes_atomic(path, text.encode())


def write_json_atomic(path: str | Path, data: Any) -> None:
    """:func:`write_text_atomic` of ``json.dumps(data, indent=2)``."""
    write_text_atomic(path, json.dumps(data, indent=2, sort_keys=False) + "\n")
