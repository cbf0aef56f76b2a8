"""Plots of the evaluation: seat a_w bars, seat-acceleration spectrum, trace over the bump.

matplotlib is imported inside :func:`plot_results`, so importing this module is cheap.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from agents.evaluate import Protocol

__all__ = ["plot_results"]


def _pick_cell(cells: list[tuple[str, float, str]], event: str, road_class: str,
               speed: float) -> int | None:
    """Index of the first cell with ``event``, preferring ``road_class`` at ``speed``."""
    with_event = [ci for ci, c in enumerate(cells) if c[2] == event]
    preferred = [ci for ci in with_event if cells[ci][:2] == (road_class, speed)]
    return (preferred or with_event or [None])[0]


def _save_png(fig: Any, path: Path) -> Path:
    """Write ``fig`` to ``path`` atomically, close it, return ``path``."""
    import matplotlib.pyplot as plt

    tmp = path.with_name(f".{path.name}.tmp")
    fig.savefig(tmp, format="png", dpi=110, bbox_inches="tight")
    tmp.replace(path)
    plt.close(fig)
    return path


def _families(results: dict[str, dict[str, Any]]) -> dict[str, list[str]]:
    """The results' labels grouped by family (``results[label]["family"]``, else the label
    itself), in order of first appearance."""
    groups: dict[str, list[str]] = {}
    for name, res in results.items():
        groups.setdefault(res.get("family", name), []).append(name)
    return groups


def _style(k: int) -> str:
    """Line style of the k-th family: solid for the first ten (matplotlib's colour cycle),
    dashed after, so that no two families share a line."""
    return "-" if k < 10 else "--"


def plot_results(results: dict[str, dict[str, Any]], protocol: Protocol, out: Path) -> list[Path]:
    """One entry per family (a classical controller is a family of one run): bar chart of
    seat a_w per road class (the mean over the family's runs; the error bar is the 95 %
    interval of a single run, the range over the runs of a family of several), the mean
    seat-acceleration spectrum over the runs with Wk, and the time trace of each family's
    first run over the bump."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from scipy.signal import welch
    from scipy.stats import t

    from road_env.comfort import wk_response

    cells = protocol.cells()
    groups = _families(results)
    paths = []
    # 1. bar chart per road class, mean over speeds and events: a single run's stratified
    # CI, or the range over a family's runs.
    fig, axes = plt.subplots(1, len(protocol.classes),
                             figsize=(max(4.0, 0.3 * len(groups)) * len(protocol.classes), 3.8),
                             squeeze=False, sharey=False)
    for ax, cls in zip(axes[0], protocol.classes, strict=True):
        idx = [ci for ci, c in enumerate(cells) if c[0] == cls]
        means, low, high = [], [], []
        for labels in groups.values():
            run_means, half = [], 0.0
            for name in labels:
                res = results[name]
                vals = [res["metrics"]["seat_a_w"][res["cell"] == ci] for ci in idx]
                run_means.append(np.mean([np.nanmean(v) for v in vals]))
                var = sum(np.nanvar(v, ddof=1) / v.size for v in vals if v.size > 1)
                dof = sum(v.size - 1 for v in vals)
                half = t.ppf(0.975, dof) * math.sqrt(var) / len(idx) if dof else 0.0
            m = float(np.mean(run_means))
            means.append(m)
            low.append(m - min(run_means) if len(labels) > 1 else half)
            high.append(max(run_means) - m if len(labels) > 1 else half)
        ax.bar(range(len(groups)), means, yerr=[low, high], capsize=3, color="C0")
        ax.set_xticks(range(len(groups)), list(groups), rotation=60, ha="right", fontsize=7)
        ax.set_title(f"class {cls}")
        ax.set_ylabel("seat a_w (m/s²)")
    fig.suptitle("Seat a_w (ISO 2631-1 Wk), mean over speeds and events; error bars: 95 % "
                 "interval of one run, range over a family's runs")
    paths.append(_save_png(fig, out / "seat_aw_bars.png"))
    # 2. spectrum: a cell without event, preferring class C at 20 m/s.
    ci = _pick_cell(cells, "none", "C", 20.0)
    if ci is not None:
        fig, ax = plt.subplots(figsize=(7.5, 4.5))
        for k, (family, labels) in enumerate(groups.items()):
            traces = [results[n]["seat_acc"][:, results[n]["cell"] == ci] for n in labels]
            tr = np.concatenate(traces, axis=1)
            tr = tr[:, np.all(np.isfinite(tr), axis=0)]
            if tr.shape[1] == 0:
                continue
            dt = results[labels[0]]["dt"]
            f, pxx = welch(tr.T, fs=1.0 / dt, nperseg=min(512, tr.shape[0]))
            ax.loglog(f[1:], np.mean(pxx, axis=0)[1:], label=family, ls=_style(k))
        ax.set_xlabel("frequency (Hz)")
        ax.set_ylabel("seat acceleration PSD ((m/s²)²/Hz)")
        ax2 = ax.twinx()
        fw = np.logspace(-1, math.log10(0.5 / next(iter(results.values()))["dt"]), 200)
        ax2.semilogx(fw, np.abs(wk_response(fw)), "k--", label="|Wk|")
        ax2.set_ylabel("|Wk| (dashed)")
        c = cells[ci]
        ax.set_title(f"Seat acceleration spectrum, class {c[0]}, {c[1]:g} m/s (mean over a "
                     "family's runs)", fontsize=9)
        ax.legend(fontsize=6, loc="lower left", ncol=2)
        paths.append(_save_png(fig, out / "seat_spectrum.png"))
    # 3. time trace over the bump: first episode of a bump cell, class A if present.
    ci = _pick_cell(cells, "bump", "A", 20.0)
    if ci is not None:
        fig, ax = plt.subplots(figsize=(8, 4.5))
        for k, (family, labels) in enumerate(groups.items()):
            name = labels[0]
            res = results[name]
            j = int(np.flatnonzero(res["cell"] == ci)[0])
            tr = res["seat_acc"][:, j]
            time = (np.arange(tr.size) + 1) * res["dt"]
            sel = (time > 1.5) & (time < 6.0)
            ax.plot(time[sel], tr[sel], lw=1, ls=_style(k),
                    label=family if len(labels) == 1 else f"{family} ({name})")
        ax.axvline(2.0, color="k", lw=0.5)
        c = cells[ci]
        ax.set_title(f"Seat acceleration over the bump (front wheel at 2 s), class {c[0]}, "
                     f"{c[1]:g} m/s; a family's first run", fontsize=9)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("seat acceleration (m/s²)")
        ax.legend(fontsize=6, ncol=2)
        paths.append(_save_png(fig, out / "bump_trace.png"))
    return paths
