"""experiments.preview_swap: estimated-preview agents given the true rear preview."""

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import road_env
from agents.training import TrainedAgent, vehicle_settings
from estimators.online import HIGH_PASSED_PREVIEW_HZ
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


def test_no_preview_zeroes_the_entries_and_keeps_the_rest():
    from road_env.observation import observation_layout

    agent = TrainedAgent(SHIPPED / "passenger_car_25ms" / "ppo_linear_comfort-estimated-s0")
    blanked = preview_swap.NoPreview(agent)
    assert (blanked.observation, blanked.estimator) == ("estimated", agent.estimator)
    names = [n for n, *_ in observation_layout("estimated", agent.preview_steps)]
    zeroed = [names[k] for k in blanked.entries]
    assert zeroed == [f"rear_preview_{i}" for i in range(1, agent.preview_steps + 1)] + [
        "front_road_now_minus_rear_road_now"]
    env = gym.make_vec("road_env/HalfCar-v0", num_envs=3,
                       vectorization_mode="vector_entry_point", road_class="C",
                       **vehicle_settings("passenger_car_25ms"))
    obs, _ = env.reset(seed=0)
    env.close()
    seen = obs.copy()
    start = np.ones(3, dtype=bool)
    got, _ = blanked.predict(obs, episode_start=start)
    np.testing.assert_array_equal(obs, seen)  # the caller's observation is left alone
    flat = obs.copy()
    flat[:, blanked.entries] = 0.0
    want, _ = agent.predict(flat, episode_start=start)
    np.testing.assert_array_equal(got, want)
    assert np.abs(got - agent.predict(obs, episode_start=start)[0]).max() > 1e-3
    perfect = preview_swap.NoPreview(
        TrainedAgent(SHIPPED / "passenger_car_25ms" / "ppo_linear_comfort-oracle_rear-s0"))
    assert (perfect.observation, perfect.estimator) == ("oracle_rear", None)
    np.testing.assert_array_equal(perfect.entries, blanked.entries)


@pytest.mark.parametrize(("wrapper", "agent", "takes"), [
    ("TruePreview", "ppo_linear_comfort-oracle-s0", "'estimated'"),
    ("NoPreview", "ppo_linear_comfort-blind-s0", "'estimated' or 'oracle_rear'"),
    ("HighPassedPreview", "ppo_linear_comfort-oracle-s0", "'estimated'"),
    # not the default estimator
    ("HighPassedPreview", "ppo_linear_comfort_hp-estimated-s0", "'estimated'"),
])
def test_the_wrappers_refuse_an_agent_they_do_not_fit(wrapper, agent, takes):
    with pytest.raises(ValueError, match=f"{wrapper} takes an {takes} agent"):
        getattr(preview_swap, wrapper)(TrainedAgent(SHIPPED / "passenger_car_25ms" / agent))


def test_the_high_passed_row_runs_the_default_estimator_with_preview_hp():
    from road_env.estimator import resolve_estimator

    agent = TrainedAgent(SHIPPED / "passenger_car_25ms" / "ppo_linear_comfort-estimated-s0")
    hp = preview_swap.HighPassedPreview(agent)
    est = resolve_estimator(hp.estimator)(n_envs=2, sim_dt=1e-3, control_dt=0.01,
                                          params=road_env.VehicleParams(),
                                          preview_steps=agent.preview_steps)
    assert est.options["preview_hp"] == HIGH_PASSED_PREVIEW_HZ == 0.1
    assert {k: v for k, v in est.options.items() if k != "preview_hp"} == {
        k: v for k, v in resolve_estimator("wheel_eom_delay")(
            n_envs=2, sim_dt=1e-3, control_dt=0.01, params=road_env.VehicleParams(),
            preview_steps=agent.preview_steps).options.items() if k != "preview_hp"}
    assert hp.observation == "estimated"
    obs = np.random.default_rng(2).normal(scale=0.05, size=(3, agent.obs_dim))
    start = np.ones(3, dtype=bool)
    np.testing.assert_array_equal(hp.predict(obs, episode_start=start)[0],
                                  agent.predict(obs, episode_start=start)[0])


def test_the_table_holds_every_group_of_the_family(tmp_path):
    out = tmp_path / "swap"
    assert preview_swap.main(["--vehicle", "passenger_car_25ms", "--episodes", "1",
                              "--episode-seconds", "1", "--burn-in-seconds", "10",
                              "--out", str(out)]) == 0
    rows = json.loads((out / "results.json").read_text())["rows"]
    assert [r["name"] for r in rows] == [
        "passive", "ppo_linear_comfort-blind", "ppo_linear_comfort-oracle",
        "ppo_linear_comfort-oracle_rear", "ppo_linear_comfort-oracle_rear with no preview",
        "ppo_linear_comfort-estimated",
        "ppo_linear_comfort-estimated given the true preview",
        "ppo_linear_comfort-estimated with no preview",
        "ppo_linear_comfort-estimated with wheel_eom_delay_hp"]
    assert rows[0]["all"]["force_rms"] == 0.0 and all(r["runs"] == 5 for r in rows[1:])
    assert all(r["all"]["return"] < 0 for r in rows)
    text = (out / "results.md").read_text()
    assert "| ppo_linear_comfort-estimated given the true preview | 5 |" in text
    assert "| ppo_linear_comfort-estimated with no preview | 5 |" in text
    assert "scored after 10 s under the controller" in text


def test_a_variant_without_reference_agents_is_compared_with_its_base_recipes():
    """``ppo_linear_comfort_hp`` ships only estimated agents: its blind, oracle and
    oracle_rear rows are ``ppo_linear_comfort``'s; its estimated rows are its own."""
    car = SHIPPED / "passenger_car_25ms"
    for mode in ("blind", "oracle", "oracle_rear"):
        recipe, dirs = preview_swap.reference_dirs("passenger_car_25ms", "ppo_linear_comfort_hp",
                                                   mode)
        assert recipe == "ppo_linear_comfort"
        assert dirs == sorted(car.glob(f"ppo_linear_comfort-{mode}-s*")) and len(dirs) == 5
    recipe, dirs = preview_swap.reference_dirs("passenger_car_25ms", "ppo_linear_comfort_hp",
                                               "estimated")
    assert recipe == "ppo_linear_comfort_hp"
    assert [d.name for d in dirs] == [f"ppo_linear_comfort_hp-estimated-s{i}" for i in range(5)]
    assert preview_swap.reference_dirs("passenger_car_25ms", "other_recipe", "blind")[1] == []


@pytest.mark.parametrize("argv", [["--episodes", "0"], ["--episode-seconds", "0"],
                                  ["--family", "no_such_recipe"], ["--vehicle", "tank"],
                                  ["--warmup-seconds", "-1"], ["--burn-in-seconds", "-1"]])
def test_bad_arguments_are_refused(argv, tmp_path):
    with pytest.raises(SystemExit):
        preview_swap.main([*argv, "--out", str(tmp_path / "x")])
    assert not (tmp_path / "x").exists()
