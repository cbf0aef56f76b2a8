"""Vehicle parameters of the paper's two-axle (half-car) model with driver seat.

All values are SI. Defaults are the paper's Table 1, read as in ``docs/model.md``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from road_env.layout import record, record_reader

__all__ = ["VehicleParams", "PARAM_ORDER", "GRAVITY", "ParamsDistribution", "RANDOMISABLE",
           "VehicleRecord", "read_vehicle"]

GRAVITY = 9.81
"""Gravitational acceleration (m/s^2), for the static loads."""


def _f(default: float, unit: str, doc: str, kind: str) -> float:
    """A dataclass field carrying its unit, documentation and validation kind."""
    return field(default=default, metadata={"unit": unit, "doc": doc, "kind": kind})


@dataclass(frozen=True)
class VehicleParams:
    """Parameters of the 5-DOF non-linear half car (paper Sect. 2, Table 1).

    State order everywhere: ``[z_d, z_b, phi_b, z_w1, z_w2]`` (seat, body bounce, body
    pitch, front wheel, rear wheel); z up in metres, phi in radians. Index 1 is the front
    axle, 2 the rear.

    Fields (unit, source):

    ======== ========== ==========================================================
    field    unit       meaning and source
    ======== ========== ==========================================================
    m_d      kg         driver + seat mass; Table 1 (90)
    m_b      kg         body (sprung) mass; Table 1 (960)
    J_b      kg m^2     body pitch inertia; Table 1 (500)
    m_w1     kg         front wheel (unsprung) mass; Table 1 (36)
    m_w2     kg         rear wheel (unsprung) mass; Table 1 (36)
    k_b1     N/m        front suspension stiffness; Table 1 (16000)
    k_b2     N/m        rear suspension stiffness; Table 1 (16000)
    k_w1     N/m        front tyre stiffness; Table 1 (1e5)
    k_w2     N/m        rear tyre stiffness; Table 1 (1e5)
    b_b1     N s/m      front suspension damping; Table 1 (100)
    b_b2     N s/m      rear suspension damping; Table 1 (100)
    k_s      N/m        seat stiffness; Table 1 (2000)
    b_s      N s/m      seat damping; Table 1 (10)
    l_1      m          CG to front axle; Table 1 (1.8)
    l_2      m          CG to rear axle; Table 1 (printed "b = 0.8")
    l_s      m          CG to seat, positive forward; ASSUMPTION 0.3 (not in the paper)
    beta_1   1/m        quadratic suspension coefficient, Eq. 4-5; paper text (0.1)
    beta_2   1/m^2      cubic suspension coefficient, Eq. 4-5; paper text (0.4)
    beta_3   1/m        quadratic tyre coefficient, Eq. 6-8; paper text (0.01)
    ======== ========== ==========================================================

    Construction validates every field: masses, inertia, stiffnesses and lengths must be
    positive and finite, damping non-negative and finite, the non-linear coefficients finite;
    otherwise ``ValueError`` names the field and the value. Instances are immutable: to vary
    the vehicle, build another one (``dataclasses.replace(p, m_b=1200.0)``).

    The paper's suspension damping of 100 N s/m gives a body bounce damping ratio of about
    2 % (1.4 % bounce at 0.87 Hz, 2.8 % pitch at 1.7 Hz): the body resonances are very
    lightly damped. That is the paper's vehicle
    and the default; :meth:`typical_passenger_car` gives a realistically damped one.
    """

    m_d: float = _f(90.0, "kg", "driver and seat mass (Table 1)", "positive")
    m_b: float = _f(960.0, "kg", "body mass (Table 1)", "positive")
    J_b: float = _f(500.0, "kg m^2", "body pitch inertia (Table 1)", "positive")
    m_w1: float = _f(36.0, "kg", "front wheel mass (Table 1)", "positive")
    m_w2: float = _f(36.0, "kg", "rear wheel mass (Table 1)", "positive")
    k_b1: float = _f(16000.0, "N/m", "front suspension stiffness (Table 1)", "positive")
    k_b2: float = _f(16000.0, "N/m", "rear suspension stiffness (Table 1)", "positive")
    k_w1: float = _f(1.0e5, "N/m", "front tyre stiffness (Table 1)", "positive")
    k_w2: float = _f(1.0e5, "N/m", "rear tyre stiffness (Table 1)", "positive")
    b_b1: float = _f(100.0, "N s/m", "front suspension damping (Table 1)", "nonnegative")
    b_b2: float = _f(100.0, "N s/m", "rear suspension damping (Table 1)", "nonnegative")
    k_s: float = _f(2000.0, "N/m", "seat stiffness (Table 1)", "positive")
    b_s: float = _f(10.0, "N s/m", "seat damping (Table 1)", "nonnegative")
    l_1: float = _f(1.8, "m", "CG to front axle (Table 1)", "positive")
    l_2: float = _f(0.8, "m", "CG to rear axle (Table 1, printed 'b = 0.8')", "positive")
    l_s: float = _f(0.3, "m", "CG to seat, forward (ASSUMPTION: not in the paper)", "positive")
    beta_1: float = _f(0.1, "1/m", "quadratic suspension coefficient (Eq. 4-5)", "finite")
    beta_2: float = _f(0.4, "1/m^2", "cubic suspension coefficient (Eq. 4-5)", "finite")
    beta_3: float = _f(0.01, "1/m", "quadratic tyre coefficient (Eq. 6-8)", "finite")

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating,
                                                                  np.integer)):
                raise TypeError(
                    f"VehicleParams.{f.name} must be a real number, got {value!r} "
                    f"({type(value).__name__})"
                )
            value = float(value)
            kind = f.metadata["kind"]
            if not math.isfinite(value):
                raise ValueError(f"VehicleParams.{f.name} must be finite, got {value!r}")
            if kind == "positive" and value <= 0.0:
                raise ValueError(
                    f"VehicleParams.{f.name} must be positive ({f.metadata['unit']}), "
                    f"got {value!r}"
                )
            if kind == "nonnegative" and value < 0.0:
                raise ValueError(
                    f"VehicleParams.{f.name} must be non-negative ({f.metadata['unit']}), "
                    f"got {value!r}"
                )
            object.__setattr__(self, f.name, value)

    @classmethod
    def paper(cls) -> VehicleParams:
        """The paper's vehicle (Table 1, with l_s = 0.3 m assumed): the defaults."""
        return cls()

    @classmethod
    def typical_passenger_car(cls) -> VehicleParams:
        """The paper's vehicle with realistic damping.

        Suspension damping 1500 N s/m per axle gives modal damping ratios of about 0.25
        (body bounce, 0.88 Hz) and 0.45 (pitch, 1.8 Hz), where the paper's 100 N s/m gives
        0.014 and 0.028; seat damping 200 N s/m gives about 0.19 for the seat mode
        (0.67 Hz), where the paper's 10 N s/m gives 0.011. Masses, stiffnesses and geometry
        are the paper's. (Modal values from the eigenvalues of
        :func:`road_env.dynamics.linear_state_space`.)
        """
        return cls(b_b1=1500.0, b_b2=1500.0, b_s=200.0)

    @property
    def wheelbase(self) -> float:
        """Axle distance l_1 + l_2 (m)."""
        return self.l_1 + self.l_2

    def static_tyre_loads(self, gravity: float = GRAVITY) -> tuple[float, float]:
        """Static tyre loads (N) of the front and rear wheel under gravity (m/s^2).

        Body and seat mass are shared between the axles by the lever rule (the seat is
        ``l_s`` ahead of the centre of gravity); each wheel carries its own mass.
        """
        wb = self.wheelbase
        front = gravity * (self.m_b * self.l_2 / wb + self.m_d * (self.l_2 + self.l_s) / wb
                           + self.m_w1)
        rear = gravity * (self.m_b * self.l_1 / wb + self.m_d * (self.l_1 - self.l_s) / wb
                          + self.m_w2)
        return front, rear

    def linear(self) -> VehicleParams:
        """The same vehicle with the non-linear coefficients set to zero."""
        return dataclasses.replace(self, beta_1=0.0, beta_2=0.0, beta_3=0.0)

    def as_array(self) -> np.ndarray:
        """The fields as a float64 vector in declaration order (:data:`PARAM_ORDER`)."""
        return np.array([getattr(self, n) for n in PARAM_ORDER], dtype=np.float64)

    def as_record(self) -> np.ndarray:
        """The fields as the record compiled code takes (:func:`road_env.layout.record` of
        a :data:`VehicleRecord`), read there by name with :func:`read_vehicle`
        (``read_vehicle(p).k_b1``)."""
        return record(VehicleRecord(*(getattr(self, n) for n in PARAM_ORDER)))

    @classmethod
    def field_docs(cls) -> dict[str, tuple[str, str]]:
        """``{field: (unit, description)}`` for every field."""
        return {f.name: (f.metadata["unit"], f.metadata["doc"]) for f in dataclasses.fields(cls)}


PARAM_ORDER: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(VehicleParams))

VehicleRecord = NamedTuple("VehicleRecord", [(n, float) for n in PARAM_ORDER])
"""The fields of :class:`VehicleParams` as a NamedTuple, the form compiled code reads."""

read_vehicle = record_reader(VehicleRecord)
"""Compiled: the :data:`VehicleRecord` of ``VehicleParams.as_record()``."""


RANDOMISABLE: tuple[str, ...] = ("m_d", "m_b", "J_b", "m_w1", "m_w2", "k_b1", "k_b2", "k_w1",
                                 "k_w2", "b_b1", "b_b2", "k_s", "b_s")
"""The fields a :class:`ParamsDistribution` may draw: masses, inertia, stiffnesses and
damping. The geometry stays (it sets the rear wheel's road delay and the sensors' mounts),
and so do the paper's non-linear coefficients."""

_KINDS = {f.name: (f.metadata["kind"], f.metadata["unit"])
          for f in dataclasses.fields(VehicleParams)}


@dataclass(frozen=True)
class ParamsDistribution:
    """Per-drive draws of the vehicle: each field of ``ranges`` uniform and independent
    within ``(low, high)``, the others as the base vehicle.

    Parameters
    ----------
    ranges : mapping ``{field: (low, high)}``
        Fields of :data:`RANDOMISABLE`. Stored as a tuple of ``(field, low, high)`` in
        :data:`PARAM_ORDER` (so that the distribution is hashable and pickles).
    relative : bool, default True
        True: ``low, high`` are factors of the base vehicle's value; False: values in the
        field's unit.

    Construction raises ``ValueError`` naming the field, the value and what is allowed for
    an unknown or fixed field, a non-finite bound, ``low > high``, or a range that allows a
    non-physical value (a mass, inertia or stiffness factor or value <= 0, a damping < 0).
    """

    ranges: Mapping[str, tuple[float, float]] | tuple[tuple[str, float, float], ...]
    relative: bool = True

    def __post_init__(self) -> None:
        items = self.ranges.items() if isinstance(self.ranges, Mapping) else [
            (r[0], tuple(r[1:])) for r in self.ranges]
        out = {}
        for name, bounds in items:
            if name not in RANDOMISABLE:
                raise ValueError(
                    f"ParamsDistribution: unknown or fixed parameter {name!r}; allowed: "
                    f"{list(RANDOMISABLE)}")
            try:
                low, high = (float(v) for v in bounds)
            except (TypeError, ValueError):
                raise ValueError(f"ParamsDistribution.{name} must be a (low, high) pair of "
                                 f"numbers, got {bounds!r}") from None
            if not (math.isfinite(low) and math.isfinite(high)):
                raise ValueError(f"ParamsDistribution.{name} must be finite, got {bounds!r}")
            if low > high:
                raise ValueError(f"ParamsDistribution.{name} must have low <= high, got "
                                 f"{bounds!r}")
            kind, unit = _KINDS[name]
            what = "factor" if self.relative else f"value ({unit})"
            if kind == "positive" and low <= 0.0:
                raise ValueError(f"ParamsDistribution.{name} allows a non-physical value: "
                                 f"low {what} must be > 0, got {bounds!r}")
            if kind == "nonnegative" and low < 0.0:
                raise ValueError(f"ParamsDistribution.{name} allows a non-physical value: "
                                 f"low {what} must be >= 0, got {bounds!r}")
            out[name] = (low, high)
        if not isinstance(self.relative, bool):
            raise TypeError(f"ParamsDistribution.relative must be a bool, got "
                            f"{self.relative!r}")
        object.__setattr__(self, "ranges", tuple(
            (n, *out[n]) for n in PARAM_ORDER if n in out))

    @classmethod
    def default(cls) -> ParamsDistribution:
        """Relative ranges of one car in service (ASSUMPTION: orders of magnitude, not a
        measured fleet): driver and seat 0.8-1.35 (about 55-110 kg drivers), body mass and
        pitch inertia 1.0-1.3 (up to about 290 kg of passengers and luggage on the paper's
        960 kg), tyre stiffness 0.85-1.15 (inflation pressure, to which the radial stiffness
        is about proportional, +-15 %), suspension damping 0.6-1.0 (worn dampers lose up to
        about 40 %), seat damping 0.8-1.2."""
        return cls({"m_d": (0.8, 1.35), "m_b": (1.0, 1.3), "J_b": (1.0, 1.3),
                    "k_w1": (0.85, 1.15), "k_w2": (0.85, 1.15), "b_b1": (0.6, 1.0),
                    "b_b2": (0.6, 1.0), "b_s": (0.8, 1.2)})

    def as_dict(self) -> dict[str, tuple[float, float]]:
        """``{field: (low, high)}``."""
        return {n: (lo, hi) for n, lo, hi in self.ranges}

    def draw(self, base: VehicleParams, rng: np.random.Generator) -> VehicleParams:
        """One vehicle: ``base`` with the fields of ``ranges`` drawn from ``rng`` (one
        uniform per field, in :data:`PARAM_ORDER`)."""
        lows = np.array([lo for _, lo, _ in self.ranges])
        highs = np.array([hi for _, _, hi in self.ranges])
        u = rng.uniform(lows, highs)
        values = {n: float(v * getattr(base, n) if self.relative else v)
                  for (n, _, _), v in zip(self.ranges, u, strict=True)}
        return dataclasses.replace(base, **values)
