"""experiments.reward_weights: train.py runs scored by the controllers' tuning criterion."""

import json

import pytest

import train
from experiments import reward_weights


def test_runs_are_scored_with_the_weights_they_trained_on(tmp_path):
    """A run trained with the recipe's ``env_kwargs`` w_travel 0.2 reports that weight; the
    references are scored on the same roads (passive: no change, so a zero score; the tuned
    LQG: a large seat a_w reduction, so a negative one)."""
    run = tmp_path / "run"
    assert train.main(["--hyperparams", "hyperparams/ppo_linear.yml", "--timesteps", "100",
                       "--episode-seconds", "1", "--eval-freq", "150", "--eval-episodes", "1",
                       "--final-eval-episodes", "0", "--no-progress", "--n-envs", "2",
                       "--algo-kwargs", '{"n_steps": 50, "batch_size": 50, "n_epochs": 1, '
                                        '"env_kwargs": {"w_travel": 0.2}}',
                       "--out", str(run)]) == 0
    out = tmp_path / "scores"
    assert reward_weights.main(["--vehicle", "paper", "--agents", str(run), "--episodes", "1",
                                "--episode-seconds", "1", "--out", str(out)]) == 0
    rows = {r["name"]: r for r in json.loads((out / "results.json").read_text())["rows"]}
    assert rows["passive"]["score"] == 0.0 and rows["passive"]["d_seat_a_w"] == 0.0
    assert rows["lqr"]["score"] < -0.3
    assert rows["run"]["weights"]["w_travel"] == 0.2
    assert rows["run"]["weights"]["w_comfort"] == 1.0
    text = (out / "results.md").read_text()
    # the training seed, then the one weight set away from 1; one learning rate: no column
    assert "| run | what | seed | w_travel | seat a_w |" in text
    assert "| run | ppo_linear_custom-blind | 0 | 0.2 |" in text
    assert "| passive | reference |  |  |" in text


def test_the_table_shows_the_learning_rate_where_the_runs_differ():
    base = {"what": "f", "seat_a_w": 0.1, "d_seat_a_w": -0.5, "d_tyre_load": 0.0,
            "travel_over": 0.01, "return": -1.0, "score": -0.5}
    weights = {"w_comfort": 1.0, "w_travel": 1.0, "w_tyre_load": 1.0, "w_actuator": 0.01}
    rows = [{"name": "passive", **base},
            {"name": "a", **base, "weights": weights, "seed": 1000, "learning_rate": "0.001"},
            {"name": "b", **base, "weights": weights, "seed": 1001, "learning_rate": "lin_1e-3"}]
    text = reward_weights.table(rows)
    assert text.splitlines()[0].startswith("| run | what | seed | learning rate | seat a_w |")
    assert "| a | f | 1000 | 0.001 | 0.100 |" in text
    assert "| b | f | 1001 | lin_1e-3 | 0.100 |" in text
    assert "| passive | reference" not in text and "| passive | f |  |  | 0.100 |" in text


@pytest.mark.parametrize("argv", [["--episodes", "0"], ["--seed", "-1"],
                                  ["--episode-seconds", "0"], ["--vehicle", "tank"]])
def test_bad_arguments_are_refused(argv, tmp_path):
    with pytest.raises(SystemExit):
        reward_weights.main([*argv, "--agents", "agents/shipped/paper/ppo-blind-s0",
                             "--out", str(tmp_path / "x")])
    assert not (tmp_path / "x").exists()


def test_a_directory_without_a_run_is_refused(tmp_path, capsys):
    with pytest.raises(SystemExit):
        reward_weights.main(["--agents", str(tmp_path), "--out", str(tmp_path / "x")])
    assert "is not a train.py run directory" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()
