"""experiments.cold_start: estimated-preview agents before the estimator is ready."""

import json

import gymnasium as gym
import numpy as np
import pytest

import road_env  # noqa: F401  (registers the environment)
from agents.training import vehicle_settings
from experiments import cold_start
from road_env.observation import observation_layout


def test_the_flag_columns_are_the_layouts_validity_flags():
    names = [n for n, *_ in observation_layout("estimated", 10)]
    assert [names[k] for k in cold_start.flag_columns(10, "active")] == [
        f"rear_preview_valid_{i}" for i in range(1, 11)]


def test_ready_flags_are_the_ones_the_ready_estimator_sets():
    """After the registered warm-up the estimator is ready: the env's flags are what
    ready_flags writes into the same observation with its flags cleared."""
    env = gym.make_vec("road_env/HalfCar-v0", num_envs=3,
                       vectorization_mode="vector_entry_point", speed=30.0,
                       **vehicle_settings("passenger_car_25ms"))
    obs, _ = env.reset(seed=0)
    n_valid = env.unwrapped.core.n_valid.copy()
    env.close()
    flags = cold_start.flag_columns(10, "active")
    assert obs[:, flags].any(axis=1).all() and (n_valid < 10).all()  # some entries invalid
    cleared = obs.copy()
    cleared[:, flags] = 0.0
    cleared[1, flags[0]] = 1.0  # a member whose estimator is ready is left alone
    got = cold_start.ready_flags(cleared, flags, n_valid)
    np.testing.assert_array_equal(got[[0, 2]], obs[[0, 2]])
    np.testing.assert_array_equal(got[1], cleared[1])
    assert cleared[0, flags].sum() == 0.0  # the caller's array is not changed


def test_the_table_holds_every_start(tmp_path):
    out = tmp_path / "cold"
    assert cold_start.main(["--vehicle", "passenger_car_25ms", "--classes", "A",
                            "--episodes", "1", "--burn-in-seconds", "5",
                            "--episode-seconds", "5", "--out", str(out)]) == 0
    rows = json.loads((out / "results.json").read_text())["rows"]
    assert [(r["name"], r["start"]) for r in rows] == [
        ("ppo_linear_comfort-estimated", "from rest, as observed"),
        ("ppo_linear_comfort-estimated", "from rest, validity flags as when ready"),
        ("ppo_linear_comfort-estimated", "after the 10 s warm-up"),
        ("ppo_linear_comfort-blind", "from rest")]
    assert all(r["runs"] == 5 and len(r["force_rms"]) == 2 and r["return"] < 0 for r in rows)
    # Before the estimator is ready the observed input is not the one of training.
    assert rows[0]["force_rms"][0] > 2 * rows[1]["force_rms"][0]
    assert "| A | ppo_linear_comfort-blind | from rest | 5 |" in (out / "results.md").read_text()


@pytest.mark.parametrize("argv", [["--episodes", "0"], ["--classes", "Z"], ["--speed", "0"],
                                  ["--family", "no_such_recipe"], ["--burn-in-seconds", "-1"]])
def test_bad_arguments_are_refused(argv, tmp_path):
    with pytest.raises(SystemExit):
        cold_start.main([*argv, "--out", str(tmp_path / "x")])
    assert not (tmp_path / "x").exists()
