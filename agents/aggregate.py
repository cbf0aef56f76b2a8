"""Scores across training seeds and tasks, as RL reviewers expect them (rliable).

Agarwal et al. (2021), "Deep reinforcement learning at the edge of the statistical
precipice": report interval estimates of robust aggregates over runs and tasks, not means
of a few seeds. Here:

* a **task** is a cell of the evaluation protocol (road class x speed x event);
* a **run** is one trained agent (one training seed) of a **family** (``ppo-blind``: the
  algorithm and the observation mode); a classical controller is a family of one
  deterministic run, whose intervals therefore hold only the spread over tasks;
* the **normalised score** of a run on a task is ``a_w(passive) / a_w(run)``, the seat
  a_w of the passive car over that of the run, each the mean over the task's episodes
  (same roads): 1 is passive, 2 halves the frequency-weighted seat acceleration.

:func:`interval_table` gives the interquartile mean (IQM), median and mean over runs and
tasks with stratified-bootstrap 95 % intervals (:func:`interval_estimates`, rliable's
``get_interval_estimates`` with each family's bootstrap drawing from its own seeded stream);
:func:`improvement_table` the probability of improvement of one family over another
(:func:`rliable.metrics.probability_of_improvement`), with its interval;
:func:`recovered_fraction` how much of the oracle preview's IQM gain over blind the
estimated preview recovers, with an interval from an independent stratified bootstrap of
the three families; :func:`plot_profiles` rliable's performance profiles.
"""

from __future__ import annotations

import zlib
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["task_means", "normalised_scores", "interval_estimates", "interval_table",
           "improvement_table", "probability_of_improvement", "recovered_fraction",
           "plot_profiles", "REPS"]

REPS = 2000
"""Bootstrap replications of every interval."""


def task_means(result: dict[str, Any], metric: str, n_tasks: int) -> np.ndarray:
    """(n_tasks,) mean of ``metric`` over each task's episodes (NaN episodes skipped)."""
    values = np.asarray(result["metrics"][metric], dtype=float)
    cells = np.asarray(result["cell"])
    return np.array([np.nanmean(values[cells == t]) for t in range(n_tasks)])


def normalised_scores(results: Mapping[str, dict[str, Any]], families: Mapping[str, str],
                      n_tasks: int, reference: str = "passive",
                      metric: str = "seat_a_w") -> dict[str, np.ndarray]:
    """``{family: (n_runs, n_tasks)}`` of ``metric(reference) / metric(run)`` per task.

    ``families`` maps each result's label to its family; the reference must be among the
    results (ValueError otherwise).
    """
    if reference not in results:
        raise ValueError(f"the normalised scores need the {reference!r} results; got "
                         f"{sorted(results)}")
    ref = task_means(results[reference], metric, n_tasks)
    rows: dict[str, list[np.ndarray]] = {}
    for label, res in results.items():
        rows.setdefault(families[label], []).append(ref / task_means(res, metric, n_tasks))
    return {fam: np.vstack(r) for fam, r in rows.items()}


def _generator(seed: int, key: str) -> np.random.Generator:
    """The bootstrap's generator for ``key`` (a family, a pair of families): its own stream
    of ``seed``, so that an interval depends neither on the other families of the report
    nor on numpy's global random state."""
    return np.random.default_rng([seed, zlib.crc32(key.encode())])


def _stratified_bootstraps() -> tuple[type, type]:
    """rliable's stratified bootstraps (over runs, within each task), drawing their indices
    from the bootstrap's own generator: rliable 1.2.0's draw them from numpy's global random
    state whatever ``random_state`` they are given. Runs are resampled within tasks only
    (rliable's default, ``task_bootstrap=False``)."""
    from rliable import library as rly

    class OwnStreamStratifiedBootstrap(rly.StratifiedBootstrap):
        def __init__(self, *args: np.ndarray, **kwargs: Any) -> None:
            if kwargs.get("task_bootstrap"):
                raise ValueError("task_bootstrap=True: only runs are resampled here")
            super().__init__(*args, **kwargs)

        def update_indices(self) -> tuple[np.ndarray, ...]:
            runs = self.generator.choice(self._num_items, self._args_shape, replace=True)
            return (runs, *self._strata_indices)

    class OwnStreamStratifiedIndependentBootstrap(rly.StratifiedIndependentBootstrap):
        def _get_indices(self, num_runs: int, array_shape: tuple[int, ...],
                         strata_indices: list[np.ndarray]) -> tuple[np.ndarray, ...]:
            runs = self.generator.choice(num_runs, array_shape, replace=True)
            return (runs, *strata_indices)

    return OwnStreamStratifiedBootstrap, OwnStreamStratifiedIndependentBootstrap


def interval_estimates(scores: Mapping[str, np.ndarray | tuple[np.ndarray, ...]],
                       func: Callable[..., Any], seed: int = 0, reps: int = REPS
                       ) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """``rliable.library.get_interval_estimates``: per key the point estimate of ``func`` and
    its percentile 95 % interval (2, ...), a score matrix (runs, tasks) by a stratified
    bootstrap, a tuple of them by a stratified independent bootstrap, each key drawing from
    its own stream of ``seed``."""
    stratified, independent = _stratified_bootstraps()
    point: dict[str, Any] = {}
    ci: dict[str, np.ndarray] = {}
    for key, x in scores.items():
        arrays = (x,) if isinstance(x, np.ndarray) else tuple(x)
        kind = stratified if isinstance(x, np.ndarray) else independent
        boot = kind(*arrays, seed=_generator(seed, key))
        point[key] = func(*arrays)
        ci[key] = boot.conf_int(func, reps=reps, size=0.95, method="percentile")
    return point, ci


def interval_table(scores: Mapping[str, np.ndarray], seed: int = 0, reps: int = REPS
                   ) -> list[dict[str, Any]]:
    """Per family: runs, IQM, median and mean of the normalised score with 95 % intervals."""
    from rliable import metrics

    def aggregates(x: np.ndarray) -> np.ndarray:
        return np.array([metrics.aggregate_iqm(x), metrics.aggregate_median(x),
                         metrics.aggregate_mean(x)])

    point, ci = interval_estimates(dict(scores), aggregates, seed, reps)
    rows = []
    for fam, x in scores.items():
        rows.append({"family": fam, "runs": int(x.shape[0]), "tasks": int(x.shape[1]),
                     **{f"{k}": float(point[fam][j]) for j, k in
                        enumerate(("iqm", "median", "mean"))},
                     **{f"{k}_lo": float(ci[fam][0, j]) for j, k in
                        enumerate(("iqm", "median", "mean"))},
                     **{f"{k}_hi": float(ci[fam][1, j]) for j, k in
                        enumerate(("iqm", "median", "mean"))}})
    return rows


def probability_of_improvement(scores_x: np.ndarray, scores_y: np.ndarray) -> float:
    """``rliable.metrics.probability_of_improvement`` by counting: per task, the fraction of
    run pairs in which X beats Y, ties counting half (the Mann-Whitney U over n_x n_y, which
    rliable gets from one scipy call per task), averaged over tasks. The same numbers
    (tested); rliable's per-task scipy calls made the bootstrap of a few pairs take minutes.

    ``scores_x`` (runs_x, tasks), ``scores_y`` (runs_y, tasks)."""
    x = np.asarray(scores_x)[:, None, :]
    y = np.asarray(scores_y)[None, :, :]
    pairs = x.shape[0] * y.shape[1]
    per_task = ((x > y).sum(axis=(0, 1)) + 0.5 * (x == y).sum(axis=(0, 1))) / pairs
    return float(np.mean(per_task))


def improvement_table(scores: Mapping[str, np.ndarray], pairs: Sequence[tuple[str, str]],
                      seed: int = 0, reps: int = REPS) -> list[dict[str, Any]]:
    """Probability that family X beats family Y on a task (ties count half), with its
    stratified-bootstrap 95 % interval, for each ``(X, Y)`` of ``pairs`` present."""
    present = {f"{x},{y}": (scores[x], scores[y]) for x, y in pairs
               if x in scores and y in scores}
    if not present:
        return []
    point, ci = interval_estimates(present, probability_of_improvement, seed, reps)
    return [{"x": k.split(",")[0], "y": k.split(",")[1],
             "probability": float(np.ravel(point[k])[0]),
             "lo": float(np.ravel(ci[k])[0]), "hi": float(np.ravel(ci[k])[1])}
            for k in present]


def recovered_fraction(blind: np.ndarray, estimated: np.ndarray, oracle: np.ndarray,
                       seed: int = 0, reps: int = REPS, key: str = "recovered"
                       ) -> dict[str, float]:
    """``(IQM(estimated) - IQM(blind)) / (IQM(oracle) - IQM(blind))`` with a 95 % interval
    from an independent stratified bootstrap of the three score matrices, drawing from the
    stream of ``key`` (the report names the three families)."""
    from rliable import metrics

    def fraction(b: np.ndarray, e: np.ndarray, o: np.ndarray) -> float:
        ib = metrics.aggregate_iqm(b)
        gap = metrics.aggregate_iqm(o) - ib
        return float((metrics.aggregate_iqm(e) - ib) / gap) if gap != 0 else float("nan")

    _, ci = interval_estimates({key: (blind, estimated, oracle)}, fraction, seed, reps)
    lo, hi = ci[key]
    return {"fraction": fraction(blind, estimated, oracle), "lo": float(lo[0]),
            "hi": float(hi[0]), "oracle_gain": float(metrics.aggregate_iqm(oracle)
                                                     - metrics.aggregate_iqm(blind))}


def plot_profiles(scores: Mapping[str, np.ndarray], path: Path, seed: int = 0,
                  reps: int = REPS) -> Path:
    """rliable's performance profiles (fraction of runs x tasks above each score) to
    ``path`` (PNG), with their 95 % bands."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from rliable import plot_utils

    top = max(float(np.nanmax(x)) for x in scores.values())
    taus = np.linspace(0.0, max(1.5, 1.05 * top), 101)

    def profile(x: np.ndarray) -> np.ndarray:
        # rliable's score distribution: the fraction of runs x tasks above each tau
        return np.array([np.mean(x > t) for t in taus])

    profiles, cis = interval_estimates(dict(scores), profile, seed, reps)
    fig, ax = plt.subplots(figsize=(7, 4))
    # rliable's palette has 10 colours: the families after the tenth are dashed, then dotted
    styles = {name: ("solid", "dashed", "dotted")[(k // 10) % 3]
              for k, name in enumerate(profiles)}
    plot_utils.plot_performance_profiles(profiles, taus, performance_profile_cis=cis, ax=ax,
                                         linestyles=styles,
                                         xlabel=r"normalised score $\tau$ = passive a_w / a_w",
                                         ylabel=r"fraction of runs x tasks > $\tau$")
    ax.legend(loc="upper right", fontsize=7)
    fig.tight_layout()
    tmp = path.with_name(f".{path.name}.tmp.png")
    fig.savefig(tmp, dpi=120)
    plt.close(fig)
    tmp.replace(path)
    return path
