"""The interface every classical controller shares, with the stable-baselines3 policy's form.

Every controller reads only what its observation mode of ``road_env/HalfCar-v0`` holds
(see the observation table of :class:`road_env.half_car_env.HalfCarEnv`) and answers
``predict(obs, state=None, episode_start=None, deterministic=True) -> (action, state)`` like
an SB3 policy, for one observation ``(n_obs,)`` or a batch ``(n_envs, n_obs)``, so that one
evaluation function serves every controller and every trained agent.

Controllers that need absolute velocities integrate the measured accelerations with their
own filter. That filter state is kept inside the controller between calls, one row per batch
member, and a row is zeroed (the car at rest, as a new drive starts) where
``episode_start`` is True. A new batch size starts all rows afresh. The returned ``state``
is always ``None`` (SB3's convention for a policy without recurrent state).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from road_env.config import resolve_observation
from road_env.observation import (
    FORCE_ENTRY,
    N_SENSORS,
    OBSERVATION_MODES,
    SENSOR_SCALES,
    observation_layout,
)
from road_env.params import VehicleParams
from road_env.simulation import SENSOR_CHANNELS

__all__ = ["Controller", "obs_dim", "RATE_COLUMNS", "FORCE_COLUMNS"]

RATE_COLUMNS = slice(SENSOR_CHANNELS.index("suspension_rate_front"),
                     SENSOR_CHANNELS.index("suspension_rate_rear") + 1)
"""The suspension deflection rates among the sensors (``road_env.simulation.SENSOR_CHANNELS``)."""
FORCE_COLUMNS = slice(FORCE_ENTRY, FORCE_ENTRY + 2)
"""The actuator forces (or semi-active damper coefficients) in the observation."""


def obs_dim(observation: str, preview_steps: int = 10, actuation: str = "active") -> int:
    """Length of an observation of mode ``observation``, from the env's own layout.

    :func:`road_env.observation.observation_layout` is the one definition (blind 12; the preview
    modes add the rear preview, its mask and further entries; ``"ica"`` is the estimated
    mode's; the semi-active dampers add their two commanded coefficients).
    """
    return len(observation_layout(resolve_observation(observation)[0], preview_steps,
                                  actuation))


def _mode_of_dim(n: int, preview_steps: int, actuation: str) -> str:
    for mode in OBSERVATION_MODES:
        if obs_dim(mode, preview_steps, actuation) == n:
            return mode
    return "unknown"


class Controller:
    """Base class: observation checks, batch bookkeeping and the SB3 ``predict`` interface.

    Parameters
    ----------
    observation : str
        The observation mode the controller reads: "blind", "oracle", "estimated", or "ica"
        (the estimated mode with ``estimator="paper_ica"``); the attribute holds the mode.
    preview_steps : int, default 10
        ``P`` of the environment (sets the length of preview observations).
    control_dt : float, default 0.01
        Control step of the environment (s).
    max_force : float, default 1500.0
        Actuator limit of the environment (N); actions are forces over it.
    params : VehicleParams, optional
        Vehicle of the environment (the paper's by default).
    estimator : str, optional
        The road estimator of the estimated mode (a registered name); None: the mode's
        default (:func:`road_env.config.resolve_observation`). The attribute holds the one
        that runs (None for blind and oracle).
    """

    name = "controller"
    actuation = "active"

    def __init__(self, observation: str, preview_steps: int = 10, control_dt: float = 0.01,
                 max_force: float = 1500.0, params: VehicleParams | None = None,
                 estimator: str | None = None) -> None:
        self.observation, self.estimator = resolve_observation(observation, estimator)
        self.preview_steps = int(preview_steps)
        self.obs_dim = obs_dim(observation, self.preview_steps, self.actuation)
        self.control_dt = float(control_dt)
        self.max_force = float(max_force)
        self.params = VehicleParams() if params is None else params
        self._n = 0

    # ------------------------------------------------------------------ interface
    def predict(self, observation: np.ndarray, state: Any = None,
                episode_start: np.ndarray | None = None,
                deterministic: bool = True) -> tuple[np.ndarray, None]:
        """Actions for one observation or a batch, like ``BasePolicy.predict`` of SB3.

        Parameters
        ----------
        observation : array_like, shape (n_obs,) or (n_envs, n_obs)
            Observation(s) of the mode this controller needs.
        state : ignored
            SB3's recurrent state; controllers keep their filter state internally.
        episode_start : array_like of bool, shape (n_envs,), optional
            True where an episode starts: that member's filter state is zeroed.
        deterministic : bool
            Ignored (the controllers are deterministic).

        Returns
        -------
        action : ndarray, float32, shape (2,) or (n_envs, 2)
            Actuator commands in [-1, 1] (force / max_force).
        state : None

        Raises
        ------
        ValueError
            If the observation does not have the length of this controller's mode, or is
            not finite.
        """
        obs = np.asarray(observation, dtype=np.float64)
        single = obs.ndim == 1
        batch = obs[None, :] if single else obs
        if batch.ndim != 2 or batch.shape[1] != self.obs_dim:
            got = batch.shape[-1] if batch.ndim >= 1 else 0
            raise ValueError(
                f"{type(self).__name__} needs the {self.observation!r} observation of length "
                f"{self.obs_dim} (preview_steps={self.preview_steps}), shape (n_obs,) or "
                f"(n_envs, n_obs); got shape {obs.shape} (length {got} is the "
                f"{_mode_of_dim(got, self.preview_steps, self.actuation)!r} layout)"
            )
        if not np.all(np.isfinite(batch)):
            raise ValueError("observation must be finite, got NaN or inf")
        n = batch.shape[0]
        if n != self._n:
            self._n = n
            self._init_state(n)
        if episode_start is not None:
            start = np.asarray(episode_start, dtype=bool).reshape(-1)
            if start.shape != (n,):
                raise ValueError(f"episode_start must have shape ({n},), got {start.shape}")
            if start.any():
                self._reset_rows(start)
        action = np.clip(self._act(batch), -1.0, 1.0).astype(np.float32)
        return (action[0] if single else action), None

    def reset(self) -> None:
        """Forget all filter state (the next call starts every member at rest)."""
        self._n = 0

    # ------------------------------------------------------------------ to override
    def _init_state(self, n: int) -> None:
        """Allocate filter state for ``n`` members (at rest)."""

    def _reset_rows(self, rows: np.ndarray) -> None:
        """Zero the filter state of the members where ``rows`` is True."""

    def _act(self, obs: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    # ------------------------------------------------------------------ helpers
    def sensors(self, obs: np.ndarray) -> np.ndarray:
        """Physical sensor values (n, 9) in SENSOR_CHANNELS order from observations."""
        return obs[:, :N_SENSORS] * SENSOR_SCALES

    def gains(self) -> dict[str, float]:
        """The tunable gains of this controller (name -> value)."""
        return {}
