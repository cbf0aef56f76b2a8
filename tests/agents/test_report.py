"""The evaluation report's statements on the preview's value."""

from __future__ import annotations

import numpy as np

from agents.aggregate import improvement_table
from agents.report import learned_families, own_return_lines, recovery_lines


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
