"""Active-suspension agents: classical controllers, SB3 training glue, the evaluation.

Heavy libraries (torch, stable-baselines3, matplotlib) load only when a function needs them.
The evaluation lives in :mod:`agents.evaluate` and the gain search in :mod:`agents.tuning`
(not imported here, so that ``python -m agents.evaluate`` runs them cleanly).
"""

from agents.baselines import (
    CONTROLLERS,
    Groundhook,
    Hybrid,
    Passive,
    Skyhook,
    make_controller,
)
from agents.controller import Controller
from agents.lqg import LQG, LQGPreview
from agents.training import (
    TrainedAgent,
    evaluation_seeds,
    load_agent,
    train_seeds,
    validation_seeds,
)

__all__ = [
    "CONTROLLERS",
    "Controller",
    "Passive",
    "Skyhook",
    "Groundhook",
    "Hybrid",
    "LQG",
    "LQGPreview",
    "make_controller",
    "TrainedAgent",
    "load_agent",
    "train_seeds",
    "validation_seeds",
    "evaluation_seeds",
]
