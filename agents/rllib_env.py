"""``road_env/HalfCar-v0`` for RLlib: an env creator registered with ``tune.register_env``.

RLlib builds its environments on its env runners from a name and an ``env_config`` dict;
:func:`register` registers :data:`ENV_NAME` with :func:`env_creator`, whose ``env_config``
is the keyword arguments of ``gym.make("road_env/HalfCar-v0", ...)``
(:class:`road_env.HalfCarEnv`), with one convenience: ``params`` may name a benchmark vehicle of
:data:`agents.training.VEHICLES` (its car and actuator lag,
:func:`agents.training.vehicle_settings`) as well as be a :class:`road_env.VehicleParams`.
Episodes are cut at ``episode_seconds`` (Gymnasium's
``TimeLimit``), as for stable-baselines3 in :mod:`agents.training`. Example::

    from ray.rllib.algorithms.ppo import PPOConfig
    from agents.rllib_env import ENV_NAME, register

    register()
    config = (PPOConfig()
              .environment(ENV_NAME, env_config={"observation": "blind", "road_class": "C",
                                                 "params": "typical_passenger_car"})
              .env_runners(num_env_runners=2))
    algo = config.build_algo()
    print(algo.train()["env_runners"]["episode_return_mean"])

Each env runner gets its own road seed from RLlib's ``seed`` setting (``config.debugging``).
"""

from __future__ import annotations

from typing import Any

ENV_NAME = "road_env_halfcar"


def env_creator(env_config: dict[str, Any] | None = None) -> Any:
    """A ``road_env/HalfCar-v0`` env from RLlib's ``env_config`` (the env's keyword arguments).

    Raises
    ------
    ValueError, TypeError
        A bad keyword argument, as ``gym.make`` would (an unknown ``params`` name lists the
        vehicles).
    """
    import gymnasium as gym

    import road_env  # noqa: F401  (registers the env on the env runner)
    from agents.training import vehicle_settings

    kwargs = dict(env_config or {})
    if isinstance(kwargs.get("params"), str):  # a benchmark vehicle: its car and actuators
        kwargs = {**kwargs, **vehicle_settings(kwargs["params"])}
    steps = round(kwargs.get("episode_seconds", 10.0) / kwargs.get("control_dt", 0.01))
    return gym.make("road_env/HalfCar-v0", max_episode_steps=steps, **kwargs)


def register(name: str = ENV_NAME) -> str:
    """``tune.register_env(name, env_creator)``; returns the name."""
    from ray import tune

    tune.register_env(name, env_creator)
    return name
