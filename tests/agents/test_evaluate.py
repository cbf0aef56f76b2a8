"""The evaluation command: every controller on one short episode, outputs, bad input."""

from __future__ import annotations

import csv

import pytest

from agents.baselines import CONTROLLERS, SEMI_ACTIVE_CONTROLLERS, make_controller
from agents.evaluate import Protocol, main, rollout

SHORT = ["--episodes", "1", "--classes", "A", "--speeds", "20", "--events", "none,bump",
         "--episode-seconds", "1", "--burn-in-seconds", "2"]


def test_every_controller_one_short_episode(tmp_path, capsys):
    names = [n for n in CONTROLLERS if n not in SEMI_ACTIVE_CONTROLLERS]
    assert main(["--controllers", ",".join(names), "--out", str(tmp_path), *SHORT]) == 0
    with open(tmp_path / "results.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 2 * len(names)
    for col in ("controller", "road_class", "speed", "event", "seat_a_w", "seat_a_w_ci95",
                "tyre_load_rms", "travel_max"):
        assert col in rows[0]
    assert {r["controller"] for r in rows} == set(names)
    for f in ("results.md", "changes.csv", "seat_aw_bars.png", "seat_spectrum.png",
              "bump_trace.png"):
        assert (tmp_path / f).stat().st_size > 0
    assert not list(tmp_path.glob(".*tmp*")), "temporary files left behind"
    assert "Δ seat a_w" in capsys.readouterr().out


def test_semi_active_controllers_on_randomised_vehicles(tmp_path, capsys):
    args = ["--out", str(tmp_path), "--no-plots", *SHORT]
    assert main(["--actuation", "semi_active", "--randomise", *args]) == 0
    with open(tmp_path / "results.csv") as f:
        rows = list(csv.DictReader(f))
    assert {r["controller"] for r in rows} == set(SEMI_ACTIVE_CONTROLLERS)
    assert all(float(r["seat_a_w"]) > 0 for r in rows)
    with pytest.raises(SystemExit):
        main(["--actuation", "semi_active", "--controllers", "skyhook", *args])
    assert "another actuation" in capsys.readouterr().err


@pytest.mark.parametrize("args, message", [
    (["--controllers", "nosuch"], "unknown controller 'nosuch'"),
    (["--classes", "Z"], "road class 'Z'"),
    (["--speeds", "100"], "out of range"),
    (["--events", "crater"], "event 'crater'"),
    (["--episodes", "0"], "--episodes"),
    (["--benchmark", "ppo_nosuch"], "--benchmark 'ppo_nosuch' is not the recipe of any agent"),
    (["--benchmark-only"], "--benchmark-only evaluates the benchmark recipe's agents"),
    (["--benchmark", ""], "--benchmark '' is not the recipe of any agent"),
])
def test_bad_input_errors_before_work(tmp_path, capsys, args, message):
    with pytest.raises(SystemExit) as exc:
        main(["--out", str(tmp_path), "--controllers", "passive", *args])
    assert exc.value.code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "results.csv").exists()


def test_wrong_observation_mode_refused():
    with pytest.raises(ValueError, match="cannot be evaluated with 'oracle'"):
        rollout(make_controller("lqr"), Protocol(episodes=1, episode_seconds=0.1),
                observation="oracle")


def test_same_seed_same_roads():
    p = Protocol(classes=("E",), speeds=(30.0,), events=("pothole",), episodes=2,
                 episode_seconds=0.5, seed=3)
    a = rollout(make_controller("hybrid"), p)["metrics"]["seat_a_w"]
    b = rollout(make_controller("hybrid"), p)["metrics"]["seat_a_w"]
    c = rollout(make_controller("hybrid"), Protocol(**{**p.__dict__, "seed": 4}))
    assert (a == b).all() and (a != c["metrics"]["seat_a_w"]).all()


def test_the_protocol_measures_like_the_registered_id():
    from road_env.config import REGISTERED_MEASUREMENT

    assert Protocol().measurement() == REGISTERED_MEASUREMENT
    quiet = {"sensor_noise": 0.0, "speed_bias_range": 0.0, "speed_noise": 0.0}
    assert Protocol(env_kwargs=dict(quiet)).measurement() == quiet
    cell = {"classes": ("C",), "speeds": (20.0,), "events": ("none",), "episodes": 2,
            "episode_seconds": 0.5}
    noisy, exact = Protocol(**cell), Protocol(**cell, env_kwargs=dict(quiet))
    # The noise reaches a controller that reads the sensors, and not the physics.
    for name, same in (("passive", True), ("hybrid", False)):
        a = rollout(make_controller(name), noisy)["metrics"]["seat_a_w"]
        b = rollout(make_controller(name), exact)["metrics"]["seat_a_w"]
        assert (a == b).all() == same


def test_results_state_the_measurement_and_the_estimator(tmp_path):
    args = ["--out", str(tmp_path), "--no-plots", *SHORT]
    assert main(["--controllers", "lqr-preview-ica", *args]) == 0
    text = (tmp_path / "results.md").read_text()
    assert "sensor noise x1, measured speed with a per-drive bias within +-2 % and 0.5 %" in text
    assert "| lqr-preview-ica | estimated (paper_ica) |" in text
    assert main(["--controllers", "passive", "--noise-free", *args]) == 0
    assert "sensor noise x0, measured speed with a per-drive bias within +-0 % and 0 %" in (
        tmp_path / "results.md").read_text()


def test_the_shipped_estimated_agent_loads_with_its_estimator(tmp_path):
    import json
    import shutil

    from agents.evaluate import SHIPPED_DIR, resolve_controllers
    from agents.training import load_agent

    agent = resolve_controllers(["ppo-estimated-s0"])["ppo-estimated-s0"]
    assert (agent.observation, agent.estimator) == ("estimated", "wheel_eom_delay")
    assert agent.family == "ppo-estimated" and agent.features
    assert agent.normalisation is not None
    copy = tmp_path / "agent"
    shutil.copytree(SHIPPED_DIR / "paper" / "ppo-estimated-s0", copy)
    cfg = json.loads((copy / "config.json").read_text())
    cfg["observation"] = "ica"
    del cfg["estimator"]
    (copy / "config.json").write_text(json.dumps(cfg))
    with pytest.raises(ValueError, match="observation 'ica' without an estimator"):
        load_agent(copy)


def test_learned_families_group_by_recipe_and_mode():
    from agents.report import learned_families

    got = learned_families(["passive", "lqr-preview", "ppo-blind", "ppo-oracle",
                            "ppo_linear-blind", "ppo_linear-estimated", "sac-blind",
                            "semi-skyhook", "added-damping"])
    assert got == {"ppo": {"blind": "ppo-blind", "oracle": "ppo-oracle"},
                   "ppo_linear": {"blind": "ppo_linear-blind",
                                  "estimated": "ppo_linear-estimated"},
                   "sac": {"blind": "sac-blind"}}
    # A recipe without blind agents takes the references of the recipe it varies.
    got = learned_families(["ppo_linear-blind", "ppo_linear-oracle", "ppo-blind",
                            "ppo_linear_hp-estimated", "td3_x-estimated"])
    assert got["ppo_linear_hp"] == {"estimated": "ppo_linear_hp-estimated",
                                    "blind": "ppo_linear-blind", "oracle": "ppo_linear-oracle"}
    assert got["td3_x"] == {"estimated": "td3_x-estimated"}


def test_the_warm_up_is_a_passive_drive_before_the_burn_in():
    """A 1 s warm-up then 0.5 s of burn-in is, for the passive car, the same drive as 1.5 s
    of burn-in from rest (the same road, the event at the same place); a controller that acts
    drives the first second differently."""
    cell = {"classes": ("C",), "speeds": (20.0,), "events": ("bump",), "episodes": 2,
            "episode_seconds": 0.5}
    warm = Protocol(**cell, warmup_seconds=1.0, burn_in_seconds=0.5)
    rest = Protocol(**cell, warmup_seconds=0.0, burn_in_seconds=1.5)
    for name, same in (("passive", True), ("hybrid", False)):
        a = rollout(make_controller(name), warm)["metrics"]
        b = rollout(make_controller(name), rest)["metrics"]
        assert (a["seat_a_w"] == b["seat_a_w"]).all() == same
        assert (a["travel_max"] == b["travel_max"]).all() == same


def test_the_command_starts_from_rest_or_after_the_registered_warm_up(tmp_path, capsys):
    from agents.evaluate import EVALUATION_BURN_IN_SECONDS, build_parser
    from road_env.config import REGISTERED_KWARGS

    defaults = build_parser().parse_args([])
    assert (defaults.burn_in_seconds, defaults.warmup_seconds) == (EVALUATION_BURN_IN_SECONDS,
                                                                    0.0)
    args = ["--out", str(tmp_path), "--no-plots", "--controllers", "passive", *SHORT]
    assert main(args) == 0
    assert "scored after 2 s under the controller;" in (tmp_path / "results.md").read_text()
    warm = REGISTERED_KWARGS["warmup_seconds"]
    assert main([*args, "--warmup-seconds", f"{warm:g}"]) == 0
    assert f"scored after a {warm:g} s passive warm-up drive and 2 s under the controller" in (
        tmp_path / "results.md").read_text()
    for flag in ("--warmup-seconds", "--burn-in-seconds"):
        with pytest.raises(SystemExit):
            main([*args, flag, "-1"])
        assert f"{flag} must be >= 0, got -1.0" in capsys.readouterr().err
    with pytest.raises(ValueError, match="Protocol.warmup_seconds, not env_kwargs"):
        rollout(make_controller("passive"),
                Protocol(episodes=1, episode_seconds=0.1, env_kwargs={"warmup_seconds": 1.0}))


def test_default_controllers_of_a_recipe_are_the_classical_ones_and_its_agents():
    from agents.benchmark import benchmark_recipe
    from agents.evaluate import DEFAULT_CONTROLLERS, default_controllers

    names = default_controllers("active", "passenger_car_25ms",
                                benchmark_recipe("passenger_car_25ms"))
    agents = names[len(DEFAULT_CONTROLLERS):]
    assert names[:len(DEFAULT_CONTROLLERS)] == list(DEFAULT_CONTROLLERS)
    assert sorted({a.rpartition("-s")[0] for a in agents}) == [
        "ppo_linear_comfort-blind", "ppo_linear_comfort_no_flags-estimated",
        "ppo_linear_comfort_no_flags-oracle", "ppo_linear_comfort_no_flags-oracle_rear"]
    assert len(agents) == 20
    with pytest.raises(ValueError, match="recipe 'ppo_nosuch' has no agents shipped"):
        default_controllers("active", "paper", "ppo_nosuch")


@pytest.mark.parametrize("args, message", [
    (["--benchmark-only", "--actuation", "semi_active"], "got --actuation 'semi_active'"),
    (["--benchmark-only", "--vehicle", "typical_passenger_car"],
     "vehicle 'typical_passenger_car' has no benchmark recipe"),
    (["--benchmark-only", "--benchmark", "ppo_nosuch"],
     "--benchmark 'ppo_nosuch': recipe 'ppo_nosuch' has no agents shipped"),
])
def test_benchmark_only_refuses_what_it_cannot_evaluate(tmp_path, capsys, args, message):
    with pytest.raises(SystemExit) as exc:
        main(["--out", str(tmp_path), *args])
    assert exc.value.code == 2
    assert message in capsys.readouterr().err


def test_benchmark_only_evaluates_the_benchmarks_agents_and_reports_them_first(
        tmp_path, monkeypatch):
    """The command's path with the rollouts stubbed: the controllers it evaluates and the
    report's recipe."""
    import agents.evaluate as ev
    from agents.evaluate import DEFAULT_CONTROLLERS

    seen = {}
    monkeypatch.setattr(ev, "evaluate", lambda controllers, protocol: seen.update(
        controllers=list(controllers)) or {})
    monkeypatch.setattr(ev, "write_results", lambda results, protocol, out, **kw: seen.update(
        kw) or "")
    assert main(["--out", str(tmp_path), "--vehicle", "passenger_car_25ms",
                 "--benchmark-only"]) == 0
    agents = seen["controllers"][len(DEFAULT_CONTROLLERS):]
    assert seen["controllers"][:len(DEFAULT_CONTROLLERS)] == list(DEFAULT_CONTROLLERS)
    assert {a.rpartition("-s")[0] for a in agents} == {
        "ppo_linear_comfort-blind", "ppo_linear_comfort_no_flags-estimated",
        "ppo_linear_comfort_no_flags-oracle", "ppo_linear_comfort_no_flags-oracle_rear"}
    assert seen["benchmark"] == "ppo_linear_comfort_no_flags"
