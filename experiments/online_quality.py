"""``python -m experiments.online_quality``: the online road estimate against the online target.

The online target: band-limited (0.5-20 Hz) MAC at least 0.9 between
``info["road_estimate"]`` and ``info["road"]`` over the last 40 s of a 60 s episode, ISO
classes A-E, 10-30 m/s, on a passive car and under control. This command measures it.

Protocol (one episode per cell, nothing tuned per cell)
-------------------------------------------------------
* Environment: :class:`road_env.half_car_env.HalfCarEnv` with ``observation="estimated"``,
  ``estimator=`` the ``--estimator`` name (default ``"wheel_eom_delay"``, its defaults), the
  reset option ``speed_bias`` of ``--speed-bias`` if given, the given
  ``road_class``, ``speed``, ``sensor_noise`` (1.0 = the nominal noise) and
  ``episode_seconds``, reset with ``seed``: every policy drives the same road and the same
  sensor-noise draws start from the same state.
* Record: ``info["road"]`` and ``info["road_estimate"]`` after every step, so a 100 Hz
  series (``control_dt`` = 10 ms) of ``episode_seconds / control_dt`` samples. The estimate
  is 0 during the estimator's warm-up, which lies outside the scored window by default.
* Score: both series are band-passed over the **whole record** by
  :func:`estimators.metrics.bandpass` (zero-phase Butterworth, order 4, 0.5-20 Hz: the
  filter of :func:`estimators.metrics.band_mac`), then :func:`estimators.metrics.mac` and
  :func:`estimators.metrics.relative_error` are taken on the **last** ``score_seconds``,
  front and rear. This is ``band_mac``/``band_relative_error`` restricted to the tail
  instead of their symmetric ``trim``: filtering the whole record keeps the warm-up step
  and the start-up edge transient out of the scored window; the end of the record still
  carries scipy's odd-extension edge effect (same on both signals), exactly as in
  :func:`estimators.identification.score` used by ``python -m experiments.compare``. The
  estimate is scored in its own sign and scale (no alignment): the relative error is
  ``100 ||band(h) - band(h_hat)|| / ||band(h)||`` in percent.
* Policies, all fed the ``"estimated"`` observation:

  ``passive``
      zero action.
  ``random``
      uniform in [-1, 1]^2, drawn each step from ``numpy.random.default_rng(seed)``
      (a fresh Generator per episode, so every cell sees the same action sequence).
  ``skyhook``
      :class:`agents.baselines.Skyhook` with ``c_sky = 2000`` N s/m (fixed, not the tuned
      gain), reading the first 12 entries of the observation, which are the ``"blind"``
      layout: ``u_i = -c_sky v_bi`` with the body velocity at mount i from a leaky integral
      of the measured mount acceleration, divided by ``max_force`` (1500 N) and clipped to
      [-1, 1]. Causal; it never reads the road estimate.

* Robustness: the ``passive`` cells again with the drifted vehicle of
  :func:`estimators.identification.perturbed_params` (body mass +25 %, tyre stiffness
  -15 %), passed as ``params=`` to the env (the estimator is blind, it is not told).

A cell meets the target when the worse wheel's band MAC is at least 0.9 (the online
target is on the MAC only; the band relative error is reported beside it).

Preview entries: every rear-preview entry of the observation that is valid over the whole
scored tail is scored raw against the oracle's same entry (:func:`score_entries`), with the
bound of what an estimate exact in the band the 100 Hz sensors observe reaches; the second
table gives each cell's worst entry, the JSON all of them (target: MAC >= 0.9 for classes
B-E).

Outputs in ``--out``: ``online_quality.md`` (the tables and the summary line) and
``online_quality.json`` (settings, every cell's front and rear numbers, the runtime), both
written atomically (temporary file + :func:`os.replace`). The tables are printed.

Runtime: one 60 s episode takes about 0.5 s (about 12 k steps/s with the estimator, one
core); the default grid (3 policies x 5 classes x 5 speeds + 25 perturbed passive cells =
100 episodes) took 56-116 s on the shared 2-core machine, plus numba compilation when the
estimator's cache is cold.
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from estimators.identification import perturbed_params
from estimators.metrics import bandpass, mac, relative_error
from experiments._io import atomic_write_text
from road_env.validation import check_nonnegative, check_positive

__all__ = [
    "BAND",
    "ESTIMATOR",
    "POLICIES",
    "SKYHOOK_C",
    "TARGET_MAC",
    "estimator_options",
    "estimator_problem",
    "main",
    "run",
    "run_episode",
    "score_tail",
    "shelf_option",
    "summarise",
]

TARGET_MAC = 0.9
"""The quality target: worse-wheel band MAC at least this."""
BAND = (0.5, 20.0)
"""Scoring band [Hz]."""
ESTIMATOR = "wheel_eom_delay"
"""The env's estimator plug-in under test by default (a registry name)."""
SKYHOOK_C = 2000.0
"""Skyhook damping of the ``skyhook`` policy [N s/m]."""
POLICIES = ("passive", "random", "skyhook")
"""Policy names accepted by ``--policies``."""
ROAD_CLASSES = "ABCDEFGH"


def _make_policy(name: str, env: Any, seed: int) -> Callable[[NDArray, bool], NDArray]:
    """Build the policy ``act(obs, first) -> action`` of ``name`` for ``env``.

    Parameters
    ----------
    name : str
        One of :data:`POLICIES`.
    env : HalfCarEnv
        The environment (its ``config`` gives ``max_force``, ``control_dt``, the vehicle and
        ``preview_steps``).
    seed : int
        Seed of the ``random`` policy's Generator.

    Returns
    -------
    callable
        ``act(obs, first)``: the action (2,) float32 for observation ``obs``; ``first`` is
        True on the episode's first observation.
    """
    if name == "passive":
        zero = np.zeros(2, dtype=np.float32)
        return lambda obs, first: zero
    if name == "random":
        rng = np.random.default_rng(seed)
        return lambda obs, first: rng.uniform(-1.0, 1.0, 2).astype(np.float32)
    if name == "skyhook":
        from agents.baselines import Skyhook
        from agents.controller import obs_dim

        cfg = env.config
        sky = Skyhook(c_sky=SKYHOOK_C, preview_steps=cfg.preview_steps,
                      control_dt=cfg.control_dt, max_force=cfg.max_force, params=cfg.params)
        n_blind = obs_dim("blind", cfg.preview_steps)

        def act(obs: NDArray, first: bool) -> NDArray:
            action, _ = sky.predict(obs[:n_blind], episode_start=np.array([first]))
            return action

        return act
    raise ValueError(f"unknown policy {name!r}; choose from {list(POLICIES)}")


def run_episode(
    road_class: str,
    speed: float,
    policy: str = "passive",
    seed: int = 0,
    episode_seconds: float = 60.0,
    sensor_noise: float = 1.0,
    params: Any = None,
    estimator: str | Callable[..., Any] = ESTIMATOR,
    speed_bias: float | None = None,
    randomise: bool = False,
) -> dict[str, Any]:
    """Run one ``"estimated"`` episode and record the true and estimated road every step.

    Parameters
    ----------
    road_class : str
        ISO 8608 class.
    speed : float
        Vehicle speed [m/s].
    policy : str, default "passive"
        One of :data:`POLICIES`.
    seed : int, default 0
        Seed of ``env.reset`` (road and sensor noise) and of the ``random`` policy.
    episode_seconds : float, default 60.0
        Episode length [s].
    sensor_noise : float, default 1.0
        The env's sensor-noise multiplier (1.0 = the nominal noise).
    params : VehicleParams, optional
        Vehicle (the paper's by default).
    estimator : str or callable, default :data:`ESTIMATOR`
        The env's ``estimator`` plug-in (a registered name or a factory).
    speed_bias : float, optional
        The reset option ``speed_bias`` (relative odometry bias of the measured speed).
    randomise : bool, default False
        Draw the episode's vehicle around ``params`` (``params_distribution="default"``);
        the estimator is not told the draw.

    Returns
    -------
    dict
        ``road`` and ``estimate`` (n, 2) [m] after each step, ``preview`` and
        ``preview_valid`` (n, P) the observation's rear-preview entries [m] and their
        masks as the agent sees them, ``action`` (n, 2) the actions applied, ``dt`` (the
        control step) [s], ``lag`` (the true wheelbase delay, for scoring only) [samples],
        ``delay`` (n,) the wheelbase delay the estimator used after each step [s] (empty
        for an estimator without a ``delay`` attribute), ``coefficients`` its corner
        coefficients after each step (``wheel_eom_delay``'s: (n, 2, 5), front and rear;
        empty for an estimator without a ``coefficients`` attribute),
        ``terminated`` (bool), ``error`` (str or None) and ``seconds``
        (wall time).
    """
    from road_env.half_car_env import HalfCarEnv

    start = time.perf_counter()
    env = HalfCarEnv(params=params, observation="estimated", estimator=estimator,
                     road_class=road_class, speed=speed, sensor_noise=sensor_noise,
                     episode_seconds=episode_seconds,
                     params_distribution="default" if randomise else None)
    from road_env.observation import N_BLIND, ROAD_SCALE

    act = _make_policy(policy, env, seed)
    options = None if speed_bias is None else {"speed_bias": float(speed_bias)}
    obs, _ = env.reset(seed=seed, options=options)
    npv = env.config.preview_steps
    road, estimate, actions, preview, valid, delay, coef = [], [], [], [], [], [], []
    est = env.core.estimator
    has_delay = hasattr(est, "delay")
    has_coef = hasattr(est, "coefficients")
    first, terminated, truncated, error = True, False, False, None
    while not (terminated or truncated):
        action = act(obs, first)
        obs, _, terminated, truncated, info = env.step(action)
        first = False
        actions.append(action)
        road.append(info["road"])
        estimate.append(info["road_estimate"])
        preview.append(obs[N_BLIND:N_BLIND + npv] * ROAD_SCALE)
        valid.append(obs[N_BLIND + npv:N_BLIND + 2 * npv] > 0.5)
        if has_delay:
            delay.append(float(est.delay[0]))
        if has_coef:
            coef.append(np.array(est.coefficients[0], dtype=np.float64))
        if terminated:
            error = info.get("error")
    car = env.core.car_params[0]
    lag = car.wheelbase / (env.config.speed * env.config.control_dt)
    env.close()
    return {"road": np.array(road), "estimate": np.array(estimate),
            "preview": np.array(preview, dtype=np.float64), "preview_valid": np.array(valid),
            "action": np.array(actions), "dt": float(env.config.control_dt),
            "lag": float(lag), "delay": np.array(delay),
            "coefficients": np.array(coef) if coef else np.zeros(0),
            "terminated": terminated, "error": error,
            "seconds": time.perf_counter() - start}


def score_tail(
    road: NDArray, estimate: NDArray, dt: float, score_seconds: float,
    band: tuple[float, float] = BAND,
) -> dict[str, list[float]]:
    """Band-pass the whole record, then score the last ``score_seconds``.

    Parameters
    ----------
    road, estimate : ndarray, shape (n, 2)
        True and estimated road [m], front and rear.
    dt : float
        Sampling step [s].
    score_seconds : float
        Length of the scored tail [s]; at most the record's length.
    band : (float, float), default :data:`BAND`
        Pass band [Hz].

    Returns
    -------
    dict
        ``{"mac": [front, rear], "relative_error": [front, rear]}`` (error in %, the
        estimate in its own sign and scale).

    Raises
    ------
    ValueError
        If the tail is longer than the record or shorter than 2 samples, or from
        :func:`estimators.metrics.bandpass` and :func:`estimators.metrics.mac` (e.g. an
        all-zero estimate in the tail).
    """
    k = int(round(score_seconds / dt))
    if k < 2 or k > len(road):
        raise ValueError(
            f"score_seconds={score_seconds!r} s is {k} samples; the record has {len(road)} "
            f"(dt={dt!r} s) and at least 2 are needed"
        )
    y = bandpass(road, dt, band)[-k:]
    e = bandpass(estimate, dt, band)[-k:]
    return {"mac": np.atleast_1d(mac(y, e)).tolist(),
            "relative_error": np.atleast_1d(relative_error(y, e)).tolist()}


SAMPLE_TAPS = 16
"""Front samples (at most) of the sample bound's reading, around its read point."""
SAMPLE_REAR = 4
"""Past rear samples of the sample bound's reading besides the reference."""


def sample_bound(road: NDArray, lag: float, i: int, t: NDArray) -> float:
    """MAC of the best linear reading of the exact samples for preview entry ``i``.

    At each step ``k`` of ``t`` the oracle's entry ``h_2(t_k + i dt) - h_2(t_k)`` is fitted
    by least squares, on those steps themselves, as a linear combination of the true front
    samples ``h_1(t_j) - h_2(t_k)`` known then (``j <= k``; up to :data:`SAMPLE_TAPS`
    around the read point ``k + i - lag``) and the true past rear samples
    ``h_2(t_{k-q}) - h_2(t_k)``, q = 1..:data:`SAMPLE_REAR`. What any estimator exact at the
    100 Hz sample instants reaches with a fixed linear reading: at a fractional ``lag`` the
    front samples carry road content from above the Nyquist frequency at the wrong phase
    for the read point, and no reading of them moves it.
    """
    b0 = int(np.floor(lag - i + 1e-9))
    lo = max(0, b0 - SAMPLE_TAPS // 2 + 1)  # samples back from t_k: only known ones
    back = range(lo, lo + SAMPLE_TAPS)
    ref = road[t, 1]
    cols = [road[t - j, 0] - ref for j in back]
    cols += [road[t - q, 1] - ref for q in range(1, SAMPLE_REAR + 1)]
    a = np.column_stack(cols)
    y = road[t + i, 1] - ref
    w, *_ = np.linalg.lstsq(a, y, rcond=None)
    return float(mac(y, a @ w))


def delay_error(delay: NDArray, true_delay: float, dt: float,
                score_seconds: float) -> dict[str, float] | None:
    """The estimator's wheelbase delay against the true one over the scored tail.

    Parameters
    ----------
    delay : ndarray, shape (n,)
        The delay the estimator used after each step [s] (empty: not reported).
    true_delay : float
        wheelbase / true speed [s].
    dt : float
        Control step [s].
    score_seconds : float
        Scored tail [s].

    Returns
    -------
    dict or None
        ``mean`` and ``max_abs``: the relative error ``delay / true_delay - 1`` [%], mean
        and largest magnitude over the tail; None without a delay record.
    """
    if delay.size == 0:
        return None
    tail = delay[-int(round(score_seconds / dt)):]
    rel = 100.0 * (tail / true_delay - 1.0)
    return {"mean": float(rel.mean()), "max_abs": float(np.abs(rel).max())}


def score_entries(
    road: NDArray, preview: NDArray, valid: NDArray, dt: float, score_seconds: float,
    band: tuple[float, float] = BAND, lag: float | None = None,
) -> dict[str, list[float]]:
    """MAC and relative error of every valid preview entry against the oracle's entry.

    Entry i (1-based) at step k is what the agent sees, ``h_2(t_k + i dt) - h_2(t_k)``
    estimated; the oracle's is the same difference of the true rear road, from the record
    (``road[k + i, 1] - road[k, 1]``). Both are scored raw (no band) over the last
    ``score_seconds`` (less the last i samples, which have no oracle). The **bound** of an
    entry is the MAC of the oracle's entry band-passed to the band the 100 Hz sensors
    observe (from the scoring band's low edge ``band[0]``, below which no inertial sensor
    resolves the road, to just below the 50 Hz Nyquist frequency, ``0.49 / dt``) against
    the oracle's entry itself: what an estimate exact in that band and empty outside it
    reaches. Given the true wheelbase delay ``lag`` [samples], each entry also gets the
    **sample bound** of :func:`sample_bound` (``sample_bound_mac``; NaN without ``lag``).

    Returns
    -------
    dict
        ``entries`` (1-based indices of the entries valid throughout the tail), and per
        entry ``mac``, ``relative_error`` [%], ``bound_mac`` and ``sample_bound_mac``.
    """
    n = len(road)
    k = int(round(score_seconds / dt))
    if k < 2 or k > n:
        raise ValueError(f"score_seconds={score_seconds!r} s is {k} samples; the record has {n}")
    rear = road[:, 1]
    rear_band = bandpass(rear, dt, (band[0], 0.49 / dt))
    out: dict[str, list[float]] = {"entries": [], "mac": [], "relative_error": [],
                                   "bound_mac": [], "sample_bound_mac": []}
    for m in range(preview.shape[1]):
        i = m + 1
        tail = slice(n - k, n - i)
        if n - i - (n - k) < 2 or not valid[tail, m].all():
            continue
        t = np.arange(n - k, n - i)
        oracle = rear[t + i] - rear[t]
        est = preview[t, m]
        band_oracle = rear_band[t + i] - rear_band[t]
        out["entries"].append(i)
        out["mac"].append(float(mac(oracle, est)) if np.any(est) else 0.0)
        out["relative_error"].append(float(relative_error(oracle, est)))
        out["bound_mac"].append(float(mac(oracle, band_oracle)))
        out["sample_bound_mac"].append(math.nan if lag is None
                                       else sample_bound(road, lag, i, t))
    return out


def run(
    classes: str = "ABCDE",
    speeds: Sequence[float] = (10.0, 15.0, 20.0, 25.0, 30.0),
    policies: Sequence[str] = POLICIES,
    seed: int = 0,
    episode_seconds: float = 60.0,
    score_seconds: float = 40.0,
    sensor_noise: float = 1.0,
    perturbed: bool = True,
    progress: Callable[[str], None] | None = None,
    estimator_options: dict[str, Any] | None = None,
    estimator: str = ESTIMATOR,
    speed_bias: float | None = None,
    randomise: bool = False,
) -> dict[str, Any]:
    """Score every cell; the ``passive`` cells also with the perturbed vehicle.

    Parameters
    ----------
    classes : str, default "ABCDE"
        ISO 8608 classes, one letter each.
    speeds : sequence of float, default (10, 15, 20, 25, 30)
        Speeds [m/s].
    policies : sequence of str, default :data:`POLICIES`
        Policies to run.
    seed : int, default 0
        Seed of every episode (road, noise, random policy).
    episode_seconds : float, default 60.0
        Episode length [s].
    score_seconds : float, default 40.0
        Scored tail [s], at most ``episode_seconds``.
    sensor_noise : float, default 1.0
        Sensor-noise multiplier.
    perturbed : bool, default True
        Also run the ``passive`` cells (if ``"passive"`` is in ``policies``) with
        :func:`estimators.identification.perturbed_params`.
    progress : callable, optional
        Called with a one-line message after each cell.
    estimator_options : dict, optional
        Keyword arguments of the estimator's factory other than its defaults (e.g.
        ``{"instrument_band": (4.0, 12.0)}`` for ``wheel_eom_delay``).
    estimator : str, default :data:`ESTIMATOR`
        Registry name of the estimator.
    speed_bias : float, optional
        Reset option ``speed_bias`` of every episode (e.g. -0.03).
    randomise : bool, default False
        Every episode's vehicle drawn around its car (``params_distribution="default"``).

    Returns
    -------
    dict
        Settings, ``cells`` (one dict per episode: ``car`` "nominal" or "perturbed",
        ``policy``, ``class``, ``speed``, ``mac`` and ``relative_error`` [front, rear],
        ``worse_mac`` (``None`` where the episode terminated early), ``meets_target``,
        ``delay_error`` (:func:`delay_error`), ``terminated``, ``error``, ``steps``,
        ``seconds``) and
        ``seconds`` (total wall time).
    """
    from road_env.estimator import resolve_estimator

    start = time.perf_counter()
    factory: str | Callable[..., Any] = estimator
    if estimator_options:
        factory = functools.partial(resolve_estimator(estimator), **estimator_options)
    runs = [("nominal", None, p) for p in policies]
    if perturbed and "passive" in policies:
        runs.append(("perturbed", perturbed_params(), "passive"))
    cells = []
    for car, params, policy in runs:
        for cls in classes:
            for speed in speeds:
                ep = run_episode(cls, speed, policy, seed, episode_seconds, sensor_noise,
                                 params, factory, speed_bias, randomise)
                cell: dict[str, Any] = {"car": car, "policy": policy, "class": cls,
                                        "speed": float(speed), "terminated": ep["terminated"],
                                        "error": ep["error"], "steps": len(ep["road"]),
                                        "seconds": ep["seconds"]}
                if ep["terminated"]:
                    cell.update(mac=None, relative_error=None, worse_mac=None,
                                meets_target=False, preview=None, worst_entry=None)
                else:
                    s = score_tail(ep["road"], ep["estimate"], ep["dt"], score_seconds)
                    worse = min(s["mac"])
                    cell.update(s, worse_mac=worse, meets_target=bool(worse >= TARGET_MAC))
                    pv = score_entries(ep["road"], ep["preview"], ep["preview_valid"],
                                       ep["dt"], score_seconds, lag=ep["lag"])
                    cell["preview"] = pv
                    cell["delay_error"] = delay_error(ep["delay"], ep["lag"] * ep["dt"],
                                                      ep["dt"], score_seconds)
                    if pv["entries"]:
                        j = int(np.argmin(pv["mac"]))
                        cell["worst_entry"] = {"entry": pv["entries"][j], "mac": pv["mac"][j],
                                               "bound_mac": pv["bound_mac"][j],
                                               "sample_bound_mac":
                                                   pv["sample_bound_mac"][j],
                                               "relative_error": pv["relative_error"][j]}
                        cell["entries_meet_target"] = bool(pv["mac"][j] >= TARGET_MAC)
                        # Every entry below the target is one no reading of exact samples
                        # brings to it.
                        cell["misses_unreachable"] = all(
                            b < TARGET_MAC for m, b in zip(pv["mac"], pv["sample_bound_mac"],
                                                           strict=True) if m < TARGET_MAC)
                    else:
                        cell["worst_entry"] = None
                cells.append(cell)
                if progress is not None:
                    progress(f"{car:9s} {policy:8s} {cls} {speed:4g} m/s: worse-wheel MAC "
                             f"{_fmt(cell['worse_mac'])} ({ep['seconds']:.1f} s)")
    return {"command": "python -m experiments.online_quality", "estimator": estimator,
            "speed_bias": speed_bias, "randomise": randomise,
            "estimator_options": dict(estimator_options or {}),
            "classes": classes, "speeds": [float(s) for s in speeds],
            "policies": list(policies), "seed": seed, "episode_seconds": episode_seconds,
            "score_seconds": score_seconds, "sensor_noise": sensor_noise, "band": list(BAND),
            "filter": "estimators.metrics.bandpass, Butterworth order 4, zero phase, "
                      "whole record, then the last score_seconds",
            "skyhook_c": SKYHOOK_C, "target_mac": TARGET_MAC, "cells": cells,
            "seconds": time.perf_counter() - start}


def estimator_problem(options: dict[str, Any], estimator: str = ESTIMATOR) -> str | None:
    """Why ``estimator`` cannot be built with ``options`` (on the paper's car at the env's
    time steps), or None when it can: the check of the command-line options before any
    output is written."""
    from road_env.estimator import resolve_estimator
    from road_env.params import VehicleParams

    try:
        resolve_estimator(estimator)(n_envs=1, sim_dt=1e-3, control_dt=0.01,
                                     params=VehicleParams.paper(), preview_steps=10,
                                     **options)
    except (TypeError, ValueError) as err:
        return str(err)
    return None


def _shown_option(value: float | str | tuple[float, float]) -> str:
    """An option's value as typed: ``LO,HI`` for a band, a word as it is, else the number."""
    if isinstance(value, str):
        return value
    if isinstance(value, tuple):
        return ",".join(f"{v:g}" for v in value)
    return f"{value:g}"


def _fmt(x: float | None) -> str:
    """Three decimals, or "fail" for a cell whose episode terminated early (``None``)."""
    return "fail" if x is None else f"{x:.3f}"


def summarise(results: dict[str, Any]) -> str:
    """Markdown: worse-wheel band MAC per (car, policy, class) x speed, then the summary line.

    Parameters
    ----------
    results : dict
        The output of :func:`run`.

    Returns
    -------
    str
        The table (rows car/policy/class, columns speeds; "fail" marks an episode that
        terminated early), the worst band relative error per row, and the count of cells
        meeting the target.
    """
    cells = results["cells"]
    speeds = results["speeds"]
    head = ("| car | policy | class | " + " | ".join(f"{s:g} m/s" for s in speeds)
            + " | worst band rel. error % |")
    bias = results.get("speed_bias")
    vehicles = ", every episode's vehicle drawn" if results.get("randomise") else ""
    lines = [f"Estimator {results.get('estimator', ESTIMATOR)}, speed bias "
             f"{'none' if bias is None else f'{100 * bias:+g} %'}{vehicles}.", "",
             f"Worse-wheel band MAC ({results['band'][0]:g}-{results['band'][1]:g} Hz, last "
             f"{results['score_seconds']:g} s of {results['episode_seconds']:g} s, sensor "
             f"noise x{results['sensor_noise']:g}, seed {results['seed']}); "
             f"target >= {results['target_mac']:g}.", "",
             head, "|" + "---|" * (4 + len(speeds))]
    rows = list(dict.fromkeys((c["car"], c["policy"], c["class"]) for c in cells))
    for car, policy, cls in rows:
        sel = {c["speed"]: c for c in cells
               if (c["car"], c["policy"], c["class"]) == (car, policy, cls)}
        macs = [_fmt(sel[s]["worse_mac"]) if s in sel else "" for s in speeds]
        errs = [max(c["relative_error"]) for c in sel.values() if c["relative_error"]]
        err = f"{max(errs):.1f}" if errs else "fail"
        lines.append(f"| {car} | {policy} | {cls} | " + " | ".join(macs) + f" | {err} |")
    lines.append("")
    for car in dict.fromkeys(c["car"] for c in cells):
        sel = [c for c in cells if c["car"] == car]
        met = sum(c["meets_target"] for c in sel)
        worst = min(sel, key=lambda c: -1.0 if c["worse_mac"] is None else c["worse_mac"])
        lines.append(f"{car}: {met}/{len(sel)} cells meet worse-wheel band MAC >= "
                     f"{results['target_mac']:g}; worst {_fmt(worst['worse_mac'])} "
                     f"({worst['policy']}, class {worst['class']}, {worst['speed']:g} m/s).")
    met = sum(c["meets_target"] for c in cells)
    lines.append(f"All: {met}/{len(cells)} cells meet the target.")
    lines += ["", "Worst valid preview entry (what the agent sees, raw, against the oracle's "
              "entry): MAC (entry i; bound = MAC of the oracle's entry band-passed from "
              f"{results['band'][0]:g} Hz to 49 Hz, the band the 100 Hz sensors observe; "
              "sample bound = MAC of the best linear reading of the exact front and rear "
              "samples); target >= "
              f"{results['target_mac']:g} for classes B-E.", "",
              "| car | policy | class | " + " | ".join(f"{s:g} m/s" for s in speeds) + " |",
              "|" + "---|" * (3 + len(speeds))]
    def entry(cell: dict[str, Any] | None) -> str:
        w = None if cell is None else cell.get("worst_entry")
        return ("fail" if w is None else f"{w['mac']:.3f} (i{w['entry']}; "
                f"{w['bound_mac']:.3f}, {w.get('sample_bound_mac', math.nan):.3f})")

    lines += _speed_rows(cells, rows, speeds, entry)
    lines.append("")
    scored = [c for c in cells if c["class"] != "A"]
    ok = sum(bool(c.get("entries_meet_target")) for c in scored)
    bounded = sum(bool(not c.get("entries_meet_target") and c.get("misses_unreachable"))
                  for c in scored)
    worst = min(cells, key=lambda c: -1.0 if not c.get("worst_entry")
                else c["worst_entry"]["mac"])
    w = worst.get("worst_entry")
    lines.append(f"Preview entries: {ok}/{len(scored)} cells of classes B-E have every valid "
                 f"entry at MAC >= {results['target_mac']:g}; worst "
                 f"{_fmt(None if w is None else w['mac'])} "
                 f"({worst['car']}, {worst['policy']}, class {worst['class']}, "
                 f"{worst['speed']:g} m/s). In {bounded} more, every entry below it has a "
                 f"sample bound below {results['target_mac']:g}. Runtime "
                 f"{results['seconds']:.0f} s.")
    if any(c.get("delay_error") for c in cells):
        lines += ["", "The estimator's wheelbase delay against the true one over the scored "
                  "tail: mean relative error % (largest magnitude).", "",
                  "| car | policy | class | " + " | ".join(f"{s:g} m/s" for s in speeds)
                  + " |", "|" + "---|" * (3 + len(speeds))]

        def delay(cell: dict[str, Any] | None) -> str:
            d = None if cell is None else cell.get("delay_error")
            return "" if d is None else f"{d['mean']:+.2f} ({d['max_abs']:.2f})"

        lines += _speed_rows(cells, rows, speeds, delay)
    return "\n".join(lines)


def _speed_rows(cells: list[dict[str, Any]], rows: list[tuple[str, str, str]],
                speeds: Sequence[float], text: Callable[[dict[str, Any] | None], str]
                ) -> list[str]:
    """Table rows ``| car | policy | class | text(cell) per speed |`` (None: no such cell)."""
    out = []
    for car, policy, cls in rows:
        sel = {c["speed"]: c for c in cells
               if (c["car"], c["policy"], c["class"]) == (car, policy, cls)}
        out.append(f"| {car} | {policy} | {cls} | "
                   + " | ".join(text(sel.get(sp)) for sp in speeds) + " |")
    return out


def _speeds(text: str) -> tuple[float, ...]:
    try:
        speeds = tuple(float(s) for s in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"must be a comma list of speeds in m/s, e.g. 10,20,30; got {text!r}") from None
    if not all(math.isfinite(s) and s > 0 for s in speeds):
        raise argparse.ArgumentTypeError(f"speeds must be finite and > 0 m/s; got {text!r}")
    return speeds


def _band(text: str) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be LO,HI in Hz, e.g. 6,12; got {text!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo < hi):
        raise argparse.ArgumentTypeError(f"must be 0 < LO < HI, finite; got {text!r}")
    return lo, hi


def _shelf(text: str) -> tuple[float, float] | str:
    """``HZ,GAIN`` of a fit shelf, or ``none`` (no shelf)."""
    if text.strip().lower() == "none":
        return "none"
    try:
        corner, gain = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"must be HZ,GAIN, e.g. 2,0.25, or none; got {text!r}") from None
    if not (math.isfinite(corner) and corner > 0.0 and 0.0 < gain < 1.0):
        raise argparse.ArgumentTypeError(f"must be HZ > 0 and 0 < GAIN < 1; got {text!r}")
    return corner, gain


def shelf_option(value: tuple[float, float] | str) -> tuple[float, float] | None:
    """The estimator's ``fit_shelf`` for a parsed ``--fit-shelf`` (``none``: None)."""
    return None if value == "none" else value


_OPTION_OF_FLAG = {"instrument-band": "instrument_band", "fit-band": "band",
                   "fit-shelf": "fit_shelf", "preview-hp": "preview_hp", "settle": "settle"}


def estimator_options(ap: argparse.ArgumentParser, flags: dict[str, Any],
                      estimator: str = ESTIMATOR) -> dict[str, Any]:
    """The estimator's keyword arguments of the command-line ``flags`` given (``{flag:
    parsed value or None}``, flags of :data:`_OPTION_OF_FLAG`), in their order; if the
    estimator rejects them, ``ap.error`` naming the flags and their values (before any
    output is written)."""
    given = {flag: value for flag, value in flags.items() if value is not None}
    options = {_OPTION_OF_FLAG[flag]: shelf_option(value) if flag == "fit-shelf" else value
               for flag, value in given.items()}
    problem = estimator_problem(options, estimator) if options else None
    if problem:
        ap.error(", ".join(f"--{flag} {_shown_option(value)}" for flag, value in given.items())
                 + f": {problem}")
    return options


def _policies(text: str) -> tuple[str, ...]:
    names = tuple(p.strip() for p in text.split(","))
    bad = [p for p in names if p not in POLICIES]
    if bad:
        raise argparse.ArgumentTypeError(
            f"unknown policy {bad}; choose a comma list from {','.join(POLICIES)}")
    return tuple(dict.fromkeys(names))


def _classes(text: str) -> str:
    up = text.upper()
    if not up or any(c not in ROAD_CLASSES for c in up):
        raise argparse.ArgumentTypeError(f"must be ISO class letters A-H, e.g. ABCDE; got {text!r}")
    return "".join(dict.fromkeys(up))


def _float_arg(check: Callable[[str, object], float], requirement: str
               ) -> Callable[[str], float]:
    """An argparse type: a float that passes ``check`` (a road_env.validation check)."""
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a number; got {text!r}") from None
        try:
            return check("value", value)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"must be finite and {requirement}; got {text!r}") from None
    return parse


def _estimator(text: str) -> str:
    from road_env.estimator import available_estimators

    names = available_estimators()
    if text not in names:
        raise argparse.ArgumentTypeError(f"unknown estimator {text!r}; available: {names}")
    return text


def _bias(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number; got {text!r}") from None
    if not (math.isfinite(value) and abs(value) < 0.5):
        raise argparse.ArgumentTypeError(f"must be finite and within +-0.5; got {text!r}")
    return value


_positive = _float_arg(check_positive, "> 0")
_non_negative = _float_arg(check_nonnegative, ">= 0")


def main(argv: Sequence[str] | None = None) -> dict[str, Any]:
    """Command-line entry point; see the module docstring.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments (``sys.argv[1:]`` by default).

    Returns
    -------
    dict
        The results of :func:`run` as written to ``online_quality.json``.
    """
    ap = argparse.ArgumentParser(prog="python -m experiments.online_quality",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True, help="output directory")
    ap.add_argument("--classes", type=_classes, default="ABCDE", help="ISO classes (ABCDE)")
    ap.add_argument("--speeds", type=_speeds, default=(10.0, 15.0, 20.0, 25.0, 30.0),
                    help="comma list [m/s] (10,15,20,25,30)")
    ap.add_argument("--policies", type=_policies, default=POLICIES,
                    help="comma list from passive,random,skyhook (all)")
    ap.add_argument("--seed", type=int, default=0, help="seed of every episode (0)")
    ap.add_argument("--episode-seconds", type=_positive, default=60.0,
                    help="episode length [s] (60)")
    ap.add_argument("--score-seconds", type=_positive, default=40.0,
                    help="scored tail [s] (40)")
    ap.add_argument("--sensor-noise", type=_non_negative, default=1.0,
                    help="sensor-noise multiplier, 1 = nominal (1.0)")
    ap.add_argument("--instrument-band", type=_band, default=None, metavar="LO,HI",
                    help="wheel_eom_delay's instrument_band [Hz] (its default, 6,12)")
    ap.add_argument("--fit-band", type=_band, default=None, metavar="LO,HI",
                    help="wheel_eom_delay's band, the fit band [Hz] (its default, 0.5,20)")
    ap.add_argument("--fit-shelf", type=_shelf, default=None, metavar="HZ,GAIN",
                    help="wheel_eom_delay's fit_shelf: a first-order low shelf after the "
                         "fit band, corner HZ, low-frequency gain GAIN; none = no shelf "
                         "(its default)")
    ap.add_argument("--preview-hp", type=_non_negative, default=None, metavar="HZ",
                    help="wheel_eom_delay's preview_hp [Hz], 0 = off (its default)")
    ap.add_argument("--settle", type=_positive, default=None, metavar="S",
                    help="wheel_eom_delay's settle [s]: its delay fit's rows and candidate-lag "
                         "fits start this long after its body_start (its default, 2)")
    ap.add_argument("--estimator", type=_estimator, default=ESTIMATOR,
                    help=f"registered estimator name ({ESTIMATOR})")
    ap.add_argument("--speed-bias", type=_bias, default=None,
                    help="reset option speed_bias, relative, e.g. -0.03 (none)")
    ap.add_argument("--randomise", action="store_true",
                    help="draw every episode's vehicle (params_distribution='default')")
    args = ap.parse_args(argv)
    if args.score_seconds > args.episode_seconds:
        ap.error(f"--score-seconds ({args.score_seconds:g}) must not exceed "
                 f"--episode-seconds ({args.episode_seconds:g})")
    if args.out.exists() and not args.out.is_dir():
        ap.error(f"--out {str(args.out)!r} exists and is not a directory")
    options = estimator_options(ap, {
        "instrument-band": args.instrument_band, "fit-band": args.fit_band,
        "fit-shelf": args.fit_shelf, "preview-hp": args.preview_hp, "settle": args.settle},
        args.estimator)
    args.out.mkdir(parents=True, exist_ok=True)
    results = run(args.classes, args.speeds, args.policies, args.seed, args.episode_seconds,
                  args.score_seconds, args.sensor_noise,
                  progress=lambda msg: print(msg, flush=True), estimator_options=options,
                  estimator=args.estimator, speed_bias=args.speed_bias,
                  randomise=args.randomise)
    table = summarise(results)
    atomic_write_text(args.out / "online_quality.json", json.dumps(results, indent=1) + "\n")
    atomic_write_text(args.out / "online_quality.md", table + "\n")
    print(table)
    return results


if __name__ == "__main__":
    main()
