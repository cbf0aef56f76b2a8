"""Reports of the evaluation: the markdown tables and the files of an evaluation run.

:func:`write_results` writes ``results.csv`` (per controller and cell), ``changes.csv``
(paired changes), ``scores.csv`` (normalised scores), ``results.md`` (the tables of
:func:`format_table`; the across-seeds statistics of :func:`seeds_section`, the benchmark
recipe's families first; the per-cell table and the plots of :mod:`agents.plots`), each
atomically.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from agents.statistics import compare, protocol_mean, summarise
from agents.training import write_text_atomic

if TYPE_CHECKING:
    from agents.evaluate import Protocol

__all__ = ["format_table", "write_results", "seeds_section", "learned_families",
           "own_return_lines", "damper_verdict", "recovery_lines", "three_digits"]

_LEARNED = ("sac", "td3", "ppo")
_MODES = ("blind", "estimated", "ica", "oracle_rear", "oracle")


def _learned(family: str) -> tuple[str, str] | None:
    """``(recipe, mode)`` of a learned family ``<recipe>-<mode>`` (the recipe an algorithm's
    name, ``ppo``, or one of its named recipes, ``ppo_linear``), else None."""
    recipe, _, mode = family.rpartition("-")
    return (recipe, mode) if recipe.split("_")[0] in _LEARNED and mode in _MODES else None


def learned_families(families: list[str]) -> dict[str, dict[str, str]]:
    """``{recipe: {mode: family}}`` of the learned families present. A recipe without blind
    agents that varies another (:func:`agents.statistics.base_recipe`) takes that recipe's
    blind, oracle_rear and oracle families as its references, where it has none of its
    own."""
    from agents.statistics import base_recipe

    out: dict[str, dict[str, str]] = {}
    for fam in families:
        if (parts := _learned(fam)) is not None:
            out.setdefault(parts[0], {})[parts[1]] = fam
    with_blind = [r for r, m in out.items() if "blind" in m]
    for recipe, modes in out.items():
        base = None if "blind" in modes else base_recipe(recipe, with_blind)
        if base is not None:
            for mode in ("blind", "oracle_rear", "oracle"):
                if mode in out[base]:
                    modes.setdefault(mode, out[base][mode])
    return out


def _interval(row: dict[str, Any], key: str) -> str:
    return f"{row[key]:.2f} [{row[key + '_lo']:.2f}, {row[key + '_hi']:.2f}]"


def recovery_lines(learned: dict[str, dict[str, str]], scores: dict[str, np.ndarray],
                   poi: list[dict[str, Any]], seed: int = 0) -> list[str]:
    """Per learned recipe with blind, estimated and a reference (``oracle``, and
    ``oracle_rear``, the perfect estimate): the fraction of the reference's IQM gain over
    blind that the estimated preview recovers, with its interval, where the reference beats
    blind (its probability of improvement in ``poi`` above 0.5 with 95 % confidence); else
    that there is no gain to recover."""
    from agents.aggregate import recovered_fraction

    beats = {(r["x"], r["y"]): r for r in poi}
    lines: list[str] = []
    for algo, m in learned.items():
        for ref, what in (("oracle", "oracle preview"),
                          ("oracle_rear", "perfect estimate (oracle_rear)")):
            if not {"blind", "estimated", ref} <= set(m):
                continue
            rec = recovered_fraction(scores[m["blind"]], scores[m["estimated"]],
                                     scores[m[ref]], seed,
                                     key=",".join((m["blind"], m["estimated"], m[ref])))
            p = beats[(m[ref], m["blind"])]
            if p["lo"] > 0.5:
                lines += ["", f"{algo}: the estimated preview recovers {rec['fraction']:.2f} "
                          f"[{rec['lo']:.2f}, {rec['hi']:.2f}] of the {what}'s IQM "
                          f"gain over blind (that gain: {rec['oracle_gain']:+.3f})."]
            else:
                lines += ["", f"{algo}: the {what} does not beat blind (IQM gain "
                          f"{rec['oracle_gain']:+.3f}, probability of improvement "
                          f"{p['probability']:.2f} [{p['lo']:.2f}, {p['hi']:.2f}]), so there "
                          "is no gain for the estimated preview to recover."]
    return lines


def seeds_section(results: dict[str, dict[str, Any]], protocol: Protocol, out: Path,
                  plots: bool = True, benchmark: str | None = None) -> str:
    """The markdown of the across-seeds statistics (:mod:`agents.aggregate`), with
    ``scores.csv`` (every run's normalised score per task) and the performance profiles;
    "" without a passive reference.

    With ``benchmark`` (a recipe, :mod:`agents.benchmark`) among the learned families, its
    families and the classical controllers come first, in a section of their own
    (``profiles.png``), and every family after them (``profiles_all.png``); else every
    family (``profiles.png``). Each family's and each pair's interval is its own bootstrap
    stream, so the benchmark's numbers are those of the full tables."""
    from agents.aggregate import normalised_scores, task_means

    if "passive" not in results:
        return ""
    n_tasks = len(protocol.cells())
    families = {k: r.get("family", k) for k, r in results.items()}
    scores = normalised_scores(results, families, n_tasks)
    cells = protocol.cells()
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(["controller", "family", "road_class", "speed", "event", "score",
                     "return"])
    ref = task_means(results["passive"], "seat_a_w", n_tasks)
    for label, res in results.items():
        aw = task_means(res, "seat_a_w", n_tasks)
        ret = task_means(res, "return", n_tasks)
        for t, (c, v, e) in enumerate(cells):
            writer.writerow([label, families[label], c, v, e, ref[t] / aw[t], ret[t]])
    write_text_atomic(out / "scores.csv", buf.getvalue())
    learned = learned_families(list(scores))
    lines: list[str] = []
    profile = "profiles.png"
    if benchmark is not None and benchmark in learned:
        modes = learned[benchmark]
        keep = set(modes.values()) | {f for f in scores if _learned(f) is None}
        borrowed = sorted(f for f in modes.values() if _learned(f)[0] != benchmark)
        lines += [f"## The benchmark: `{benchmark}`", "",
                  f"The benchmark recipe's learned families ({', '.join(modes.values())}) "
                  "beside the classical controllers"
                  + (f"; {', '.join(borrowed)} from the recipe it varies (it has no agents "
                     "of that mode)" if borrowed else "")
                  + (". Every other family is an ablation: the next section holds every "
                     "family." if set(scores) - keep else "."), ""]
        lines += _statistics_lines({k: r for k, r in results.items() if families[k] in keep},
                                   {f: x for f, x in scores.items() if f in keep},
                                   {benchmark: modes}, protocol, out, plots, profile)
        verdict = damper_verdict(results, families, keep, cells, list(protocol.classes),
                                 n_tasks)
        lines += ["", verdict, ""] if verdict else [""]
        if not set(scores) - keep:
            return "\n".join(lines) + "\n"
        profile = "profiles_all.png"
    lines += ["## Across training seeds (rliable): every family", ""]
    lines += _statistics_lines(results, scores, learned, protocol, out, plots, profile)
    return "\n".join(lines) + "\n"


def _statistics_lines(results: dict[str, dict[str, Any]], scores: dict[str, np.ndarray],
                      learned: dict[str, dict[str, str]], protocol: Protocol, out: Path,
                      plots: bool, profile: str) -> list[str]:
    """IQM table, probabilities of improvement, recovered fractions, the own-return table
    and the performance profiles (to ``out / profile``) of the families in ``scores``."""
    from agents.aggregate import improvement_table, interval_table, plot_profiles

    n_tasks = len(protocol.cells())
    families = {k: r.get("family", k) for k, r in results.items()}
    table = interval_table({f: x for f, x in scores.items() if f != "passive"}, protocol.seed)
    lines = ["Normalised score per task (cell) = passive seat a_w / the run's seat a_w; "
             "interquartile mean (IQM), median and mean over runs x tasks with "
             "stratified-bootstrap 95 % intervals (Agarwal et al. 2021). A classical "
             "controller is one deterministic run: its interval is the spread over tasks "
             "only.", "",
             "| family | runs | IQM | median | mean |", "|---|---|---|---|---|"]
    for r in sorted(table, key=lambda r: -r["iqm"]):
        lines.append(f"| {r['family']} | {r['runs']} | {_interval(r, 'iqm')} | "
                     f"{_interval(r, 'median')} | {_interval(r, 'mean')} |")
    pairs = [(m[x], m["blind"]) for m in learned.values()
             for x in ("estimated", "ica", "oracle_rear", "oracle") if x in m and "blind" in m]
    pairs += [(m["estimated"], m[y]) for m in learned.values() for y in ("oracle_rear", "oracle")
              if "estimated" in m and y in m]
    poi = improvement_table(scores, pairs, protocol.seed)
    if poi:
        lines += ["", "Probability of improvement P(X > Y) over runs and tasks, 95 % "
                  "interval:", "", "| X | Y | P(X > Y) |", "|---|---|---|"]
        lines += [f"| {r['x']} | {r['y']} | {r['probability']:.2f} [{r['lo']:.2f}, "
                  f"{r['hi']:.2f}] |" for r in poi]
    lines += recovery_lines(learned, scores, poi, protocol.seed)
    lines += own_return_lines(results, families, protocol.cells(), list(protocol.classes),
                              n_tasks)
    if plots:
        plot_profiles({f: x for f, x in scores.items() if f != "passive"},
                      out / profile, protocol.seed)
        lines += ["", f"![performance profiles]({profile})"]
    return lines


def _class_returns(results: dict[str, dict[str, Any]], families: dict[str, str],
                   cells: list[tuple], classes: list[str], n_tasks: int
                   ) -> tuple[dict[str, dict[str, tuple[float, float]]],
                              dict[str, dict[str, np.ndarray]]]:
    """Per family and road class, the IQM and mean over its runs of each run's mean return
    over the class's cells; and those per-run returns."""
    from rliable import metrics

    from agents.aggregate import task_means

    by_family: dict[str, list[np.ndarray]] = {}
    for label, res in results.items():
        by_family.setdefault(families[label], []).append(task_means(res, "return", n_tasks))
    per_class: dict[str, dict[str, tuple[float, float]]] = {}
    per_run: dict[str, dict[str, np.ndarray]] = {}
    for f, runs in by_family.items():
        per_class[f], per_run[f] = {}, {}
        for c in classes:
            cols = [i for i, cell in enumerate(cells) if cell[0] == c]
            values = np.array([r[cols].mean() for r in runs])
            per_run[f][c] = values
            per_class[f][c] = (float(metrics.aggregate_iqm(values[:, None])),
                               float(values.mean()))
    return per_class, per_run


def damper_verdict(results: dict[str, dict[str, Any]], families: dict[str, str],
                   keep: set[str], cells: list[tuple], classes: list[str], n_tasks: int) -> str:
    """Whether every learned family of ``keep``, judged by the IQM over its runs, beats the
    tuned added damper's return on every road class, naming each family and class where it
    does not; and how many of their runs fall below it on each class."""
    per_class, per_run = _class_returns(results, families, cells, classes, n_tasks)
    damper = per_class.get("added-damping")
    learned = sorted(f for f in keep if _learned(f) is not None and f in per_class)
    if damper is None or not learned:
        return ""
    misses = [f"{f} on class {c} ({three_digits(per_class[f][c][0])} against "
              f"{three_digits(damper[c][0])})" for f in learned for c in classes
              if not per_class[f][c][0] > damper[c][0]]
    n_runs = sum(per_run[f][classes[0]].size for f in learned)
    below = ", ".join(
        f"{sum(int(np.sum(~(per_run[f][c] > damper[c][0]))) for f in learned)} on class {c}"
        for c in classes)
    runs = f" Of their {n_runs} runs, those below it: {below}."
    if not misses:
        return (f"Every learned family here ({len(learned)}), judged by the interquartile "
                f"mean over its runs, beats the tuned added damper on the environment's own "
                f"return on every road class ({', '.join(classes)})." + runs)
    return ("Not every learned family here, judged by the interquartile mean over its runs, "
            "beats the tuned added damper on the environment's own return: "
            + "; ".join(misses) + "." + runs)


def own_return_lines(results: dict[str, dict[str, Any]], families: dict[str, str],
                     cells: list[tuple], classes: list[str], n_tasks: int) -> list[str]:
    """The table of the environment's own return per road class: per run, the mean return
    over the class's cells; per family, the interquartile mean of its runs (rliable's
    ``aggregate_iqm``: the middle half, for five runs the middle three) and their mean. A
    learned family is marked where its IQM does not beat the tuned added damper's return."""
    per_class, per_run = _class_returns(results, families, cells, classes, n_tasks)
    runs = {f: v[classes[0]].size for f, v in per_run.items()}
    damper = per_class.get("added-damping")
    lines = ["", "The environment's own return per 10 s episode: per run the mean over each "
             "class's cells, per family the interquartile mean (IQM) of its runs and, in "
             "brackets, their mean (a classical controller is one run); a learned family is "
             "marked where its IQM does not beat the tuned added damper:", "",
             "| controller | runs | " + " | ".join(f"class {c}" for c in classes) + " |",
             "|---|---|" + "---|" * len(classes)]
    for f, vals in per_class.items():
        cols = []
        for c in classes:
            iqm, mean = vals[c]
            text = (three_digits(iqm) if runs[f] == 1
                    else f"{three_digits(iqm)} ({three_digits(mean)})")
            if (damper is not None and _learned(f) is not None
                    and not iqm > damper[c][0]):
                text += " (below added-damping)"
            cols.append(text)
        lines.append(f"| {f} | {runs[f]} | " + " | ".join(cols) + " |")
    return lines


def three_digits(value: float) -> str:
    """``value`` without an exponent, to two decimals below 10, one below 100 and none
    above (-5.11, -56.5, -933, -5384): at least three significant digits from 1 on."""
    digits = 2 if abs(value) < 10 else 1 if abs(value) < 100 else 0
    return f"{value:.{digits}f}"


def _fmt(mean: float, ci: float, pct: bool = False, digits: int = 3) -> str:
    if pct:
        return (f"{100 * mean:+.1f} %" if not np.isfinite(ci)
                else f"{100 * mean:+.1f} ± {100 * ci:.1f} %")
    if not np.isfinite(ci):
        return f"{mean:.{digits}g}"
    return f"{mean:.{digits}g} ± {ci:.2g}"


def _obs_label(res: dict[str, Any]) -> str:
    """The observation mode, with the estimator that made an estimated preview."""
    est = res.get("estimator")
    return f"{res['observation']} ({est})" if isinstance(est, str) else res["observation"]


def scored_after(warmup_seconds: float, burn_in_seconds: float) -> str:
    """What an episode drives before its scored window, as the reports say it."""
    warm = f"a {warmup_seconds:g} s passive warm-up drive and " if warmup_seconds > 0 else ""
    return f"{warm}{burn_in_seconds:g} s under the controller"


def format_table(results: dict[str, dict[str, Any]], protocol: Protocol) -> str:
    """Markdown summary: protocol averages, changes against the references, the goal."""
    n_cells = len(protocol.cells())
    comps = compare(results, protocol)
    m = protocol.measurement()
    lines = [
        f"Protocol: classes {','.join(protocol.classes)}, speeds "
        f"{','.join(f'{s:g}' for s in protocol.speeds)} m/s, events {','.join(protocol.events)}; "
        f"{protocol.episodes} episode(s) of {protocol.episode_seconds:g} s per cell, scored "
        f"after {scored_after(protocol.warmup_seconds, protocol.burn_in_seconds)}; evaluation seed "
        f"{protocol.seed}; sensor noise x{m['sensor_noise']:g}, measured "
        f"speed with a per-drive bias within +-{100 * m['speed_bias_range']:g} % and "
        f"{100 * m['speed_noise']:g} % noise per step; mean over cells (95 % CI).",
        "",
        "| controller | obs | seat a_w (m/s²) | seat VDV | tyre load RMS | travel max (m) | "
        "over rattle | lift-off | force RMS (N) | terminated |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, res in results.items():
        vals = {m: protocol_mean(res, m, n_cells) for m in res["metrics"]}
        lines.append(
            f"| {name} | {_obs_label(res)} | {vals['seat_a_w']:.3f} | {vals['seat_vdv']:.3f}"
            f" | {vals['tyre_load_rms']:.3f} | {vals['travel_max']:.3f} | "
            f"{100 * vals['travel_over']:.1f} % | {100 * vals['lift_off']:.2f} % | "
            f"{vals['force_rms']:.0f} | {100 * vals['terminated']:.0f} % |")
    lines += ["", "Paired changes (same roads), mean of the per-cell mean ratios - 1:", "",
              "| controller | reference | Δ seat a_w | Δ tyre load RMS | Δ travel max | "
              "goal (a_w ≤ -30 %, tyre ≤ +10 %) |",
              "|---|---|---|---|---|---|"]
    for row in comps:
        tag = " (best classical, same info)" if row["best_classical"] else ""
        goal = ""
        if row["reference"] == "passive":
            ok = row["d_seat_a_w"] <= -0.30 and row["d_tyre_load_rms"] <= 0.10
            goal = "met" if ok else "not met"
        lines.append(
            f"| {row['controller']} | {row['reference']}{tag} | "
            f"{_fmt(row['d_seat_a_w'], row['d_seat_a_w_ci95'], True)} | "
            f"{_fmt(row['d_tyre_load_rms'], row['d_tyre_load_rms_ci95'], True)} | "
            f"{_fmt(row['d_travel_max'], row['d_travel_max_ci95'], True)} | {goal} |")
    return "\n".join(lines) + "\n"


def _cell_table(rows: list[dict[str, Any]]) -> str:
    lines = ["| controller | class | speed | event | seat a_w | tyre load RMS | travel max |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(
            f"| {r['controller']} | {r['road_class']} | {r['speed']:g} | {r['event']} | "
            f"{_fmt(r['seat_a_w'], r['seat_a_w_ci95'])} | "
            f"{_fmt(r['tyre_load_rms'], r['tyre_load_rms_ci95'])} | "
            f"{_fmt(r['travel_max'], r['travel_max_ci95'])} |")
    return "\n".join(lines) + "\n"


def write_results(results: dict[str, dict[str, Any]], protocol: Protocol, out: Path,
                  command: str = "", plots: bool = True, benchmark: str | None = None) -> str:
    """Write results.csv, changes.csv, scores.csv, results.md and the plots atomically
    (``benchmark``: the recipe of :func:`seeds_section`'s first section); returns the
    table."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rows = summarise(results, protocol)
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    write_text_atomic(out / "results.csv", buf.getvalue())
    comps = compare(results, protocol)
    buf = io.StringIO()
    fields = [k for k in comps[0] if k != "cells"] if comps else ["controller"]
    writer = csv.DictWriter(buf, fieldnames=fields, extrasaction="ignore", lineterminator="\n")
    writer.writeheader()
    writer.writerows(comps)
    write_text_atomic(out / "changes.csv", buf.getvalue())
    table = format_table(results, protocol)
    md = ["# Evaluation results", ""]
    if command:
        md += ["Command:", "", f"    {command}", ""]
    seeds_md = seeds_section(results, protocol, out, plots=plots, benchmark=benchmark)
    md += [table, seeds_md, "## Per cell", "", _cell_table(rows)]
    if plots:
        from agents.plots import plot_results

        paths = plot_results(results, protocol, out)
        md += ["## Plots", ""] + [f"![{p.stem}]({p.name})" for p in paths]
    write_text_atomic(out / "results.md", "\n".join(md) + "\n")
    return table
