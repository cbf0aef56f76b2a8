"""experiments.cold_start: estimated-preview agents before the estimator is ready."""

import json

import gymnasium as gym
import numpy as np
import pytest

import road_env  # noqa: F401  (registers the environment)
from agents.training import vehicle_settings
from experiments import cold_start
from road_env.observation import observation_layout


def test_the_flag_columns_are_where_the_estimate_writes_its_flags():
    """write_estimate puts flag m at N_BLIND + preview_steps + m."""
    from road_env.observation import N_BLIND

    np.testing.assert_array_equal(cold_start.flag_columns(10, "active"),
                                  N_BLIND + 10 + np.arange(10))
    names = [n for n, *_ in observation_layout("estimated", 10)]
    assert names[N_BLIND + 10] == "rear_preview_valid_1"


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
    assert all(r["runs"] == 5 and len(r["force_rms"]) == 2 for r in rows)
    # Before the estimator is ready the observed input is not the one of training; after
    # the warm-up the estimator is ready from the start.
    assert rows[0]["force_rms"][0] > 2 * rows[1]["force_rms"][0]
    assert rows[0]["force_rms"][0] > 2 * rows[2]["force_rms"][0]
    text = (out / "results.md").read_text()
    assert "| A | ppo_linear_comfort-blind | from rest | 5 |" in text
    assert "| 0-5 s | 5-10 s |" in text


def test_the_scored_return_is_the_evaluations():
    """drive's return over the scored window is agents.evaluate.rollout's, same protocol."""
    from agents.evaluate import Protocol, rollout
    from agents.training import TrainedAgent

    agent = TrainedAgent(cold_start.SHIPPED / "passenger_car_25ms"
                         / "ppo_linear_comfort-estimated-s0")
    protocol = Protocol(classes=("A", "C"), speeds=(20.0,), events=("none",), episodes=1,
                        burn_in_seconds=3.0, episode_seconds=2.0, roads="training",
                        env_kwargs=vehicle_settings("passenger_car_25ms"),
                        vehicle="passenger_car_25ms")
    got = cold_start.drive(agent, protocol)
    want = rollout(agent, protocol, keep_traces=False)["metrics"]["return"]
    assert got["return"] == pytest.approx(float(np.mean(want)), rel=1e-12)
    assert len(got["force_rms"]) == 1 and got["seconds"] == pytest.approx(5.0)
    with pytest.raises(ValueError, match="has the 'blind' observation"):
        cold_start.drive(TrainedAgent(cold_start.SHIPPED / "passenger_car_25ms"
                                      / "ppo_linear_comfort-blind-s0"), protocol, True)


@pytest.mark.parametrize("argv, message", [
    (["--episodes", "0"], "--episodes must be >= 1 (got 0)"),
    (["--classes", "Z"], "road class 'Z' is not an ISO 8608 class"),
    (["--speed", "0"], "--speed must be a finite number > 0, got 0.0"),
    (["--family", "no_such_recipe"], "--family 'no_such_recipe': no shipped"),
    (["--family", "ppo_linear_comfort*"], "--family must be a recipe's name"),
    (["--burn-in-seconds", "-1"], "--burn-in-seconds must be a finite number >= 0, got -1.0")])
def test_bad_arguments_are_refused(argv, message, tmp_path, capsys):
    with pytest.raises(SystemExit):
        cold_start.main([*argv, "--out", str(tmp_path / "x")])
    assert message in capsys.readouterr().err
    assert not (tmp_path / "x").exists()
