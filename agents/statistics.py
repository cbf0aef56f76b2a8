"""Statistics of the evaluation: confidence intervals, cell summaries, paired changes.

All functions read the per-episode results of :func:`agents.evaluate.rollout`
(``metrics`` {name: (n_episodes,)}, ``cell`` (n_episodes,), ``observation``) and the
protocol's cells (:meth:`agents.evaluate.Protocol.cells`).

* Per controller and cell: mean and 95 % confidence half-width (Student t over the K
  episodes), :func:`summarise`.
* Changes are paired (same road): per-episode ratio ``x / x_ref - 1``, mean and 95 % CI
  per cell, and the protocol average as the mean of the cell means with the stratified CI,
  :func:`paired_change`.
* References of :func:`compare`: passive, and the best classical controller (lowest
  protocol-average seat a_w) among those with at most the same information (blind <=
  estimated <= oracle: an agent with more information could run the weaker controller
  itself; every estimator's preview counts as estimated),
  :func:`best_classical`; for a trained agent with a preview, the trained blind agents of
  its recipe and training seed, :func:`blind_references`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import TYPE_CHECKING, Any

import numpy as np

from agents.baselines import CONTROLLERS

if TYPE_CHECKING:
    from agents.evaluate import Protocol

__all__ = ["INFO_ORDER", "base_recipe", "best_classical", "blind_references", "ci95", "compare",
           "paired_change", "protocol_mean", "summarise"]

INFO_ORDER = {"blind": 0, "estimated": 1, "oracle_rear": 2, "oracle": 3}
"""Information of each observation mode, least first."""


def ci95(x: np.ndarray) -> tuple[float, float]:
    """Mean and 95 % confidence half-width (Student t); NaN half-width below 2 samples."""
    from scipy.stats import t

    x = np.asarray(x, dtype=float)
    n = x.size
    mean = float(np.mean(x)) if n else math.nan
    if n < 2:
        return mean, math.nan
    return mean, float(t.ppf(0.975, n - 1) * np.std(x, ddof=1) / math.sqrt(n))


def summarise(results: dict[str, dict[str, Any]], protocol: Protocol) -> list[dict[str, Any]]:
    """Mean and 95 % CI of every metric per controller and cell (rows of results.csv)."""
    rows = []
    cells = protocol.cells()
    for name, res in results.items():
        for ci, (c, s, e) in enumerate(cells):
            sel = res["cell"] == ci
            row: dict[str, Any] = {"controller": name, "observation": res["observation"],
                                   "estimator": res.get("estimator") or "",
                                   "road_class": c, "speed": s, "event": e,
                                   "episodes": int(sel.sum())}
            for m, values in res["metrics"].items():
                mean, half = ci95(values[sel])
                row[m] = mean
                row[f"{m}_ci95"] = half
            rows.append(row)
    return rows


def paired_change(res: dict, ref: dict, metric: str, n_cells: int
                  ) -> tuple[np.ndarray, np.ndarray, float, float]:
    """Per-cell mean/CI of ``x / x_ref - 1`` and the stratified protocol average.

    Returns
    -------
    means, cis : ndarray, shape (n_cells,)
        Per-cell mean ratio - 1 and its 95 % half-width.
    average, half_width : float
        Mean of the cell means and its stratified 95 % half-width.
    """
    from scipy.stats import t

    ratio = res["metrics"][metric] / ref["metrics"][metric] - 1.0
    means, cis, var_terms, dof = np.zeros(n_cells), np.zeros(n_cells), 0.0, 0
    for ci in range(n_cells):
        x = ratio[res["cell"] == ci]
        x = x[np.isfinite(x)]
        means[ci], cis[ci] = ci95(x)
        if x.size > 1:
            var_terms += float(np.var(x, ddof=1)) / x.size
            dof += x.size - 1
    avg = float(np.nanmean(means))
    half = (float(t.ppf(0.975, dof)) * math.sqrt(var_terms) / n_cells) if dof else math.nan
    return means, cis, avg, half


def protocol_mean(res: dict, metric: str, n_cells: int) -> float:
    """Mean over the cells of the per-cell mean (NaN episodes left out)."""
    vals = [np.nanmean(res["metrics"][metric][res["cell"] == ci]) for ci in range(n_cells)]
    return float(np.mean(vals))


def base_recipe(recipe: str, candidates: Iterable[str]) -> str | None:
    """The recipe that ``recipe`` varies: the longest of ``candidates`` that it extends as
    ``<base>_<variant>`` (``ppo_linear_comfort`` for ``ppo_linear_comfort_hp``), or None."""
    bases = [r for r in candidates if recipe.startswith(r + "_")]
    return max(bases, key=len) if bases else None


def blind_references(results: dict[str, dict], name: str) -> list[str]:
    """The trained blind agents a trained agent with a preview is paired with.

    Those of its recipe (family ``<recipe>-blind`` for its ``<recipe>-<mode>``) and its
    training seed (``train_seed``, from the run's configuration); of its recipe when none has
    its seed. A recipe without blind agents is paired as the recipe it varies: the longest
    ``<base>`` with blind agents that it extends as ``<base>_<variant>`` (a recipe on
    another estimator has no blind agents of its own). Every trained blind agent when there
    is none.
    """
    blind = [k for k, r in results.items()
             if k not in CONTROLLERS and r["observation"] == "blind"]

    def recipe_of(key: str) -> str:
        return results[key].get("family", key).rpartition("-")[0]

    recipe = recipe_of(name)
    same = [k for k in blind if recipe_of(k) == recipe]
    if not same:
        base = base_recipe(recipe, {recipe_of(k) for k in blind})
        same = [k for k in blind if recipe_of(k) == base]
    seed = results[name].get("train_seed")
    seeded = [k for k in same if seed is not None and results[k].get("train_seed") == seed]
    return seeded or same or blind


def best_classical(results: dict[str, dict], name: str, n_cells: int) -> str | None:
    """Best classical controller (lowest protocol seat a_w) with at most ``name``'s info."""
    level = INFO_ORDER[results[name]["observation"]]
    pool = [k for k in results if k in CONTROLLERS
            and INFO_ORDER[results[k]["observation"]] <= level]
    if not pool:
        return None
    return min(pool, key=lambda k: protocol_mean(results[k], "seat_a_w", n_cells))


def compare(results: dict[str, dict[str, Any]], protocol: Protocol) -> list[dict[str, Any]]:
    """Protocol-average changes of every controller against its references.

    Returns rows with ``controller``, ``reference``, and for seat a_w, tyre load RMS and
    travel max the paired mean change and its 95 % half-width (fractions), plus the
    per-cell changes of seat a_w (``cells``). References: ``passive``, the best classical
    controller with at most the same information, and, for trained agents of the
    preview (any mode but ``blind``), its :func:`blind_references`.
    """
    n_cells = len(protocol.cells())
    rows = []
    for name, res in results.items():
        if name == "passive":
            continue
        refs = []
        if "passive" in results:
            refs.append("passive")
        best = best_classical(results, name, n_cells)
        if best is not None and best not in (name, "passive"):
            refs.append(best)
        if name not in CONTROLLERS and res["observation"] != "blind":
            refs += blind_references(results, name)
        for ref in refs:
            row: dict[str, Any] = {"controller": name, "reference": ref,
                                   "best_classical": ref == best}
            for metric in ("seat_a_w", "tyre_load_rms", "travel_max"):
                means, cis, avg, half = paired_change(res, results[ref], metric, n_cells)
                row[f"d_{metric}"] = avg
                row[f"d_{metric}_ci95"] = half
                if metric == "seat_a_w":
                    row["cells"] = list(zip(means.tolist(), cis.tolist(), strict=True))
            rows.append(row)
    return rows
