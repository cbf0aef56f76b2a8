"""``road_env/HalfCar-v0``: active suspension of the paper's non-linear half car."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from road_env.config import HalfCarConfig, arguments_table
from road_env.core import HalfCarCore
from road_env.estimator import RoadEstimator
from road_env.newmark import IntegratorSettings
from road_env.observation import OBS_BOUND
from road_env.params import ParamsDistribution, VehicleParams
from road_env.reward import REWARD_TERMS

__all__ = ["HalfCarEnv", "check_action"]


def check_action(action: Any, shape: tuple[int, ...]) -> np.ndarray:
    """``action`` as float64 of ``shape``; ValueError for a wrong shape (NaN: the kernel)."""
    arr = np.asarray(action, dtype=np.float64)
    if arr.shape != shape:
        raise ValueError(f"action must have shape {shape}, got {arr.shape}")
    return arr


class HalfCarEnv(gym.Env[np.ndarray, np.ndarray]):
    """
    ## Description

    Active suspension of the two-axle vehicle with driver seat of "Effect of Non-linear
    Suspension on the Recognition of the Road Disturbance" (MOSCOSSEE 2021): a 5-DOF
    non-linear half car (seat, body bounce, body pitch, front and rear wheel; cubic
    suspension springs, quadratic tyres, paper Eq. 1-9) driving at constant speed over an
    ISO 8608 random road, the rear wheel seeing the front road delayed by the wheelbase.
    Each control step integrates ``control_dt / sim_dt`` implicit Newmark steps with
    Newton-Raphson (paper Eq. 10-14). The agent commands two actuator forces between the
    body and the wheels and is rewarded for the driver's comfort (ISO 2631-1 Wk-weighted
    seat acceleration), within the rattle space, keeping the tyres on the road.

    ## Action Space

    ``Box(-1, 1, (2,), float32)``: commanded actuator force at the front and rear suspension
    as a fraction of ``max_force`` (N), positive pushes the body up and the wheel down.
    Out-of-range actions are clipped; a NaN or a wrongly shaped action raises ``ValueError``
    and leaves the environment unchanged. With ``actuator_tau > 0`` the force follows the
    command through a first-order lag.

    With ``actuation="semi_active"`` the two actions set the coefficients of two
    controllable dampers instead, ``c_i = damper_min + (a_i + 1) / 2 (damper_max -
    damper_min)`` (N s/m), and the force is ``u_i = -c_i dl_i'``: it opposes the deflection
    rate, so the dampers can only dissipate energy. The defaults, 500 to 4000 N s/m at the
    wheel, are set by damping ratio (no damper data sheet is cited): at the built-in cars'
    corners they give 0.07-0.11 soft and 0.59-0.88 firm, either side of the 0.2-0.4 of a
    passive passenger-car damper, as a controllable (CDC or MR) damper spans soft to firm
    around the passive tune; the paper has no semi-active damper. The coefficient follows
    the command through the first-order lag of ``actuator_tau``. The command is held over
    the control step; the force of each ``sim_dt`` substep uses the deflection rate at its
    start (held over the substep like the active force), and ``info["actuator_power"]`` (W,
    the mean over the step of ``u_1 dl_1' + u_2 dl_2'`` with that same rate) is ``-c_1
    dl_1'^2 - c_2 dl_2'^2 <= 0``. The zero action (the mid coefficient) drives the warm-up.

    ## Observation Space

    ``Box(-50, 50, (n,), float32)``, each entry a physical value divided by a fixed scale,
    clipped to +-50. ``"blind"`` (n = 12) holds only what a car measures:

    | Num | Observation                                   | Scale        |
    |-----|-----------------------------------------------|--------------|
    | 0   | front suspension deflection z_b1 - z_w1 (m)   | 0.05 m       |
    | 1   | rear suspension deflection z_b2 - z_w2 (m)    | 0.05 m       |
    | 2   | front deflection rate (m/s)                   | 0.5 m/s      |
    | 3   | rear deflection rate (m/s)                    | 0.5 m/s      |
    | 4   | body vertical acceleration, front mount       | 5 m/s^2      |
    | 5   | body vertical acceleration, rear mount        | 5 m/s^2      |
    | 6   | seat (driver) vertical acceleration           | 5 m/s^2      |
    | 7   | front wheel acceleration                      | 50 m/s^2     |
    | 8   | rear wheel acceleration                       | 50 m/s^2     |
    | 9   | front actuator force (N)                      | max_force    |
    | 10  | rear actuator force (N)                       | max_force    |
    | 11  | vehicle speed (m/s)                           | 30 m/s       |

    With ``actuation="semi_active"``, entries 9 and 10 are the front and rear damper
    coefficients acting now (N s/m, after the lag) over ``damper_max``, and two entries
    close the observation (n = 14 blind): the front and rear coefficients commanded for the
    last control step (before the lag) over ``damper_max``.

    With ``P = preview_steps``, ``"oracle"``, ``"estimated"`` and ``"oracle_rear"`` append

    | Num             | Observation                                              | Scale  |
    |-----------------|----------------------------------------------------------|--------|
    | 12 .. 11+P      | rear-wheel road at t + i control_dt, i = 1..P, minus now  | 0.02 m |
    | 12+P .. 11+2P   | validity mask of those entries (1 or 0)                   | 1      |
    | 12+2P           | front-wheel road now minus rear-wheel road now            | 0.02 m |

    and ``"oracle"`` also the look-ahead upper bound

    | Num             | Observation                                              | Scale  |
    |-----------------|----------------------------------------------------------|--------|
    | 13+2P .. 12+3P  | front-wheel road at t + i control_dt minus rear-wheel now | 0.02 m |

    Road entries are relative to the road under the rear wheel now, ``h_2(t)``: a blind
    estimate knows the road only within a band (no inertial sensor sees road elevation at
    very low frequency), and differences over a wheelbase cancel its slow drift; the
    oracle is given the same differences of the true road.

    ``"oracle"`` gives the true road, the front-wheel preview included, which no estimate
    from the car's sensors can hold; ``"oracle_rear"`` the true road in the entries of the
    estimated mode (what a perfect estimator would give); ``"estimated"`` the road estimated
    online from the (noisy) sensors, the actuator forces and the measured speed by the plug-in
    ``estimator`` (a :class:`road_env.estimator.RoadEstimator`; by default
    ``"wheel_eom_delay"``, least squares on each wheel's equation of motion with an online
    wheelbase-delay estimate, the streaming form of the blind road identification), whose
    current estimates are also in ``info["road_estimate"]`` beside ``info["road"]``.
    ``observation="ica"`` is the estimated mode with the paper's independent component
    analysis, ``estimator="paper_ica"``. Validity rule, in every preview mode alike:
    an estimator cannot know the rear road further ahead than the wheelbase delay
    ``(l_1 + l_2) / speed``, so preview entries with ``i control_dt`` beyond it are 0 with
    mask 0; while the estimator warms up (``estimator.ready`` False) every preview entry,
    its mask and the current front-road entry are 0.

    Sensor noise (``sensor_noise`` times the RMS of :data:`road_env.observation.NOMINAL_NOISE`:
    0.1 mm on deflections, 1 mm/s on rates, 0.05 m/s^2 on accelerations, Gaussian) and the
    measured speed's bias (per drive, uniform within ``+-speed_bias_range``, or the reset
    option ``speed_bias``) and noise (``speed_noise``, relative RMS per control step) are
    drawn from a generator spawned from the env's ``np_random`` at each new drive. The
    registered id sets ``sensor_noise=1``, ``speed_bias_range=0.02`` and
    ``speed_noise=0.005`` in every mode; the class defaults measure exactly. The speed entry
    shows the measured speed; the estimator receives it and never the true one.

    With ``params_distribution`` (a :class:`road_env.params.ParamsDistribution`, or
    ``"default"`` for ``ParamsDistribution.default()``) every new drive (not a continued
    episode) has a vehicle of its own: the fields of the distribution drawn uniformly around
    ``params`` (masses with payload, tyre stiffness with pressure, damping with wear; the
    geometry stays), from a generator spawned from the env's ``np_random``, and reported in
    ``reset``'s ``info["params"]`` (``{field: value}``). The road estimator is given
    ``params`` and never sees the draws.

    ## Rewards

    REWARD_TERMS_DOC

    ## Starting State

    A *drive* starts at the static equilibrium on the initial road elevations, at rest, with
    the consistent initial acceleration, on a new road drawn from the env's ``np_random``;
    with ``warmup_seconds > 0`` the car then drives passively for that long before the
    first episode's t = 0 (the registered id uses 10 s, in every observation mode alike:
    the car starts driving, and the online estimator has seen enough road to be ready).

    An *episode* is a window of a drive. ``reset()`` without seed and options after an
    episode that did not terminate begins the next episode where the car is (the car, its
    road, the comfort filter and the estimator carry on; the returned observation is the
    drive's current one), so only a new drive pays for the warm-up. A new drive starts on
    the first reset, on ``reset(seed=...)``, on ``reset(options=...)``, after a
    termination, with a road event, and on every reset when ``continue_drive=False``.
    ``options`` may set ``road_class`` ("A".."H"), ``speed`` (m/s), ``speed_bias``,
    ``event`` ("none", "bump", "pothole") with ``event_height`` (m), ``event_length`` (m)
    and ``event_time`` (s after t = 0, when the front wheel reaches it) for the new drive.

    ## Episode End

    Truncation after ``episode_seconds`` (the environment counts its steps itself; the
    registration sets no ``max_episode_steps``). Termination only for a physically
    meaningless state: suspension travel beyond ``bump_stop`` (default 1 m: far outside any
    car, where the paper's springs, which have no stop, stop meaning anything; the paper's
    2 %-damped car reaches 0.25-0.6 m on class E roads, so a tighter stop would end most
    passive episodes there; ``rattle_space`` is the practical limit, scored in the reward
    and the evaluation), a Newton-Raphson failure or a non-finite state, with
    ``info["error"]`` saying which (the observation is then the last valid state).

    ## Arguments

    Every argument is a field of :class:`road_env.config.HalfCarConfig` (defaults of the
    class, and what the registered id sets):

    ARGUMENTS_TABLE

    ## Vectorized environment

    ``gym.make_vec("road_env/HalfCar-v0", num_envs=N, vectorization_mode="vector_entry_point")``
    builds :class:`road_env.vector_env.HalfCarVectorEnv`: the same compiled step over a batch
    (this env is a batch of one), ``autoreset_mode`` ``NEXT_STEP`` (default) or ``SAME_STEP``
    (``final_obs`` in the infos). Sub-env i seeded with
    ``seed + i`` matches this env seeded ``seed + i`` step for step.

    ## Version History

    * v0: initial version.

    Examples
    --------
    >>> import gymnasium as gym, road_env
    >>> env = gym.make("road_env/HalfCar-v0", observation="blind")
    >>> obs, info = env.reset(seed=0)
    >>> obs.shape
    (12,)
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 100}

    def __init__(
        self,
        params: VehicleParams | None = None,
        params_distribution: ParamsDistribution | str | None = None,
        road_class: str = "A",
        speed: float = 20.0,
        road_method: str = "white_noise",
        sim_dt: float = 1e-3,
        control_dt: float = 1e-2,
        episode_seconds: float = 10.0,
        observation: str = "blind",
        preview_steps: int = 10,
        sensor_noise: float = 0.0,
        max_force: float = 1500.0,
        actuator_tau: float = 0.0,
        actuation: str = "active",
        damper_min: float = 500.0,
        damper_max: float = 4000.0,
        rattle_space: float = 0.1,
        bump_stop: float = 1.0,
        w_comfort: float = 1.0,
        w_travel: float = 1.0,
        w_tyre_load: float = 1.0,
        w_actuator: float = 0.01,
        termination_penalty: float = 100.0,
        warmup_seconds: float = 0.0,
        continue_drive: bool = True,
        speed_bias_range: float = 0.0,
        speed_noise: float = 0.0,
        integrator: IntegratorSettings | None = None,
        estimator: Callable[..., RoadEstimator] | str | None = None,
        render_mode: str | None = None,
    ) -> None:
        config = HalfCarConfig(
            params=VehicleParams() if params is None else params,
            params_distribution=params_distribution, road_class=road_class,
            speed=speed, road_method=road_method, sim_dt=sim_dt, control_dt=control_dt,
            episode_seconds=episode_seconds, observation=observation,
            preview_steps=preview_steps, sensor_noise=sensor_noise, max_force=max_force,
            actuator_tau=actuator_tau, actuation=actuation, damper_min=damper_min,
            damper_max=damper_max, rattle_space=rattle_space, bump_stop=bump_stop,
            w_comfort=w_comfort, w_travel=w_travel, w_tyre_load=w_tyre_load,
            w_actuator=w_actuator, termination_penalty=termination_penalty,
            warmup_seconds=warmup_seconds, continue_drive=continue_drive,
            speed_bias_range=speed_bias_range, speed_noise=speed_noise,
            integrator=IntegratorSettings() if integrator is None else integrator,
            estimator=estimator,
        )
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be None or one of {self.metadata['render_modes']}, "
                f"got {render_mode!r}"
            )
        self.config = config
        self.render_mode = render_mode
        self.core = HalfCarCore(config, 1)
        self.action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.observation_space = spaces.Box(-OBS_BOUND, OBS_BOUND, (self.core.obs_dim,),
                                            np.float32)
        self._active = self.core.all_active
        self._action = np.zeros((1, 2))
        self._needs_reset = True
        self._drive_alive = False
        self._settings = self.core.check_options(None)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        settings = self.core.check_options(options)
        super().reset(seed=seed)
        if self._continues(seed, options):
            self.core.continue_drive([0])
        else:
            self.core.reset([0], [self.np_random], [settings])
            self._settings = settings
        self._drive_alive = True
        self._needs_reset = False
        info = {"road": self.core.road_now(0), "road_class": self._settings["road_class"],
                "speed": self._settings["speed"]}
        if self.config.params_distribution is not None:
            info["params"] = self.core.params_of(0)
        return self.core.obs[0].copy(), info

    def _continues(self, seed: int | None, options: dict[str, Any] | None) -> bool:
        """Whether this reset begins the next episode of the current drive (see Starting
        State): no seed, no options, a drive that did not terminate, no road event."""
        return (self.config.continue_drive and seed is None and options is None
                and self._drive_alive and self._settings["event"] == "none")

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self._needs_reset:
            raise RuntimeError("call reset() before step(), and after an episode ends")
        self._action[0] = check_action(action, (2,))
        core = self.core
        reward = core.step(self._action, self._active).item(0)
        info: dict[str, Any] = {
            "reward_terms": dict(zip(REWARD_TERMS, core.terms[0].tolist(), strict=True)),
            "road": core.road_now(0),
            "newton_iterations": core.iters.item(0),
            "actuator_power": core.power.item(0),
        }
        terminated = core.status.item(0) != 0
        if core.estimator is not None:
            info["road_estimate"] = core.road_estimate[0].copy()
        if terminated:
            info["error"] = core.error_message(0)
        truncated = core.steps.item(0) >= core.n_steps
        self._needs_reset = terminated or truncated
        self._drive_alive = not terminated
        return core.obs[0].copy(), reward, terminated, truncated, info

    def close(self) -> None:
        self.core.close()
        super().close()

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            gym.logger.warn("render() called without render_mode; pass render_mode='rgb_array'")
            return None
        from road_env.rendering import render_half_car

        return render_half_car(self.core, 0)


def _docstring(doc: str) -> str:
    """The env docstring with its generated parts: the reward terms of :mod:`road_env.reward`
    and the arguments table of :func:`road_env.config.arguments_table`."""
    from road_env import reward

    rewards = reward.__doc__.split("\n\n")[1:3]  # the sum and the list of terms
    pad = "\n    "
    return (doc.replace("REWARD_TERMS_DOC", pad.join("\n\n".join(rewards).splitlines()))
            .replace("ARGUMENTS_TABLE", pad.join(arguments_table().splitlines())))


HalfCarEnv.__doc__ = _docstring(HalfCarEnv.__doc__)
