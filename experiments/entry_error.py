"""``python -m experiments.entry_error``: where the error of the estimated preview's entries
comes from, in one cell of the quality table.

``python -m experiments.online_quality`` scores every valid rear-preview entry against the
oracle's same entry and gives each a *sample bound*, what the best fixed linear reading of
the exact 100 Hz samples reaches. Where an entry misses 0.9 but its sample bound does not,
something between the exact samples and the observation costs the difference. This command
separates the candidates on one drive (``--class``, ``--speed``, ``--policy``, ``--seed``
and ``--speed-bias`` as in the quality command, ``--car`` the quality table's nominal or
perturbed car; the default estimator
``wheel_eom_delay``, its defaults but for the fit band ``--fit-band``, the fit's low
shelf ``--fit-shelf`` and the start of its delay rows ``--settle``):

* ``observed``: the entries as the agent sees them (sensor noise x1, the registered id's).
* ``no noise``: the same drive with ``sensor_noise=0`` (the road is the same: the noise has
  its own generator).
* ``read of exact samples``: the estimator's own reading, the 4-point Lagrange read of the
  front history ``lag - i`` samples back (:func:`estimators.history.lagrange4`), applied to
  the **true** front samples at the true delay, minus the true rear road now. If this
  reaches the sample bound, the reading is not what costs the entries.
* ``same, estimator's delay``: that read at the delay the estimator used at each step.
* ``sample bound``: :func:`experiments.online_quality.sample_bound`.

It also gives the front estimate's error (estimate minus road) against the road itself, RMS
in frequency bands (order-4 zero-phase Butterworth band-passes of the scored tail), with and
without noise: the band that dominates is where the estimate, not its reading, falls short.
And the corner coefficients the estimator used over the scored tail (``a_1..a_3`` of its
corner relation, mean and standard deviation), each against the linearised vehicle's
(``m_w / k_w``, ``-k_b / k_w``, ``-b_b / k_w`` of the car driven: read for this
comparison only, the estimator never sees them). ``a_4``, the force's, is left out: a
passive drive does not identify it.

Writes ``results.md`` and ``results.json`` to ``--out`` (atomically) and prints the tables.
About 3 s.
"""

from __future__ import annotations

import argparse
import functools
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from estimators.history import lagrange4
from estimators.identification import perturbed_params
from estimators.metrics import bandpass, mac
from experiments._cli import command_line
from experiments._io import publish_table
from experiments.online_quality import (
    ESTIMATOR,
    POLICIES,
    _band,
    _bias,
    _positive,
    _shelf,
    estimator_options,
    run_episode,
    sample_bound,
    score_entries,
)
from road_env.estimator import resolve_estimator
from road_env.params import VehicleParams

__all__ = [
    "CARS",
    "COEFFICIENTS",
    "ERROR_BANDS",
    "exact_read_entries",
    "linearised_coefficients",
    "main",
    "run",
    "tables",
]

ERROR_BANDS = ((0.5, 2.0), (2.0, 5.0), (5.0, 10.0), (10.0, 20.0), (20.0, 35.0), (35.0, 49.0))
"""Bands of the front estimate's error [Hz] (the last one up to just below 50 Hz Nyquist)."""


def exact_read_entries(road: NDArray, lag: NDArray, t: NDArray, i: int) -> NDArray:
    """Entry ``i`` (1-based) at the steps ``t`` as the estimator reads it, from the exact
    samples: the true front road ``lag[t] - i`` samples back, as
    :func:`estimators.history.preview_from_history` reads its history (4-point Lagrange
    interpolation on rows one newer to two older than the read point; linear within the
    newest sample; a read at or beyond the delay is the newest sample), minus the true rear
    road now. ``lag`` [samples] per step; each read must lie at most ``t - 2`` samples back
    (``ValueError`` otherwise)."""
    back = np.maximum(lag[t] - i, 0.0)
    b0 = np.floor(back).astype(np.int64)
    if np.any(t - b0 - 2 < 0):
        raise ValueError(f"entry {i} reads outside the record (lags {lag[t].min():.3f}-"
                         f"{lag[t].max():.3f} samples)")
    mu = back - b0
    wm, w0, w1, w2 = lagrange4(mu)
    front = road[:, 0]
    newer = front[np.minimum(t - b0 + 1, len(front) - 1)]
    four = wm * newer + w0 * front[t - b0] + w1 * front[t - b0 - 1] + w2 * front[t - b0 - 2]
    linear = (1.0 - mu) * front[t - b0] + mu * front[t - b0 - 1]
    return np.where(b0 >= 1, four, linear) - road[t, 1]


CARS = ("nominal", "perturbed")
"""The vehicles of ``--car``: the paper's, and the quality table's perturbed one."""

COEFFICIENTS = ("a_1", "a_2", "a_3")
"""The corner coefficients compared with the vehicle's (wheel acceleration, deflection,
deflection rate)."""


def linearised_coefficients(params: VehicleParams) -> list[list[float]]:
    """``[a_1, a_2, a_3]`` of the front and rear corner relation of the linearised vehicle:
    ``m_w / k_w``, ``-k_b / k_w``, ``-b_b / k_w`` per axle."""
    return [[params.m_w1 / params.k_w1, -params.k_b1 / params.k_w1, -params.b_b1 / params.k_w1],
            [params.m_w2 / params.k_w2, -params.k_b2 / params.k_w2, -params.b_b2 / params.k_w2]]


def _coefficient_ratios(coef: NDArray, truth: list[list[float]], k: int) -> dict[str, list]:
    """Mean and SD over the last ``k`` steps of ``coef`` (n, 2, 5), columns 1-3, each over
    the linearised vehicle's; empty lists without a record."""
    if coef.size == 0:
        return {"mean": [], "sd": []}
    ratio = coef[-k:, :, 1:4] / np.asarray(truth)
    return {"mean": ratio.mean(axis=0).tolist(), "sd": ratio.std(axis=0).tolist()}


def _band_rms(x: NDArray, dt: float, k: int) -> list[float]:
    """RMS of ``x`` in each of :data:`ERROR_BANDS`, over its last ``k`` samples."""
    return [float(np.std(bandpass(x, dt, band)[-k:])) for band in ERROR_BANDS]


def run(road_class: str = "B", speed: float = 30.0, policy: str = "passive", seed: int = 4,
        episode_seconds: float = 60.0, score_seconds: float = 40.0,
        options: dict[str, Any] | None = None, car: str = "nominal",
        speed_bias: float | None = None) -> dict[str, Any]:
    """Drive the cell with noise x1 and without; score every entry valid in both.
    ``options`` are the estimator's keyword arguments (``band``, ``fit_shelf``, ``settle``;
    none: its defaults); ``car`` the vehicle, one of :data:`CARS` (``"perturbed"``:
    :func:`estimators.identification.perturbed_params`, the quality table's); ``speed_bias``
    the reset option of the measured speed (None: the env's draw).

    Returns
    -------
    dict
        The settings, ``entries`` (1-based), per entry ``observed``, ``no_noise``,
        ``exact_read``, ``exact_read_estimated_delay`` and ``sample_bound`` (MACs against
        the oracle's entry), ``delay`` (true, and the estimator's mean over the tail
        [samples]), ``error_bands`` [Hz] with the front estimate's error RMS in each
        (``front_error``, ``front_error_no_noise``) and the road's (``road_rms``) [m],
        ``coefficients`` (the linearised vehicle's ``a_1..a_3``, front and rear) and
        ``coefficient_ratio`` / ``coefficient_ratio_no_noise`` (``mean`` and ``sd`` over
        the tail of the estimator's over the vehicle's, (2, 3)), and ``seconds``.
    """
    if car not in CARS:
        raise ValueError(f"car must be one of {CARS}; got {car!r}")
    start = time.perf_counter()
    params = perturbed_params() if car == "perturbed" else None
    factory: Any = ESTIMATOR
    if options:
        factory = functools.partial(resolve_estimator(ESTIMATOR), **options)
    noisy = run_episode(road_class, speed, policy, seed, episode_seconds, 1.0, params=params,
                        estimator=factory, speed_bias=speed_bias)
    clean = run_episode(road_class, speed, policy, seed, episode_seconds, 0.0, params=params,
                        estimator=factory, speed_bias=speed_bias)
    for ep in (noisy, clean):
        if ep["terminated"]:
            raise RuntimeError(f"the {road_class}/{speed:g} m/s drive terminated: {ep['error']}")
    road, dt, lag_true = noisy["road"], noisy["dt"], noisy["lag"]
    if not np.array_equal(road, clean["road"]):
        raise RuntimeError("the drives with and without noise met different roads")
    n, k = len(road), int(round(score_seconds / dt))
    scores = [score_entries(road, ep["preview"], ep["preview_valid"], dt, score_seconds)
              for ep in (noisy, clean)]
    lag_est = noisy["delay"] / dt
    entries = sorted(set(scores[0]["entries"]) & set(scores[1]["entries"]))
    out: dict[str, list[float]] = {"observed": [], "no_noise": [], "exact_read": [],
                                   "exact_read_estimated_delay": [], "sample_bound": []}
    rear = road[:, 1]
    truth = linearised_coefficients(params or VehicleParams.paper())
    for i in entries:
        t = np.arange(n - k, n - i)
        oracle = rear[t + i] - rear[t]
        for key, sc in zip(("observed", "no_noise"), scores, strict=True):
            out[key].append(sc["mac"][sc["entries"].index(i)])
        out["exact_read"].append(
            float(mac(oracle, exact_read_entries(road, np.full(n, lag_true), t, i))))
        out["exact_read_estimated_delay"].append(
            float(mac(oracle, exact_read_entries(road, lag_est, t, i))))
        out["sample_bound"].append(sample_bound(road, lag_true, i, t))
    return {"class": road_class, "speed": float(speed), "policy": policy, "seed": seed,
            "car": car, "speed_bias": speed_bias,
            "episode_seconds": episode_seconds, "score_seconds": score_seconds,
            "estimator": ESTIMATOR, "estimator_options": dict(options or {}),
            "entries": entries, **out,
            "delay": {"true": lag_true, "estimated_mean": float(lag_est[-k:].mean())},
            "error_bands": [list(b) for b in ERROR_BANDS],
            "front_error": _band_rms(noisy["estimate"][:, 0] - road[:, 0], dt, k),
            "front_error_no_noise": _band_rms(clean["estimate"][:, 0] - road[:, 0], dt, k),
            "road_rms": _band_rms(road[:, 0], dt, k),
            "coefficients": truth,
            "coefficient_ratio": _coefficient_ratios(noisy["coefficients"], truth, k),
            "coefficient_ratio_no_noise": _coefficient_ratios(clean["coefficients"], truth, k),
            "seconds": time.perf_counter() - start}


def tables(results: dict[str, Any]) -> str:
    """Markdown: the entries' MACs, the front estimate's error by band, and the corner
    coefficients against the vehicle's."""
    cols = [("observed", "observed"), ("no noise", "no_noise"),
            ("read of exact samples", "exact_read"),
            ("same, estimator's delay", "exact_read_estimated_delay"),
            ("sample bound", "sample_bound")]
    lines = ["| entry | " + " | ".join(c for c, _ in cols) + " |",
             "|---" * (len(cols) + 1) + "|"]
    for j, i in enumerate(results["entries"]):
        lines.append(f"| {i} | " + " | ".join(f"{results[key][j]:.3f}" for _, key in cols)
                     + " |")
    lines += ["", "| band [Hz] | front estimate's error RMS [mm] | without noise | road RMS "
              "[mm] |", "|---|---|---|---|"]
    for b, e, e0, r in zip(results["error_bands"], results["front_error"],
                           results["front_error_no_noise"], results["road_rms"], strict=True):
        lines.append(f"| {b[0]:g}-{b[1]:g} | {1e3 * e:.3f} | {1e3 * e0:.3f} | {1e3 * r:.3f} |")
    ratio, ratio0 = results["coefficient_ratio"], results["coefficient_ratio_no_noise"]
    if ratio["mean"] and ratio0["mean"]:
        lines += ["", "| coefficient | vehicle (front, rear) | estimator / vehicle, front: mean "
                  "(SD) | rear | without noise, front | rear |", "|---|---|---|---|---|---|"]

        def cell(r: dict[str, list], c: int, j: int) -> str:
            return f"{r['mean'][c][j]:.3f} ({r['sd'][c][j]:.3f})"

        for j, name in enumerate(COEFFICIENTS):
            lines.append(f"| {name} | {results['coefficients'][0][j]:.3g}, "
                         f"{results['coefficients'][1][j]:.3g} | {cell(ratio, 0, j)} | "
                         f"{cell(ratio, 1, j)} | {cell(ratio0, 0, j)} | {cell(ratio0, 1, j)} |")
    d = results["delay"]
    lines += ["", f"Wheelbase delay: true {d['true']:.3f} samples, the estimator's mean over "
              f"the scored tail {d['estimated_mean']:.3f}."]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> dict[str, Any]:
    """Command-line entry point; see the module docstring."""
    ap = argparse.ArgumentParser(prog="python -m experiments.entry_error",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("--class", dest="road_class", default="B", choices=list("ABCDE"))
    ap.add_argument("--speed", type=_positive, default=30.0, help="[m/s] (30)")
    ap.add_argument("--policy", default="passive", choices=list(POLICIES))
    ap.add_argument("--seed", type=int, default=4, help="seed of the drive (4)")
    ap.add_argument("--car", default="nominal", choices=CARS,
                    help="the paper's car or the quality table's perturbed one (nominal)")
    ap.add_argument("--speed-bias", type=_bias, default=None,
                    help="reset option speed_bias, relative, e.g. -0.03 (none: the env's draw)")
    ap.add_argument("--episode-seconds", type=_positive, default=60.0)
    ap.add_argument("--score-seconds", type=_positive, default=40.0)
    ap.add_argument("--fit-band", type=_band, default=None, metavar="LO,HI",
                    help="the estimator's fit band [Hz] (its default, 0.5,20)")
    ap.add_argument("--fit-shelf", type=_shelf, default=None, metavar="HZ,GAIN",
                    help="the estimator's fit_shelf: corner HZ, low-frequency gain GAIN; "
                         "none = no shelf (its default)")
    ap.add_argument("--settle", type=_positive, default=None, metavar="S",
                    help="the estimator's settle [s]: its delay fit's rows and candidate-lag "
                         "fits start this long after its body_start (its default, 2)")
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args(argv)
    if args.seed < 0:
        ap.error(f"--seed must be >= 0, got {args.seed}")
    if args.score_seconds > args.episode_seconds:
        ap.error(f"--score-seconds ({args.score_seconds:g}) must not exceed "
                 f"--episode-seconds ({args.episode_seconds:g})")
    if args.out.exists() and not args.out.is_dir():
        ap.error(f"--out {str(args.out)!r} exists and is not a directory")
    options = estimator_options(ap, {"fit-band": args.fit_band, "fit-shelf": args.fit_shelf,
                                     "settle": args.settle})
    results = run(args.road_class, args.speed, args.policy, args.seed, args.episode_seconds,
                  args.score_seconds, options, args.car, args.speed_bias)
    bias = "" if args.speed_bias is None else f", speed bias {args.speed_bias:+g}"
    about = (f"Class {args.road_class}, {args.speed:g} m/s, {args.policy}, seed {args.seed}, "
             f"{args.car} car{bias}: "
             "MAC of every valid rear-preview entry against the oracle's over the last "
             f"{args.score_seconds:g} s, then the front estimate's error by band and the "
             "corner coefficients the estimator used against the linearised vehicle's.")
    publish_table(args.out, "Where the preview entries' error comes from",
                  command_line(ap, argv), about, tables(results), results)
    return results


if __name__ == "__main__":
    main()
