"""The evaluation report's statements on the preview's value."""

from __future__ import annotations

import numpy as np

from agents.aggregate import improvement_table
from agents.report import learned_families, recovery_lines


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
