"""Classical active and semi-active suspension controllers with the stable-baselines3
policy interface.

Every controller reads only what its observation mode holds and answers SB3's
``predict`` (:class:`agents.controller.Controller`), so that one evaluation function serves
every controller and every trained agent.

=========================  ===================  ==========================================
name                       observation          law
=========================  ===================  ==========================================
``passive``                any (default blind)  zero force
``skyhook``                blind                ``u_i = -c_sky v_bi`` (body velocity at i)
``groundhook``             blind                ``u_i = c_gnd v_wi`` (wheel velocity i)
``hybrid``                 blind                ``u_i = -c_sky v_bi + c_gnd v_wi``
``lqr``                    blind                LQG: LQR on the linearised 5-DOF model +
                                                Kalman filter
``lqr-preview``            oracle               LQG + feed-forward of the rear-wheel road
                                                preview
``lqr-preview-estimated``  estimated            the same on the default estimator's preview
                                                (``"wheel_eom_delay"``)
``lqr-preview-ica``        ica (estimated,      the same on the preview of the paper's ICA
                           ``"paper_ica"``)
=========================  ===================  ==========================================

The semi-active controllers command damper coefficients (``actuation="semi_active"`` of the
environment; their ``actuation`` attribute says so):

=======================  ==========  ==================================================
name                     observation law
=======================  ==========  ==================================================
``damper-min``           blind       passive damper at ``damper_min``
``damper-max``           blind       passive damper at ``damper_max``
``semi-skyhook``         blind       clipped continuous skyhook, ``c_i = clip(c_sky v_bi
                                     dl_i' / dl_i'^2, damper_min, damper_max)``
``semi-skyhook-onoff``   blind       on-off skyhook: ``damper_max`` where
                                     ``v_bi dl_i' > 0``, else ``damper_min``
=======================  ==========  ==================================================

The interface they share is :mod:`agents.controller`; LQG and its preview form live in
:mod:`agents.lqg`.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from agents.controller import RATE_COLUMNS, Controller
from agents.features import TAU
from agents.lqg import LQG, LQGPreview
from road_env.config import HalfCarConfig
from road_env.validation import check_choice

__all__ = [
    "CONTROLLERS",
    "TUNED_GAINS_PATH",
    "Passive",
    "AddedDamping",
    "Skyhook",
    "Groundhook",
    "Hybrid",
    "FixedDamper",
    "SemiSkyhook",
    "SEMI_ACTIVE_CONTROLLERS",
    "make_controller",
    "load_tuned_gains",
]

TUNED_GAINS_PATH = Path(__file__).with_name("tuned_gains.json")


class Passive(Controller):
    """Zero actuator force: the paper's passive suspension.

    Observation: any mode (``observation`` argument, "blind" by default); only its length is
    checked.
    """

    name = "passive"

    def __init__(self, observation: str = "blind", **kwargs: Any) -> None:
        super().__init__(observation, **kwargs)

    def _act(self, obs: np.ndarray) -> np.ndarray:
        return np.zeros((obs.shape[0], 2))


class AddedDamping(Controller):
    """The actuators as a constant extra damper: ``u_i = -c_add dl_i'`` on the measured
    deflection rate of each suspension (obs 2-3), clipped to ``max_force``.

    The simplest reference a learned agent must beat: a passive damper of its own
    coefficient added to the car's, tuned like the other controllers.

    Observation: "blind" (12 values).

    Parameters
    ----------
    c_add : float, default 3000.0
        Added damping (N s/m) per suspension.
    """

    name = "added-damping"

    def __init__(self, c_add: float = 3000.0, **kwargs: Any) -> None:
        super().__init__("blind", **kwargs)
        self.c_add = float(c_add)

    def _act(self, obs: np.ndarray) -> np.ndarray:
        return -self.c_add * self.sensors(obs)[:, RATE_COLUMNS] / self.max_force

    def gains(self) -> dict[str, float]:
        return {"c_add": self.c_add}


class _VelocityFilter(Controller):
    """Absolute body and wheel velocities at the mounts from the blind observation.

    The body velocity at mount i is the measured mount acceleration (obs 4-5) through a
    leaky integrator ``v_k = lam v_{k-1} + dt a_k``, ``lam = exp(-dt / tau)`` (tau = 1.6 s,
    corner 0.1 Hz: 6 degrees of phase error at the 0.9 Hz body resonance, no drift); the
    wheel velocity is ``v_wi = v_bi - dl_i'`` with the measured deflection rate (obs 2-3).
    """

    integrator_tau = TAU  # [s], the learned agents' feature filter's (agents.features)

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("blind", **kwargs)
        self._lam = math.exp(-self.control_dt / self.integrator_tau)
        self._vb = np.zeros((0, 2))

    def _init_state(self, n: int) -> None:
        self._vb = np.zeros((n, 2))

    def _reset_rows(self, rows: np.ndarray) -> None:
        self._vb[rows] = 0.0

    def _velocities(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        s = self.sensors(obs)
        self._vb = self._lam * self._vb + self.control_dt * s[:, 4:6]
        return self._vb, self._vb - s[:, RATE_COLUMNS]


class Skyhook(_VelocityFilter):
    """Active skyhook: ``u_i = -c_sky v_bi`` at each mount, clipped to ``max_force``.

    Observation: "blind" (12 values). Body velocity from the integrated mount acceleration
    (see :class:`_VelocityFilter`).

    Parameters
    ----------
    c_sky : float, default 4000.0
        Skyhook damping (N s/m) per corner.
    """

    name = "skyhook"

    def __init__(self, c_sky: float = 4000.0, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.c_sky = float(c_sky)

    def _act(self, obs: np.ndarray) -> np.ndarray:
        vb, _ = self._velocities(obs)
        return -self.c_sky * vb / self.max_force

    def gains(self) -> dict[str, float]:
        return {"c_sky": self.c_sky}


class Groundhook(_VelocityFilter):
    """Active groundhook: ``u_i = c_gnd v_wi`` (the actuator pushes the wheel down by u_i).

    Observation: "blind" (12 values).

    Parameters
    ----------
    c_gnd : float, default 1000.0
        Groundhook damping (N s/m) per wheel.
    """

    name = "groundhook"

    def __init__(self, c_gnd: float = 1000.0, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.c_gnd = float(c_gnd)

    def _act(self, obs: np.ndarray) -> np.ndarray:
        _, vw = self._velocities(obs)
        return self.c_gnd * vw / self.max_force

    def gains(self) -> dict[str, float]:
        return {"c_gnd": self.c_gnd}


class Hybrid(_VelocityFilter):
    """Hybrid sky/groundhook: ``u_i = -c_sky v_bi + c_gnd v_wi``.

    Observation: "blind" (12 values).

    Parameters
    ----------
    c_sky : float, default 4000.0
        Skyhook damping (N s/m).
    c_gnd : float, default 500.0
        Groundhook damping (N s/m).
    """

    name = "hybrid"

    def __init__(self, c_sky: float = 4000.0, c_gnd: float = 500.0, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.c_sky = float(c_sky)
        self.c_gnd = float(c_gnd)

    def _act(self, obs: np.ndarray) -> np.ndarray:
        vb, vw = self._velocities(obs)
        return (-self.c_sky * vb + self.c_gnd * vw) / self.max_force

    def gains(self) -> dict[str, float]:
        return {"c_sky": self.c_sky, "c_gnd": self.c_gnd}


# ---------------------------------------------------------------------- semi-active
_DAMPER_DEFAULTS = {f: HalfCarConfig.__dataclass_fields__[f].default
                    for f in ("damper_min", "damper_max")}


class _SemiActive(_VelocityFilter):
    """Base of the semi-active controllers: actions are damper coefficients,
    ``a = 2 (c - damper_min) / (damper_max - damper_min) - 1``.

    Parameters
    ----------
    damper_min, damper_max : float
        The environment's coefficient range (N s/m); defaults of
        :class:`road_env.config.HalfCarConfig`.
    """

    actuation = "semi_active"

    def __init__(self, damper_min: float = _DAMPER_DEFAULTS["damper_min"],
                 damper_max: float = _DAMPER_DEFAULTS["damper_max"], **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.damper_min = float(damper_min)
        self.damper_max = float(damper_max)

    def coefficient_of(self, action: np.ndarray) -> np.ndarray:
        """The coefficients (N s/m) that ``action`` commands (the environment's mapping)."""
        return self.damper_min + 0.5 * (np.asarray(action) + 1.0) * (
            self.damper_max - self.damper_min)

    def action_of(self, c: np.ndarray) -> np.ndarray:
        """The action that commands the coefficients ``c`` (N s/m), clipped to the range."""
        span = self.damper_max - self.damper_min
        c = np.clip(c, self.damper_min, self.damper_max)
        return 2.0 * (c - self.damper_min) / span - 1.0 if span > 0 else np.zeros_like(c)


class FixedDamper(_SemiActive):
    """A passive damper: the same coefficient at every step.

    Observation: "blind" (only its length is checked).

    Parameters
    ----------
    at : "min", "max" or float
        ``damper_min``, ``damper_max`` or a coefficient in N s/m (clipped to the range).
    """

    name = "damper"

    def __init__(self, at: str | float = "min", **kwargs: Any) -> None:
        super().__init__(**kwargs)
        if isinstance(at, str):
            at = {"min": self.damper_min, "max": self.damper_max}[
                check_choice("at", at, ("min", "max"))]
        self.coefficient = float(at)

    def _act(self, obs: np.ndarray) -> np.ndarray:
        return self.action_of(np.full((obs.shape[0], 2), self.coefficient))

    def gains(self) -> dict[str, float]:
        return {"coefficient": self.coefficient}


class SemiSkyhook(_SemiActive):
    """Semi-active skyhook at each corner, with the body velocity ``v_bi`` of
    :class:`_VelocityFilter` and the measured deflection rate ``dl_i'`` (obs 2-3).

    Clipped continuous form: ``c_i = clip(c_sky v_bi dl_i' / dl_i'^2, damper_min,
    damper_max)``: the damper force ``-c_i dl_i'`` is the skyhook force ``-c_sky v_bi``
    where the damper can produce it. On-off form (``on_off=True``): ``damper_max`` where
    ``v_bi dl_i' > 0``, else ``damper_min``.

    Parameters
    ----------
    c_sky : float, default 4000.0
        Skyhook damping (N s/m) per corner.
    on_off : bool, default False
    """

    name = "semi-skyhook"

    def __init__(self, c_sky: float = 4000.0, on_off: bool = False, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.c_sky = float(c_sky)
        self.on_off = bool(on_off)

    def _act(self, obs: np.ndarray) -> np.ndarray:
        vb, _ = self._velocities(obs)
        rate = self.sensors(obs)[:, RATE_COLUMNS]
        if self.on_off:
            c = np.where(vb * rate > 0.0, self.damper_max, self.damper_min)
        else:
            c = self.c_sky * vb * rate / np.maximum(rate * rate, 1e-12)
        return self.action_of(c)

    def gains(self) -> dict[str, float]:
        return {"c_sky": self.c_sky}


# ---------------------------------------------------------------------- linear model
CONTROLLERS: dict[str, tuple[type[Controller], dict[str, Any]]] = {
    "passive": (Passive, {}),
    "added-damping": (AddedDamping, {}),
    "skyhook": (Skyhook, {}),
    "groundhook": (Groundhook, {}),
    "hybrid": (Hybrid, {}),
    "lqr": (LQG, {}),
    "lqr-preview": (LQGPreview, {"observation": "oracle"}),
    "lqr-preview-estimated": (LQGPreview, {"observation": "estimated"}),
    "lqr-preview-ica": (LQGPreview, {"observation": "ica"}),
    "damper-min": (FixedDamper, {"at": "min"}),
    "damper-max": (FixedDamper, {"at": "max"}),
    "semi-skyhook": (SemiSkyhook, {}),
    "semi-skyhook-onoff": (SemiSkyhook, {"on_off": True}),
}
"""Classical controllers by name: ``(class, fixed keyword arguments)``."""
SEMI_ACTIVE_CONTROLLERS = tuple(k for k, (cls, _) in CONTROLLERS.items()
                                if cls.actuation == "semi_active")
"""The controllers of :data:`CONTROLLERS` that command damper coefficients."""


def load_tuned_gains(path: Path | str | None = None, vehicle: str = "paper"
                     ) -> dict[str, dict[str, float]]:
    """Tuned gains per controller name for ``vehicle`` from ``tuned_gains.json`` ({} when
    absent).

    The file is written by ``python -m agents.tuning``; it holds ``{"vehicles": {vehicle:
    {"date": ..., "command": ..., "gains": {name: {gain: value}}, ...}}}``.
    """
    path = TUNED_GAINS_PATH if path is None else Path(path)
    if not path.exists():
        return {}
    data = json.loads(path.read_text()).get("vehicles", {}).get(vehicle, {})
    return {k: dict(v) for k, v in data.get("gains", {}).items()}


def make_controller(name: str, tuned: bool = True, vehicle: str = "paper",
                    **kwargs: Any) -> Controller:
    """Build a classical controller by name, with the tuned gains when they exist.

    Parameters
    ----------
    name : str
        One of :data:`CONTROLLERS`.
    tuned : bool, default True
        Use the gains tuned for ``vehicle`` in ``agents/tuned_gains.json`` (``lqr-preview*``
        take those of ``lqr``); otherwise the class defaults.
    vehicle : str, default "paper"
        The benchmark vehicle (:data:`agents.training.VEHICLES`): the controller is built
        for its ``params`` (and, for the LQG family, its ``actuator_tau``), with the gains
        tuned on it.
    **kwargs
        Passed to the class (``preview_steps``, ``control_dt``, ``max_force``, ``params``,
        gains); they override the vehicle's settings and the tuned values.

    Raises
    ------
    ValueError
        Unknown name.
    """
    if name not in CONTROLLERS:
        raise ValueError(f"unknown controller {name!r}; allowed: {sorted(CONTROLLERS)}")
    from agents.training import vehicle_settings

    cls, fixed = CONTROLLERS[name]
    settings = vehicle_settings(vehicle)
    args: dict[str, Any] = {"params": settings["params"], **fixed}
    if issubclass(cls, LQG):
        args["actuator_tau"] = settings["actuator_tau"]
    if tuned:
        gains = load_tuned_gains(vehicle=vehicle)
        key = "lqr" if name.startswith("lqr") else name
        args.update(gains.get(key, {}))
    args.update(kwargs)
    ctrl = cls(**args)
    ctrl.name = name
    return ctrl
