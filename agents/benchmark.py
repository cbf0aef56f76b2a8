"""The benchmark's learned agents: one training recipe per vehicle, in every observation mode.

Of the agents shipped for a vehicle (``agents/shipped/<vehicle>/<recipe>-<mode>-s<seed>``),
the families of its benchmark recipe are the ones the evaluation's headline compares with
the classical controllers: blind, ``estimated``, ``oracle_rear`` (the perfect estimate) and
``oracle``, five training seeds each at the same budget. A mode the recipe has no agents of
is taken from the recipe it varies (:func:`agents.statistics.base_recipe`): the blind
observation has no preview validity flags, so the ``*_no_flags`` recipes' blind agents are
their base recipe's. Every other shipped family is an ablation (a recipe that led to the
benchmark's, or that tests one of its choices), reported beside it.

* ``paper``: ``ppo_linear_comfort_halflr_no_flags``, the linear-actor PPO recipe on the
  comfort-weighted reward at learning rate 5e-4, without the validity flags in the
  policy's input;
* ``passenger_car_25ms``: ``ppo_linear_comfort_no_flags``, the same at 1e-3.

Why these (docs/training.md): the learning rate that converges on each car, and the flags
taken out because the observation normalisation maps the flags of an estimator that is not
yet ready (a drive from rest) to its clip.
"""

from __future__ import annotations

__all__ = ["BENCHMARK_RECIPES", "benchmark_recipe"]

BENCHMARK_RECIPES: dict[str, str] = {
    "paper": "ppo_linear_comfort_halflr_no_flags",
    "passenger_car_25ms": "ppo_linear_comfort_no_flags",
}
"""The benchmark recipe (``hyperparams/<recipe>.yml``) of each vehicle with shipped agents."""


def benchmark_recipe(vehicle: str) -> str | None:
    """The benchmark recipe of ``vehicle`` (one of :data:`agents.training.VEHICLES`), or
    None for a vehicle without shipped agents; ValueError for an unknown vehicle."""
    from agents.training import VEHICLES

    if vehicle not in VEHICLES:
        raise ValueError(f"vehicle {vehicle!r} is unknown; allowed: {list(VEHICLES)}")
    return BENCHMARK_RECIPES.get(vehicle)
