"""Across-seed statistics (rliable): what each aggregate must give on known scores."""

from __future__ import annotations

import numpy as np
import pytest

from agents.aggregate import (
    improvement_table,
    interval_table,
    normalised_scores,
    recovered_fraction,
)


def _result(aw, cells):
    return {"metrics": {"seat_a_w": np.asarray(aw, float)}, "cell": np.asarray(cells)}


def test_normalised_scores_are_passive_over_run_per_task():
    cells = [0, 0, 1, 1]
    results = {"passive": _result([2, 2, 4, 4], cells), "a-s0": _result([1, 1, 1, 1], cells),
               "a-s1": _result([2, 2, 2, 2], cells)}
    scores = normalised_scores(results, {"passive": "passive", "a-s0": "a", "a-s1": "a"}, 2)
    np.testing.assert_allclose(scores["passive"], [[1, 1]])
    np.testing.assert_allclose(scores["a"], [[2, 4], [1, 2]])
    with pytest.raises(ValueError, match="need the 'passive' results"):
        normalised_scores({"a": results["a-s0"]}, {"a": "a"}, 2)


def test_iqm_interval_and_improvement_on_known_scores():
    rng = np.random.default_rng(0)
    low = rng.uniform(1.0, 2.0, (5, 20))
    high = low + 3.0
    rows = {r["family"]: r for r in interval_table({"low": low, "high": high}, reps=200)}
    flat = np.sort(low.ravel())
    iqm = flat[25:75].mean()  # the middle half of 100 scores
    assert rows["low"]["iqm"] == pytest.approx(iqm)
    assert rows["low"]["iqm_lo"] <= rows["low"]["iqm"] <= rows["low"]["iqm_hi"]
    assert rows["high"]["iqm"] == pytest.approx(iqm + 3.0)
    poi = improvement_table({"low": low, "high": high}, [("high", "low"), ("low", "high"),
                                                       ("high", "absent")], reps=200)
    assert [(r["x"], r["probability"]) for r in poi] == [("high", 1.0), ("low", 0.0)]


def test_an_interval_does_not_depend_on_the_other_families_of_the_report():
    rng = np.random.default_rng(2)
    a, b, c = (rng.uniform(1.0, 3.0, (5, 12)) for _ in range(3))
    alone = interval_table({"a": a}, reps=200)[0]
    beside = {r["family"]: r for r in interval_table({"c": c, "a": a, "b": b}, reps=200)}
    assert beside["a"] == alone
    twin = interval_table({"a": a, "a_twin": a.copy()}, reps=200)
    assert twin[0]["iqm"] == twin[1]["iqm"]
    assert twin[0]["iqm_lo"] != twin[1]["iqm_lo"]  # the same scores, another stream
    one = improvement_table({"a": a, "b": b}, [("a", "b")], reps=200)
    many = improvement_table({"a": a, "b": b, "c": c}, [("c", "b"), ("a", "b"), ("c", "a")],
                             reps=200)
    assert many[1] == one[0]


def test_intervals_do_not_depend_on_numpys_global_random_state():
    rng = np.random.default_rng(4)
    a, b = rng.uniform(1.0, 3.0, (5, 12)), rng.uniform(1.0, 3.0, (4, 12))
    runs = []
    for global_seed in (1, 2):
        np.random.seed(global_seed)  # noqa: NPY002 (the legacy global state is the subject)
        runs.append((interval_table({"a": a}, reps=200),
                     improvement_table({"a": a, "b": b}, [("a", "b")], reps=200),
                     recovered_fraction(b, a, a + 1.0, reps=200)))
    assert runs[0] == runs[1]


def test_recovered_fraction_is_zero_for_blind_and_one_for_oracle():
    rng = np.random.default_rng(1)
    blind = rng.uniform(1.0, 2.0, (5, 10))
    oracle = blind + 1.0
    assert recovered_fraction(blind, blind.copy(), oracle, reps=100)["fraction"] == 0.0
    rec = recovered_fraction(blind, oracle.copy(), oracle, reps=100)
    assert rec["fraction"] == pytest.approx(1.0) and rec["oracle_gain"] == pytest.approx(1.0)
    half = recovered_fraction(blind, blind + 0.5, oracle, reps=300)
    assert half["fraction"] == pytest.approx(0.5) and half["lo"] < 0.5 < half["hi"]


def test_probability_of_improvement_is_rliables():
    from rliable import metrics

    from agents.aggregate import probability_of_improvement

    rng = np.random.default_rng(3)
    for runs_x, runs_y, tasks in ((5, 5, 27), (3, 7, 4), (1, 4, 9)):
        x = rng.integers(0, 4, (runs_x, tasks)).astype(float)  # many ties
        y = rng.integers(0, 4, (runs_y, tasks)).astype(float)
        x[:, 0] = y[:, 0] = 1.0  # a task where every pair ties
        assert probability_of_improvement(x, y) == metrics.probability_of_improvement(x, y)
        x, y = rng.normal(size=(runs_x, tasks)), rng.normal(size=(runs_y, tasks))
        assert probability_of_improvement(x, y) == metrics.probability_of_improvement(x, y)
    same = rng.normal(size=(5, 6))
    assert probability_of_improvement(same, same) == 0.5


def test_a_preview_agent_is_paired_with_the_blind_agent_of_its_recipe_and_seed():
    from agents.statistics import blind_references

    def run(family, observation, seed=None):
        return {"family": family, "observation": observation, "train_seed": seed}

    results = {"passive": run("passive", "blind"),
               "ppo-blind-s0": run("ppo-blind", "blind", 0),
               "ppo-blind-s1": run("ppo-blind", "blind", 1),
               "ppo_linear-blind-s1": run("ppo_linear-blind", "blind", 1),
               "ppo-oracle-s1": run("ppo-oracle", "oracle", 1),
               "ppo-estimated-s7": run("ppo-estimated", "estimated", 7),
               "this run (sac-estimated-s0)": run("sac-estimated", "estimated", 0)}
    assert blind_references(results, "ppo-oracle-s1") == ["ppo-blind-s1"]
    assert blind_references(results, "ppo-estimated-s7") == ["ppo-blind-s0", "ppo-blind-s1"]
    assert blind_references(results, "this run (sac-estimated-s0)") == [
        "ppo-blind-s0", "ppo-blind-s1", "ppo_linear-blind-s1"]
    # A recipe without blind agents: those of the longest recipe it extends as <base>_<x>.
    results["ppo_linear_hp-estimated-s1"] = run("ppo_linear_hp-estimated", "estimated", 1)
    results["ppo_lin-estimated-s1"] = run("ppo_lin-estimated", "estimated", 1)
    results["td3_hp-estimated-s1"] = run("td3_hp-estimated", "estimated", 1)
    assert blind_references(results, "ppo_linear_hp-estimated-s1") == ["ppo_linear-blind-s1"]
    assert blind_references(results, "ppo_lin-estimated-s1") == ["ppo-blind-s1"]
    assert blind_references(results, "td3_hp-estimated-s1") == [
        "ppo-blind-s0", "ppo-blind-s1", "ppo_linear-blind-s1"]


def test_the_bootstraps_are_rliables_with_their_own_random_state():
    """Given the random state rliable draws from (numpy's global one), the bootstraps of
    agents.aggregate draw the same resamples and give rliable's intervals to the bit."""
    import warnings

    from rliable import library as rly
    from rliable import metrics

    from agents.aggregate import _stratified_bootstraps

    stratified, independent = _stratified_bootstraps()
    rng = np.random.default_rng(5)
    x, y = rng.uniform(1.0, 3.0, (5, 9)), rng.uniform(1.0, 3.0, (3, 9))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)
        np.random.seed(7)  # noqa: NPY002 (the state rliable's bootstraps draw from)
        _, ref = rly.get_interval_estimates({"x": x, "xy": (x, y)}, lambda *a: np.array(
            [metrics.aggregate_iqm(a[0]) - (metrics.aggregate_iqm(a[1]) if len(a) > 1 else 0)]),
            reps=100)
    own = np.random.RandomState(7)
    got_x = stratified(x, seed=own).conf_int(
        lambda a: np.array([metrics.aggregate_iqm(a)]), reps=100, method="percentile")
    got_xy = independent(x, y, seed=own).conf_int(
        lambda a, b: np.array([metrics.aggregate_iqm(a) - metrics.aggregate_iqm(b)]), reps=100,
        method="percentile")
    np.testing.assert_array_equal(got_x, ref["x"])
    np.testing.assert_array_equal(got_xy, ref["xy"])
