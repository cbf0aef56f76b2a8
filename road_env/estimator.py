"""The plug-in point of the estimated road preview: the :class:`RoadEstimator` protocol and
the registry of estimators by name.

``road_env`` implements no estimator and imports none. Packages offer estimators through
the entry-point group :data:`ENTRY_POINT_GROUP` (this project's ``estimators`` package does
so in ``pyproject.toml``: ``"wheel_eom_delay"``, the default of ``observation="estimated"``,
``"wheel_eom_delay_hp"``, the same with its entries high-passed, and ``"paper_ica"``, the
one of ``observation="ica"``), or at run time with
:func:`register_estimator`. The environment's ``estimator=`` argument takes a registered
name or a factory.

Adding an estimator::

    from road_env.estimator import register_estimator

    class MyEstimator:
        def __init__(self, *, n_envs, sim_dt, control_dt, params, preview_steps): ...
        ready: np.ndarray                        # (n_envs,) bool
        def reset(self, indices): ...
        def update(self, indices, sensors, force, speed): ...  # -> (k, preview_steps + 3)

    register_estimator("mine", MyEstimator)
    env = gym.make("road_env/HalfCar-v0", observation="estimated", estimator="mine")

(a complete, tested example is in ``docs/contributing.md``, Adding a road estimator).
"""

from __future__ import annotations

from collections.abc import Callable
from importlib import metadata
from typing import Protocol, runtime_checkable

import numpy as np

__all__ = [
    "ENTRY_POINT_GROUP",
    "RoadEstimator",
    "available_estimators",
    "check_estimator",
    "register_estimator",
    "resolve_estimator",
]

ENTRY_POINT_GROUP = "road_env.estimators"
"""Entry-point group in which packages register road estimator factories by name."""

_REGISTRY: dict[str, Callable[..., RoadEstimator]] = {}


@runtime_checkable
class RoadEstimator(Protocol):
    """An online, batched road estimator: what the estimated preview observation runs.

    The environment builds one per core with ``factory(n_envs=..., sim_dt=...,
    control_dt=..., params=..., preview_steps=...)``, then calls, for the batch members
    ``indices`` (int array):

    * ``reset(indices)`` when those members start a new drive;
    * ``update(indices, sensors, force, speed) -> estimate`` every control step (and once
      right after ``reset``), with ``sensors`` (k, 9) the *measured* (noisy) sensor values
      of this instant in physical units, in the order of
      :data:`road_env.simulation.SENSOR_CHANNELS`, ``force`` (k, 2) the actuator forces
      acting now (N), and ``speed`` (k,) the *measured* vehicle speed (m/s; odometry, with
      its bias and noise). It returns ``estimate`` (k, 3 + preview_steps) in metres: the
      road under the front and under the rear wheel now, then the road under the rear wheel
      at ``t + i control_dt`` for i = 0..P as the front wheel saw it (i = 0 is the rear
      wheel's road now, whose slow content comes from the same history);

    and reads its attribute ``ready`` ((n_envs,) bool): False while a member is warming up.

    Optionally, ``update_sequence(indices, sensors, force, speed) -> None`` takes T samples
    per member at once, ``sensors`` (k, T, 9), ``force`` (k, T, 2) and ``speed`` (k, T), and
    does what T calls of ``update`` do, without their estimates. The warm-up drive of a new
    drive runs in the compiled kernel and feeds its samples so, in pieces of at most 128
    steps; an estimator without the method is given them by T calls of ``update``, whose
    returns are not used (the first observation after the warm-up checks the estimate).

    The observation holds road *relative to the road under the rear wheel now*:
    ``h_2(t + i control_dt) - h_2(t)`` for the preview and ``h_1(t) - h_2(t)`` for the front
    entry (the oracle from the true road, the estimated mode from the estimate). A blind
    estimate knows the road only within a band (no inertial sensor sees road elevation at
    very low frequency), and differences over a wheelbase cancel its slow drift. Validity
    rule (all preview modes alike): preview entry i has mask 1 when
    ``i control_dt <= (l_1 + l_2) / speed`` (only road the front wheel has passed) and the
    estimator is ready (the oracle always is); masked entries and, before warm-up ends, the
    front entry are 0. An estimator sees only past and present measurements and forces: it
    is never given the road, the true speed or the true delay.
    """

    ready: np.ndarray

    def reset(self, indices: np.ndarray) -> None: ...

    def update(self, indices: np.ndarray, sensors: np.ndarray, force: np.ndarray,
               speed: np.ndarray) -> np.ndarray: ...


def register_estimator(name: str, factory: Callable[..., RoadEstimator]) -> None:
    """Make ``factory`` available as ``estimator=name``; a name is registered once."""
    if not isinstance(name, str) or not name:
        raise ValueError(f"estimator name must be a non-empty str, got {name!r}")
    if not callable(factory):
        raise TypeError(f"estimator factory for {name!r} must be callable, got {factory!r}")
    if name in _REGISTRY and _REGISTRY[name] is not factory:
        raise ValueError(f"an estimator named {name!r} is registered already")
    _REGISTRY[name] = factory


def _entry_points() -> dict[str, metadata.EntryPoint]:
    return {ep.name: ep for ep in metadata.entry_points(group=ENTRY_POINT_GROUP)}


def available_estimators() -> list[str]:
    """Names accepted by ``estimator=``: the registered ones and the installed entry points."""
    return sorted(set(_REGISTRY) | set(_entry_points()))


def resolve_estimator(estimator: str | Callable[..., RoadEstimator]
                      ) -> Callable[..., RoadEstimator]:
    """The factory a name stands for (loaded from its entry point on first use), or the
    factory itself."""
    if callable(estimator):
        return estimator
    if estimator in _REGISTRY:
        return _REGISTRY[estimator]
    eps = _entry_points()
    if estimator not in eps:
        raise ValueError(
            f"unknown estimator {estimator!r}; available: {available_estimators()}")
    factory = eps[estimator].load()
    register_estimator(estimator, factory)
    return factory


def check_estimator(obj: object, name: str) -> RoadEstimator:
    """``obj`` if it has what the protocol needs, else a TypeError saying what is missing."""
    missing = [attr for attr in ("reset", "update") if not callable(getattr(obj, attr, None))]
    if not hasattr(obj, "ready"):
        missing.append("ready")
    if missing:
        raise TypeError(
            f"estimator {name!r} built {type(obj).__name__}, which does not follow the "
            f"RoadEstimator protocol: missing {missing}")
    return obj  # type: ignore[return-value]
