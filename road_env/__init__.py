"""road_env: active-suspension research on the paper's non-linear half car.

``import road_env`` registers ``road_env/HalfCar-v0`` with Gymnasium (single entry point,
native vector entry point; the environment truncates at ``episode_seconds`` itself; the
settings of :data:`road_env.config.REGISTERED_KWARGS`: the estimated preview and a 10 s
warm-up drive).
"""

from gymnasium.envs.registration import register

from road_env.config import REGISTERED_KWARGS
from road_env.dynamics import NewtonConvergenceError
from road_env.newmark import IntegratorSettings
from road_env.params import VehicleParams
from road_env.road import (
    ROAD_CLASSES,
    bump_profile,
    iso8608_profile,
    pothole_profile,
    rear_wheel_profile,
)
from road_env.simulation import SimulationResult, simulate

__all__ = [
    "VehicleParams",
    "IntegratorSettings",
    "NewtonConvergenceError",
    "simulate",
    "SimulationResult",
    "iso8608_profile",
    "rear_wheel_profile",
    "bump_profile",
    "pothole_profile",
    "ROAD_CLASSES",
]

__version__ = "0.1.0"

register(
    id="road_env/HalfCar-v0",
    entry_point="road_env.half_car_env:HalfCarEnv",
    vector_entry_point="road_env.vector_env:HalfCarVectorEnv",
    kwargs=dict(REGISTERED_KWARGS),
)
