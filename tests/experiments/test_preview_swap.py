"""experiments.preview_swap: estimated-preview agents given the true rear preview."""

import json
from pathlib import Path

import numpy as np
import pytest

from agents.training import TrainedAgent
from experiments import preview_swap

SHIPPED = Path(preview_swap.__file__).resolve().parent.parent / "agents" / "shipped"


def test_the_agent_reads_the_oracle_observations_own_entries():
    agent = TrainedAgent(SHIPPED / "passenger_car_25ms" / "ppo_linear_comfort-estimated-s0")
    swapped = preview_swap.TruePreview(agent)
    assert (swapped.observation, swapped.estimator) == ("oracle", None)
    obs = np.random.default_rng(0).normal(size=(3, agent.obs_dim + agent.preview_steps))
    start = np.ones(3, dtype=bool)
    got, _ = swapped.predict(obs, episode_start=start)
    want, _ = agent.predict(obs[:, :agent.obs_dim], episode_start=start)
    np.testing.assert_array_equal(got, want)
    with pytest.raises(ValueError, match="TruePreview takes an 'estimated' agent"):
        preview_swap.TruePreview(
            TrainedAgent(SHIPPED / "passenger_car_25ms" / "ppo_linear_comfort-oracle-s0"))


def test_the_table_holds_every_group_of_the_family(tmp_path):
    out = tmp_path / "swap"
    assert preview_swap.main(["--vehicle", "passenger_car_25ms", "--episodes", "1",
                              "--episode-seconds", "1", "--burn-in-seconds", "10",
                              "--out", str(out)]) == 0
    rows = json.loads((out / "results.json").read_text())["rows"]
    assert [r["name"] for r in rows] == [
        "passive", "ppo_linear_comfort-blind", "ppo_linear_comfort-oracle",
        "ppo_linear_comfort-oracle_rear", "ppo_linear_comfort-estimated",
        "ppo_linear_comfort-estimated given the true preview"]
    assert rows[0]["all"]["force_rms"] == 0.0 and all(r["runs"] == 5 for r in rows[1:])
    text = (out / "results.md").read_text()
    assert "| ppo_linear_comfort-estimated given the true preview | 5 |" in text
    assert "scored after 10 s under the controller" in text


@pytest.mark.parametrize("argv", [["--episodes", "0"], ["--episode-seconds", "0"],
                                  ["--family", "no_such_recipe"], ["--vehicle", "tank"],
                                  ["--warmup-seconds", "-1"], ["--burn-in-seconds", "-1"]])
def test_bad_arguments_are_refused(argv, tmp_path):
    with pytest.raises(SystemExit):
        preview_swap.main([*argv, "--out", str(tmp_path / "x")])
    assert not (tmp_path / "x").exists()
