"""agents.plots: one entry per family in every figure."""

import numpy as np

from agents.evaluate import Protocol
from agents.plots import _families, plot_results


def _result(rng, family, n_cells, steps=400):
    return {"metrics": {"seat_a_w": rng.uniform(0.1, 0.3, n_cells)},
            "cell": np.arange(n_cells), "seat_acc": rng.normal(size=(steps, n_cells)),
            "dt": 0.01, "family": family}


def test_runs_are_drawn_per_family(tmp_path):
    protocol = Protocol(episodes=1)
    n = len(protocol.cells())
    rng = np.random.default_rng(0)
    results = {"lqr": _result(rng, "lqr", n), "ppo-blind-s0": _result(rng, "ppo-blind", n),
               "ppo-blind-s1": _result(rng, "ppo-blind", n), "passive": {
                   **_result(rng, "passive", n)}}
    del results["passive"]["family"]  # a label without a family is its own
    assert _families(results) == {"lqr": ["lqr"], "ppo-blind": ["ppo-blind-s0", "ppo-blind-s1"],
                                  "passive": ["passive"]}
    paths = plot_results(results, protocol, tmp_path)
    assert [p.name for p in paths] == ["seat_aw_bars.png", "seat_spectrum.png", "bump_trace.png"]
    assert all(p.stat().st_size > 0 for p in paths)
