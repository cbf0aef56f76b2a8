"""The online-quality command: one small cell, its files, its scoring convention, bad input."""

from __future__ import annotations

import functools
import json

import numpy as np
import pytest

from estimators.metrics import band_mac
from experiments.online_quality import delay_error, main, run_episode, score_tail, summarise
from road_env.estimator import resolve_estimator


def test_one_cell_writes_table_and_json(tmp_path, capsys):
    main(["--out", str(tmp_path), "--classes", "c", "--speeds", "20",
          "--policies", "passive,skyhook", "--episode-seconds", "20", "--score-seconds", "8"])
    results = json.loads((tmp_path / "online_quality.json").read_text())
    table = (tmp_path / "online_quality.md").read_text()
    assert not list(tmp_path.glob("*.tmp"))
    runs = {(c["car"], c["policy"]) for c in results["cells"]}
    assert runs == {("nominal", "passive"), ("nominal", "skyhook"), ("perturbed", "passive")}
    for cell in results["cells"]:
        assert cell["steps"] == 2000 and not cell["terminated"]
        assert len(cell["mac"]) == len(cell["relative_error"]) == 2
        assert cell["worse_mac"] == min(cell["mac"])
        assert cell["meets_target"] == (cell["worse_mac"] >= 0.9)
        assert cell["worse_mac"] > 0.9  # a class-C road at 20 m/s, after warm-up
        # The default estimator finds the delay of an integer-sample lag to within 2 %.
        assert abs(cell["delay_error"]["mean"]) < 2.0
    assert "| nominal | skyhook | C |" in table and "| perturbed | passive | C |" in table
    met = sum(c["meets_target"] for c in results["cells"])
    assert f"All: {met}/3 cells meet the target." in table
    assert table.strip() in capsys.readouterr().out
    assert "The estimator's wheelbase delay against the true one" in table


def test_delay_error_is_relative_over_the_tail_only():
    true = 0.13
    delay = np.concatenate([np.full(500, 0.5 * true), np.full(300, 1.02 * true),
                            np.full(100, 0.99 * true)])
    err = delay_error(delay, true, 0.01, 4.0)  # the last 400 steps
    assert err["mean"] == pytest.approx((200 * 2.0 + 100 * 2.0 + 100 * -1.0) / 400)
    assert err["max_abs"] == pytest.approx(2.0)
    assert delay_error(np.zeros(0), true, 0.01, 4.0) is None


def test_score_is_band_mac_of_the_whole_record_on_its_tail():
    ep = run_episode("B", 15.0, "random", episode_seconds=15.0)
    road, est, dt = ep["road"], ep["estimate"], ep["dt"]
    assert road.shape == est.shape == (1500, 2) and dt == 0.01
    whole = score_tail(road, est, dt, 15.0)
    np.testing.assert_allclose(whole["mac"], band_mac(road, est, dt, trim=0.0))
    tail = score_tail(road, est, dt, 4.0)
    assert all(0.0 <= m <= 1.0 for m in tail["mac"])
    with pytest.raises(ValueError, match="score_seconds"):
        score_tail(road, est, dt, 16.0)


def test_random_policy_is_seeded():
    a = run_episode("A", 10.0, "random", seed=3, episode_seconds=2.0)
    b = run_episode("A", 10.0, "random", seed=3, episode_seconds=2.0)
    c = run_episode("A", 10.0, "random", seed=4, episode_seconds=2.0)
    assert a["action"].shape == (200, 2) and np.abs(a["action"]).max() <= 1.0
    np.testing.assert_array_equal(a["action"], b["action"])
    assert not np.array_equal(a["action"], c["action"])
    with pytest.raises(ValueError, match="unknown policy"):
        run_episode("A", 10.0, "lqr", episode_seconds=2.0)


def test_summary_marks_failed_cells():
    cells = [{"car": "nominal", "policy": "passive", "class": "A", "speed": 10.0,
              "mac": None, "relative_error": None, "worse_mac": None, "meets_target": False}]
    res = {"cells": cells, "speeds": [10.0], "band": [0.5, 20.0], "score_seconds": 40.0,
           "episode_seconds": 60.0, "sensor_noise": 1.0, "seed": 0, "target_mac": 0.9,
           "seconds": 1.0}
    text = summarise(res)
    assert "| nominal | passive | A | fail | fail |" in text
    assert "All: 0/1 cells meet the target." in text


@pytest.mark.parametrize("args, message", [
    (["--classes", "AZ"], "ISO class letters"),
    (["--speeds", "10,fast"], "comma list of speeds"),
    (["--speeds", "0"], "> 0"),
    (["--policies", "passive,lqr"], "unknown policy"),
    (["--episode-seconds", "nan"], "finite"),
    (["--episode-seconds", "20", "--score-seconds", "30"], "must not exceed"),
    (["--sensor-noise", "-1"], ">= 0"),
    (["--instrument-band", "5"], "LO,HI"),
    (["--instrument-band", "12,6"], "0 < LO < HI"),
    (["--fit-band", "20,0.5"], "0 < LO < HI"),
    (["--fit-band", "0.5,60"], "--fit-band 0.5,60: band must satisfy"),
    (["--fit-shelf", "2"], "HZ,GAIN"),
    (["--fit-shelf", "2,1.5"], "0 < GAIN < 1"),
    (["--fit-shelf", "80,0.5"], "--fit-shelf 80,0.5: fit_shelf must be"),
    (["--instrument-band", "6,12", "--preview-hp", "0.6"], "--preview-hp 0.6: preview_hp"),
    (["--settle", "0"], "--settle"),
    (["--settle", "7"], "--settle 7: warmup=10.0 s leaves less than"),
])
def test_bad_cli_input_is_a_clear_error(tmp_path, capsys, args, message):
    with pytest.raises(SystemExit) as err:
        main(["--out", str(tmp_path / "out"), *args])
    assert err.value.code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_estimator_options_reach_the_estimator(tmp_path):
    """--instrument-band, --fit-band, --fit-shelf and --settle change the estimate (and
    are recorded), their defaults do not."""
    args = ["--classes", "A", "--speeds", "25", "--policies", "skyhook", "--episode-seconds",
            "15", "--score-seconds", "5"]
    default = main(["--out", str(tmp_path / "a"), *args])
    for option, same_value, other_value, recorded in (
            ("--instrument-band", "6,12", "2,12", (2.0, 12.0)),
            ("--fit-band", "0.5,20", "0.5,25", (0.5, 25.0)),
            ("--fit-shelf", "none", "2,0.25", (2.0, 0.25)),
            ("--settle", "2", "3", 3.0)):
        key = option[2:].replace("-", "_")
        key = "band" if key == "fit_band" else key
        same = main(["--out", str(tmp_path / "b"), *args, option, same_value])
        other = main(["--out", str(tmp_path / "c"), *args, option, other_value])
        assert other["estimator_options"][key] == recorded
        assert default["cells"][0]["mac"] == same["cells"][0]["mac"]
        assert default["cells"][0]["mac"] != other["cells"][0]["mac"]


def test_preview_entries_are_scored_against_the_oracle_entries():
    """score_entries compares entry i with h2(t + i dt) - h2(t) of the record: an exact
    preview scores 1 whatever its bound, a one-step-late one does not."""
    from experiments.online_quality import score_entries

    rng = np.random.default_rng(0)
    n, dt = 3000, 0.01
    rear = np.cumsum(rng.normal(size=n)) * 1e-3
    road = np.column_stack([rear, rear])
    exact = np.column_stack([np.r_[rear[i:], np.zeros(i)] - rear for i in range(1, 4)])
    valid = np.ones((n, 3), dtype=bool)
    valid[:, 2] = False
    s = score_entries(road, exact, valid, dt, 20.0)
    assert s["entries"] == [1, 2]
    np.testing.assert_allclose(s["mac"], 1.0)
    np.testing.assert_allclose(s["relative_error"], 0.0, atol=1e-9)
    assert all(0.0 < b < 1.0 for b in s["bound_mac"])
    late = np.roll(exact, 1, axis=0)
    assert max(score_entries(road, late, valid, dt, 20.0)["mac"]) < 0.9


def test_estimator_and_speed_bias_options(tmp_path):
    res = main(["--out", str(tmp_path), "--classes", "C", "--speeds", "20", "--policies",
                "passive", "--episode-seconds", "20", "--score-seconds", "8",
                "--estimator", "paper_ica", "--speed-bias", "-0.03"])
    assert res["estimator"] == "paper_ica" and res["speed_bias"] == -0.03
    cell = res["cells"][0]
    assert cell["preview"]["entries"] and len(cell["preview"]["mac"]) == len(
        cell["preview"]["bound_mac"])
    assert cell["worse_mac"] < 0.5  # the paper's ICA does not recover the road
    table = (tmp_path / "online_quality.md").read_text()
    assert "Estimator paper_ica, speed bias -3 %" in table
    with pytest.raises(SystemExit):
        main(["--out", str(tmp_path), "--estimator", "nonesuch"])
    with pytest.raises(SystemExit):
        main(["--out", str(tmp_path), "--speed-bias", "0.7"])


def test_randomised_vehicles_reach_the_env_and_the_report():
    from experiments import online_quality

    ep = online_quality.run_episode("C", 20.0, "passive", seed=1, episode_seconds=12.0,
                                    randomise=True)
    fixed = online_quality.run_episode("C", 20.0, "passive", seed=1, episode_seconds=12.0)
    np.testing.assert_array_equal(ep["road"], fixed["road"])  # same road, another car
    assert np.abs(ep["estimate"][-100:]).max() > 0  # ready
    assert not np.array_equal(ep["estimate"], fixed["estimate"])


def test_smooth_road_keeps_the_delay_fit_rows_through_small_delay_moves():
    # Class A, 10 m/s, speed given 3 % low: the tracked delay wanders by 1-2 % here. With the
    # delay fit restarted on every 1 % move (delay_reset=0.01) this drive scores 0.82.
    ep = run_episode("A", 10.0, "passive", seed=2, speed_bias=-0.03)
    assert min(score_tail(ep["road"], ep["estimate"], ep["dt"], 40.0)["mac"]) >= 0.9
    eager = run_episode("A", 10.0, "passive", seed=2, speed_bias=-0.03,
                        estimator=functools.partial(resolve_estimator("wheel_eom_delay"),
                                                    delay_reset=0.01))
    assert min(score_tail(eager["road"], eager["estimate"], eager["dt"], 40.0)["mac"]) < 0.9
