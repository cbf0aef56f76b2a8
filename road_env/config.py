"""The configuration of the half-car environments: :class:`HalfCarConfig`, the one source
of every default (the environments' signatures and docstring tables are tested against or
generated from it), and the settings an episode can take at reset.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from road_env.estimator import RoadEstimator, available_estimators
from road_env.newmark import IntegratorSettings
from road_env.observation import OBSERVATION_MODES, observation_layout
from road_env.params import ParamsDistribution, VehicleParams
from road_env.road import METHODS as ROAD_METHODS
from road_env.road import ROAD_CLASSES
from road_env.validation import (
    check_choice,
    check_finite,
    check_int,
    check_nonnegative,
    check_positive,
)

__all__ = [
    "HalfCarConfig",
    "ACTUATIONS",
    "EVENTS",
    "EVENT_DEFAULTS",
    "MAX_SPEED_BIAS",
    "DEFAULT_ESTIMATOR",
    "ICA_ESTIMATOR",
    "OBSERVATIONS",
    "REGISTERED_MEASUREMENT",
    "REGISTERED_KWARGS",
    "resolve_observation",
    "check_road_class",
    "episode_options",
    "arguments_table",
]

ACTUATIONS = ("active", "semi_active")
"""``"active"``: the action sets two actuator forces; ``"semi_active"``: it sets the
coefficients of two controllable dampers, which can only dissipate energy."""
EVENTS = ("none", "bump", "pothole")
"""Deterministic road events a reset can add (``options={"event": ...}``)."""
EVENT_DEFAULTS = {"event_height": 0.05, "event_length": 0.5, "event_time": 2.0}
"""Reset-option defaults of the events: height (m), length (m), time after t = 0 (s)."""
MAX_SPEED_BIAS = 0.5
"""Largest relative bias of the measured speed (a speed signal off by half is no odometer)."""
DEFAULT_ESTIMATOR = "wheel_eom_delay"
"""The road estimator of ``observation="estimated"`` when ``estimator`` is not given (so of
the registered id): a name of :mod:`road_env.estimator`'s registry, which the estimators
package fills through its entry point."""
ICA_ESTIMATOR = "paper_ica"
"""The estimator that ``observation="ica"`` runs: the paper's independent component
analysis as a streaming estimator (``estimators.paper_ica.PaperICAEstimator``)."""
OBSERVATIONS = (*OBSERVATION_MODES, "ica")
"""What ``observation=`` accepts: the modes of :data:`road_env.observation.OBSERVATION_MODES`
and ``"ica"``, the estimated mode with the estimator :data:`ICA_ESTIMATOR`."""
REGISTERED_MEASUREMENT: dict[str, Any] = {
    "sensor_noise": 1.0, "speed_bias_range": 0.02, "speed_noise": 0.005}
"""The measurement of the registered id, every observation mode alike: the nominal sensor
noise (:data:`road_env.observation.NOMINAL_NOISE`) and an odometry-like measured speed,
biased per drive uniformly within +-2 % and with 0.5 % relative noise per control step (see
``docs/environment.md``, Sensors and their noise)."""
REGISTERED_KWARGS: dict[str, Any] = {
    "observation": "estimated", "warmup_seconds": 10.0, **REGISTERED_MEASUREMENT}
"""What ``road_env/HalfCar-v0`` sets beyond the class defaults: the estimated preview (its
estimator the default, :data:`DEFAULT_ESTIMATOR`), the 10 s passive warm-up drive (every
mode alike) that its estimator needs to be ready, and the measurement of
:data:`REGISTERED_MEASUREMENT`."""


def resolve_observation(observation: object, estimator: object = None
                        ) -> tuple[str, Callable[..., RoadEstimator] | str | None]:
    """``(mode, estimator)`` that ``observation=`` and ``estimator=`` stand for.

    ``"ica"`` is ``("estimated", "paper_ica")``; ``"estimated"`` without an estimator runs
    :data:`DEFAULT_ESTIMATOR`; ``"blind"``, ``"oracle"`` and ``"oracle_rear"`` run none.

    Raises
    ------
    ValueError
        An unknown observation; ``"ica"`` with another estimator than ``"paper_ica"``; an
        estimator for a mode without an estimated preview, which would not run it.
    """
    check_choice("observation", observation, OBSERVATIONS)
    if observation == "ica":
        if estimator not in (None, ICA_ESTIMATOR):
            raise ValueError(
                f"observation='ica' is the estimated preview of the paper's ICA "
                f"(estimator={ICA_ESTIMATOR!r}), got estimator={estimator!r}; for another "
                f"estimator pass observation='estimated'")
        return "estimated", ICA_ESTIMATOR
    if observation == "estimated":
        return "estimated", DEFAULT_ESTIMATOR if estimator is None else estimator
    if estimator is not None:
        raise ValueError(
            f"estimator={estimator!r} runs only with observation='estimated' (or 'ica'); "
            f"observation={observation!r} has no estimated preview")
    return str(observation), None


def check_road_class(value: object) -> str:
    """``value`` as an upper-case ISO 8608 class; ValueError listing the classes."""
    if not isinstance(value, str) or value.upper() not in ROAD_CLASSES:
        raise ValueError(f"road_class must be one of {list(ROAD_CLASSES)}, got {value!r}")
    return value.upper()


def _f(default: Any, doc: str, **kwargs: Any) -> Any:
    """A dataclass field with its description (the docstring tables read it)."""
    if callable(default) and not isinstance(default, str):
        return field(default_factory=default, metadata={"doc": doc}, **kwargs)
    return field(default=default, metadata={"doc": doc}, **kwargs)


@dataclass(frozen=True)
class HalfCarConfig:
    """Validated configuration of the half-car environments (see ``HalfCarEnv``).

    Every field's default and description is the environments' (their docstring table is
    generated from these fields).
    """

    params: VehicleParams = _f(VehicleParams, "vehicle (paper, Table 1)")
    params_distribution: ParamsDistribution | str | None = _f(
        None, "per-drive vehicle draws around params: a ParamsDistribution, \"default\" "
        "(ParamsDistribution.default()) or None")
    road_class: str = _f("A", "ISO 8608 class A-H")
    speed: float = _f(20.0, "forward speed (m/s)")
    road_method: str = _f("white_noise", "road generator, or \"harmonic\"")
    sim_dt: float = _f(1e-3, "Newmark step (s), <= 5 ms")
    control_dt: float = _f(1e-2, "control step (s), a whole multiple of sim_dt")
    episode_seconds: float = _f(10.0, "episode length (s): the env truncates after it")
    observation: str = _f("blind", "\"blind\", \"oracle\", \"estimated\" (preview by the "
                          "estimator), \"oracle_rear\" (the estimated entries, true), or "
                          "\"ica\": \"estimated\" with \"paper_ica\"")
    preview_steps: int = _f(10, "P, preview entries (control steps ahead)")
    sensor_noise: float = _f(0.0, "sensor noise, times the nominal RMS")
    max_force: float = _f(1500.0, "actuator limit (N)")
    actuator_tau: float = _f(0.0, "actuator lag time constant (s), 0 = ideal")
    actuation: str = _f("active", "\"active\" (forces) or \"semi_active\" (damper coefficients)")
    damper_min: float = _f(
        500.0, "semi-active coefficient at action -1 (N s/m), damping ratio 0.07-0.11")
    damper_max: float = _f(
        4000.0, "semi-active coefficient at action +1 (N s/m), damping ratio 0.59-0.88")
    rattle_space: float = _f(0.1, "travel normalisation of the reward (m)")
    bump_stop: float = _f(1.0, "suspension travel that terminates (m)")
    w_comfort: float = _f(1.0, "reward weight")
    w_travel: float = _f(1.0, "reward weight")
    w_tyre_load: float = _f(1.0, "reward weight")
    w_actuator: float = _f(0.01, "reward weight")
    termination_penalty: float = _f(100.0, "reward on a terminating step, negated")
    warmup_seconds: float = _f(0.0, "passive drive before a new drive's first episode (s)")
    continue_drive: bool = _f(True, "episodes after a truncation continue the drive")
    speed_bias_range: float = _f(0.0, "measured speed's per-drive relative bias, +- range")
    speed_noise: float = _f(0.0, "measured speed's relative noise RMS per step")
    integrator: IntegratorSettings = _f(IntegratorSettings, "Newmark 1/2-1/4, Newton tol 1e-10")
    estimator: Callable[..., RoadEstimator] | str | None = _f(
        None, "road estimator of \"estimated\": a registered name or a factory; None: "
        "\"wheel_eom_delay\" (\"paper_ica\" for \"ica\")")

    def __post_init__(self) -> None:
        if not isinstance(self.params, VehicleParams):
            raise TypeError(f"params must be a VehicleParams, got {type(self.params).__name__}")
        if not isinstance(self.integrator, IntegratorSettings):
            raise TypeError(
                f"integrator must be an IntegratorSettings, got {type(self.integrator).__name__}"
            )
        set_ = object.__setattr__
        dist = self.params_distribution
        if isinstance(dist, str):
            check_choice("params_distribution", dist, ("default",))
            set_(self, "params_distribution", ParamsDistribution.default())
        elif dist is not None and not isinstance(dist, ParamsDistribution):
            raise TypeError(f"params_distribution must be a ParamsDistribution, \"default\" "
                            f"or None, got {dist!r}")
        set_(self, "road_class", check_road_class(self.road_class))
        set_(self, "road_method", check_choice("road_method", self.road_method, ROAD_METHODS))
        mode, estimator = resolve_observation(self.observation, self.estimator)
        set_(self, "observation", mode)
        set_(self, "estimator", estimator)
        set_(self, "actuation", check_choice("actuation", self.actuation, ACTUATIONS))
        for name in ("speed", "sim_dt", "control_dt", "episode_seconds", "max_force",
                     "rattle_space", "bump_stop", "damper_min", "damper_max"):
            set_(self, name, check_positive(name, getattr(self, name)))
        for name in ("sensor_noise", "actuator_tau", "w_comfort", "w_travel", "w_tyre_load",
                     "w_actuator", "termination_penalty", "warmup_seconds", "speed_noise"):
            set_(self, name, check_nonnegative(name, getattr(self, name)))
        if self.damper_min > self.damper_max:
            raise ValueError(f"damper_min must be <= damper_max, got damper_min="
                             f"{self.damper_min!r} and damper_max={self.damper_max!r} (N s/m)")
        set_(self, "preview_steps", check_int("preview_steps", self.preview_steps, 1))
        set_(self, "speed_bias_range", check_nonnegative("speed_bias_range",
                                                         self.speed_bias_range))
        if self.speed_bias_range >= MAX_SPEED_BIAS:
            raise ValueError(f"speed_bias_range must be < {MAX_SPEED_BIAS}, got "
                             f"{self.speed_bias_range!r}")
        if not isinstance(self.continue_drive, bool | np.bool_):
            raise TypeError(f"continue_drive must be a bool, got {self.continue_drive!r}")
        set_(self, "continue_drive", bool(self.continue_drive))
        ratio = self.control_dt / self.sim_dt
        if abs(ratio - round(ratio)) > 1e-9 * ratio or round(ratio) < 1:
            raise ValueError(
                f"control_dt must be a whole multiple of sim_dt, got control_dt="
                f"{self.control_dt!r} and sim_dt={self.sim_dt!r} (ratio {ratio:.6g})"
            )
        steps = self.episode_seconds / self.control_dt
        if abs(steps - round(steps)) > 1e-9 * steps or round(steps) < 1:
            raise ValueError(
                f"episode_seconds must be a whole multiple of control_dt, got "
                f"episode_seconds={self.episode_seconds!r} and control_dt={self.control_dt!r}"
            )
        warm = self.warmup_seconds / self.control_dt
        if abs(warm - round(warm)) > 1e-9 * max(warm, 1.0):
            raise ValueError(
                f"warmup_seconds must be a whole multiple of control_dt, got warmup_seconds="
                f"{self.warmup_seconds!r} and control_dt={self.control_dt!r}"
            )
        if self.sim_dt > 5e-3:
            raise ValueError(
                f"sim_dt must be <= 0.005 s (the Wk comfort filter and the road's contact-patch "
                f"band need it), got {self.sim_dt!r}"
            )
        est = self.estimator
        if isinstance(est, str):
            if est not in available_estimators():
                raise ValueError(
                    f"unknown estimator {est!r}; available: {available_estimators()}")
        elif est is not None and not callable(est):
            raise TypeError(
                f"estimator must be a registered name, a callable factory or None, got {est!r}")

    @property
    def substeps(self) -> int:
        """Newmark steps per control step."""
        return round(self.control_dt / self.sim_dt)

    @property
    def episode_steps(self) -> int:
        """Control steps per episode."""
        return round(self.episode_seconds / self.control_dt)

    @property
    def warmup_steps(self) -> int:
        """Control steps of the passive warm-up drive before a new drive's first episode."""
        return round(self.warmup_seconds / self.control_dt)

    @property
    def obs_dim(self) -> int:
        """Length of the observation (:func:`road_env.observation.observation_layout`)."""
        return len(observation_layout(self.observation, self.preview_steps, self.actuation))


def episode_options(config: HalfCarConfig, options: dict | None) -> dict:
    """Validate reset ``options``; returns the new drive's settings: ``road_class``,
    ``speed``, ``event`` (with ``event_height``, ``event_length``, ``event_time``) and
    ``speed_bias`` (None: drawn within ``speed_bias_range``)."""
    c = config
    out = {"road_class": c.road_class, "speed": c.speed, "event": "none",
           "speed_bias": None, **EVENT_DEFAULTS}
    if options is None:
        return out
    if not isinstance(options, dict):
        raise TypeError(f"options must be a dict or None, got {type(options).__name__}")
    allowed = set(out)
    for key, value in options.items():
        if key not in allowed:
            raise ValueError(f"unknown reset option {key!r}; allowed: {sorted(allowed)}")
        if key == "road_class":
            out[key] = check_road_class(value)
        elif key == "event":
            out[key] = check_choice("event", value, EVENTS)
        elif key == "event_time":
            out[key] = check_nonnegative(key, value)
        elif key == "speed_bias":
            out[key] = check_finite(key, value)
            if abs(out[key]) >= MAX_SPEED_BIAS:
                raise ValueError(f"speed_bias must be within +-{MAX_SPEED_BIAS}, got {value!r}")
        else:
            out[key] = check_positive(key, value)
    return out


def _show(value: Any) -> str:
    if isinstance(value, VehicleParams):
        return "VehicleParams()"
    if isinstance(value, IntegratorSettings):
        return "IntegratorSettings()"
    return repr(value)


def arguments_table() -> str:
    """The Arguments table of the environments' docstring, from the fields of
    :class:`HalfCarConfig` and :data:`REGISTERED_KWARGS`."""
    rows = ["| Parameter | Default | Registered id | Description |",
            "|---|---|---|---|"]
    for f in dataclasses.fields(HalfCarConfig):
        default = f.default_factory() if f.default is dataclasses.MISSING else f.default
        reg = _show(REGISTERED_KWARGS[f.name]) if f.name in REGISTERED_KWARGS else ""
        rows.append(f"| {f.name} | {_show(default)} | {reg} | {f.metadata['doc']} |")
    rows.append("| render_mode | None | | \"rgb_array\" or None |")
    return "\n".join(rows)
