"""The evaluation report's statements on the preview's value."""

from __future__ import annotations

import numpy as np

from agents.aggregate import improvement_table
from agents.report import (
    damper_verdict,
    learned_families,
    own_return_lines,
    recovery_lines,
    seeds_section,
)


def test_the_recovered_fraction_is_stated_only_against_a_reference_that_beats_blind():
    """Oracle clearly above blind: the fraction (estimated halfway: 0.5); oracle_rear level
    with blind: no gain to recover, with its probability of improvement."""
    rng = np.random.default_rng(1)
    blind = rng.uniform(1.0, 2.0, (5, 20))
    scores = {"ppo-blind": blind, "ppo-oracle": blind + 2.0, "ppo-estimated": blind + 1.0,
              "ppo-oracle_rear": blind + rng.normal(0.0, 0.01, blind.shape)}
    learned = learned_families(list(scores))
    pairs = [(f"ppo-{x}", "ppo-blind") for x in ("oracle", "oracle_rear")]
    lines = [x for x in recovery_lines(learned, scores, improvement_table(scores, pairs,
                                                                          reps=200)) if x]
    assert lines[0].startswith("ppo: the estimated preview recovers 0.50 [")
    assert lines[0].endswith("of the oracle preview's IQM gain over blind (that gain: +2.000).")
    assert lines[1].startswith("ppo: the perfect estimate (oracle_rear) does not beat blind")
    assert "so there is no gain for the estimated preview to recover." in lines[1]


def _run(returns: list[float]) -> dict:
    """A result with one episode per cell of the given returns."""
    return {"metrics": {"return": returns}, "cell": list(range(len(returns)))}


def test_the_own_return_table_judges_a_family_by_the_iqm_of_its_runs():
    """Per class, a run's return is the mean over the class's cells and a family's the
    interquartile mean over its runs (five runs: the middle three), its mean beside it; the
    mark follows the IQM: one diverged seed does not sink a family, three weak ones do."""
    cells = [("A", 10.0, "none"), ("A", 20.0, "none"), ("C", 10.0, "none")]
    results = {"passive": _run([-9.0, -9.0, -90.0]),
               "added-damping": _run([-3.0, -4.0, -40.0])}  # class A: -3.5
    for seed, a in enumerate([-1.0, -2.0, -3.0, -4.0, -100.0]):  # IQM -3, mean -22
        results[f"ppo-blind-s{seed}"] = _run([a, a, -30.0])
    for seed, a in enumerate([-1.0, -3.6, -3.7, -3.8, -1.0]):  # IQM -2.77 (sorted: middle 3)
        results[f"ppo-oracle-s{seed}"] = _run([a, a, -50.0])
    for seed, a in enumerate([-1.0, -4.0, -4.0, -4.0, -4.0]):  # IQM -4
        results[f"ppo-estimated-s{seed}"] = _run([a, a, -30.0])
    families = {k: k.rsplit("-s", 1)[0] if k.startswith("ppo") else k for k in results}
    rows = {r.split(" | ")[0].lstrip("| "): r for r in
            own_return_lines(results, families, cells, ["A", "C"], len(cells))
            if r.startswith("| ") and "controller" not in r}
    assert rows["ppo-blind"] == "| ppo-blind | 5 | -3.00 (-22.0) | -30.0 (-30.0) |"
    assert rows["ppo-oracle"].endswith("| -2.77 (-2.62) | -50.0 (-50.0) (below added-damping) |")
    assert rows["ppo-estimated"] == ("| ppo-estimated | 5 | -4.00 (-3.40) (below added-damping) | "
                                     "-30.0 (-30.0) |")
    assert rows["added-damping"] == "| added-damping | 1 | -3.50 | -40.0 |"


def test_the_damper_verdict_names_each_family_and_class_it_misses():
    cells = [("A", 10.0, "none"), ("C", 10.0, "none")]
    results = {"passive": _run([-9.0, -90.0]), "added-damping": _run([-3.0, -40.0]),
               "skyhook": _run([-9.0, -90.0])}  # classical: never judged
    for seed in range(3):
        results[f"ppo-blind-s{seed}"] = _run([-2.0, -30.0])
        results[f"ppo-estimated-s{seed}"] = _run([-4.0, -30.0])
    families = {k: k.rsplit("-s", 1)[0] if k.startswith("ppo") else k for k in results}
    results["ppo-blind-s3"] = _run([-3.5, -30.0])  # one run below it on class A
    verdict = damper_verdict(results, families | {"ppo-blind-s3": "ppo-blind"},
                             {"ppo-blind", "skyhook"}, cells, ["A", "C"], 2)
    assert verdict.startswith("Every learned family here (1), judged by the interquartile "
                              "mean over its runs, beats the tuned added damper")
    assert verdict.endswith("Of their 4 runs, those below it: 1 on class A, 0 on class C.")
    del results["ppo-blind-s3"]
    verdict = damper_verdict(results, families, set(families.values()), cells, ["A", "C"], 2)
    assert ("own return: ppo-estimated on class A (-4.00 against -3.00). Of their 6 runs, "
            "those below it: 3 on class A, 0 on class C.") in verdict


class _Protocol:
    """The protocol's parts that the across-seeds section reads."""

    seed = 0
    classes = ("A", "C")

    @staticmethod
    def cells() -> list[tuple[str, float, str]]:
        return [("A", 10.0, "none"), ("C", 10.0, "none")]


def _scored(aw: list[float], ret: list[float]) -> dict:
    return {"metrics": {"seat_a_w": np.asarray(aw), "return": np.asarray(ret)},
            "cell": np.arange(len(aw))}


def test_the_benchmark_section_holds_its_recipe_and_the_classical_controllers(tmp_path):
    """The benchmark's section: its recipe's families (a mode it lacks from the recipe it
    varies) and the classical controllers, with numbers equal to the full section's."""
    rng = np.random.default_rng(0)
    results = {"passive": _scored([1.0, 2.0], [-9.0, -90.0]),
               "added-damping": _scored([0.8, 1.5], [-3.0, -40.0])}
    for recipe, modes in (("ppo", ("blind", "estimated")), ("ppo_x", ("estimated",)),
                          ("ppo_y", ("oracle",))):
        for mode in modes:
            for seed in range(3):
                aw = rng.uniform(0.3, 0.6, 2)
                results[f"{recipe}-{mode}-s{seed}"] = {**_scored(aw, [-2.0, -30.0]),
                                                     "family": f"{recipe}-{mode}"}
    md = seeds_section(results, _Protocol(), tmp_path, plots=False, benchmark="ppo_x")
    bench, full = md.split("## Across training seeds (rliable): every family")
    assert bench.startswith("## The benchmark: `ppo_x`")
    assert "ppo-blind from the recipe it varies" in bench
    rows = [r for r in bench.splitlines() if r.startswith("| ") and "---" not in r]
    assert {r.split(" | ")[0][2:] for r in rows if "runs" not in r and "P(X" not in r
            and not r.startswith("| X ")} >= {"ppo_x-estimated", "ppo-blind", "added-damping"}
    assert "ppo_y-oracle" not in bench and "ppo-estimated |" not in bench
    assert "ppo_y-oracle" in full
    iqm_rows = [r for r in bench.splitlines() if r.startswith("| ppo_x-estimated | 3 |")]
    assert iqm_rows and iqm_rows[0] in full  # the same interval in both sections
    assert "Every learned family here (2), judged by the interquartile mean" in bench
    assert seeds_section(results, _Protocol(), tmp_path, plots=False).startswith(
        "## Across training seeds (rliable): every family")
    only = {k: r for k, r in results.items() if not k.startswith(("ppo-estimated", "ppo_y"))}
    md = seeds_section(only, _Protocol(), tmp_path, plots=False, benchmark="ppo_x")
    assert "every family" not in md and md.startswith("## The benchmark: `ppo_x`")
