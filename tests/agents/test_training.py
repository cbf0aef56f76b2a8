"""train.py through its own entry point: each algorithm, resume, kill, seeds, bad input."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import train
from agents.training import (
    EVALUATION_SEED_RANGE,
    TRAIN_SEED_RANGE,
    VALIDATION_SEED_RANGE,
    evaluation_seeds,
    train_seeds,
    validation_seeds,
)

ROOT = Path(train.__file__).resolve().parent
FAST = ["--episode-seconds", "1", "--eval-freq", "150", "--eval-episodes", "1",
        "--final-eval-episodes", "0", "--no-progress", "--net-arch", "16,16", "--n-envs", "2"]
ALGO_KW = {"sac": '{"learning_starts": 50, "batch_size": 32, "buffer_size": 2000}',
           "td3": '{"learning_starts": 50, "batch_size": 32, "buffer_size": 2000}',
           "ppo": '{"n_steps": 50, "batch_size": 50, "n_epochs": 1}'}


def test_seed_ranges_are_disjoint():
    ranges = [TRAIN_SEED_RANGE, VALIDATION_SEED_RANGE, EVALUATION_SEED_RANGE]
    for (_, a1), (b0, _) in zip(ranges, ranges[1:], strict=False):
        assert a1 <= b0
    for s in (0, 1, 123, 2**20):
        tr = set(train_seeds(s, 8))
        va = set(validation_seeds(s, 200))
        ev = set(evaluation_seeds(s, 500))
        assert all(TRAIN_SEED_RANGE[0] <= x < TRAIN_SEED_RANGE[1] for x in tr)
        assert all(VALIDATION_SEED_RANGE[0] <= x < VALIDATION_SEED_RANGE[1] for x in va)
        assert all(EVALUATION_SEED_RANGE[0] <= x < EVALUATION_SEED_RANGE[1] for x in ev)
        assert not (tr & va or tr & ev or va & ev)
    with pytest.raises(ValueError, match="seed must be in"):
        train_seeds(2**30, 1)


@pytest.mark.parametrize("algo", ["sac", "td3", "ppo"])
def test_each_algo_trains_through_main(tmp_path, algo):
    out = tmp_path / algo
    argv = ["--algo", algo, "--timesteps", "300", "--out", str(out), "--checkpoint-freq", "200",
            "--algo-kwargs", ALGO_KW[algo], *FAST]
    assert train.main(argv) == 0
    for f in ("model.zip", "final_model.zip", "config.json", "versions.json", "run.json"):
        assert (out / f).exists(), f
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["algo"] == algo and cfg["command"].startswith("python train.py")
    assert json.loads((out / "run.json").read_text())["num_timesteps"] >= 300
    assert (out / "eval" / "evaluations.npz").exists()
    assert list((out / "tb").iterdir())
    assert train.latest_checkpoint(out) is not None


def _params(path):
    from stable_baselines3 import SAC

    model = SAC.load(path, device="cpu")
    return np.concatenate([p.detach().numpy().ravel() for p in model.policy.parameters()])


def test_same_seed_same_results(tmp_path):
    runs = []
    for i in range(2):
        out = tmp_path / f"r{i}"
        train.main(["--algo", "sac", "--timesteps", "200", "--out", str(out), "--seed", "7",
                    "--algo-kwargs", ALGO_KW["sac"], *FAST])
        runs.append(_params(out / "final_model.zip"))
    np.testing.assert_array_equal(runs[0], runs[1])


def test_resume_continues_step_count_and_buffer(tmp_path):
    out = tmp_path / "run"
    base = ["--algo", "sac", "--timesteps", "200", "--out", str(out), "--checkpoint-freq",
            "100", "--algo-kwargs", ALGO_KW["sac"], *FAST]
    train.main(base)
    steps, ckpt = train.latest_checkpoint(out)
    assert steps == 200
    assert train.main(["--resume", str(out), "--timesteps", "350", "--no-progress"]) == 0
    from stable_baselines3 import SAC

    model = SAC.load(out / "final_model.zip", device="cpu")
    assert model.num_timesteps == 350
    log = json.loads((out / "resume_log.json").read_text())
    assert log[-1]["resumed_from"] == 200
    assert train.latest_checkpoint(out)[0] == 350


def test_kill_and_resume(tmp_path):
    out = tmp_path / "killed"
    cmd = [sys.executable, str(ROOT / "train.py"), "--algo", "sac", "--timesteps", "2000",
           "--out", str(out), "--checkpoint-freq", "100", "--algo-kwargs", ALGO_KW["sac"],
           *FAST]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.time() + 60
        while time.time() < deadline and train.latest_checkpoint(out) is None:
            time.sleep(0.2)
            assert proc.poll() is None, proc.stderr.read().decode()
        assert train.latest_checkpoint(out) is not None, "no checkpoint within 60 s"
    finally:
        proc.kill()
        proc.wait()
        proc.stderr.close()
    killed_at = train.latest_checkpoint(out)[0]
    assert killed_at < 2000
    assert train.main(["--resume", str(out), "--timesteps", str(killed_at + 150),
                       "--no-progress"]) == 0
    log = json.loads((out / "resume_log.json").read_text())
    assert log[-1]["resumed_from"] == killed_at
    assert json.loads((out / "run.json").read_text())["num_timesteps"] == killed_at + 150


@pytest.mark.parametrize("args, message", [
    (["--algo", "dqn"], "--algo 'dqn' is unknown; allowed: ['sac', 'td3', 'ppo']"),
    (["--observation", "xray"], "--observation 'xray' is unknown"),
    (["--road-classes", "A,Q"], "road class 'Q'"),
    (["--speeds", "5:90"], "speed 90.0 m/s is out of range"),
    (["--speeds", "fast"], "speeds must be"),
    (["--timesteps", "0"], "--timesteps must be >= 1"),
    (["--n-envs", "0"], "--n-envs must be >= 1"),
])
def test_bad_cli_input(tmp_path, capsys, args, message):
    with pytest.raises(SystemExit) as exc:
        train.main(["--out", str(tmp_path / "x"), *args])
    assert exc.value.code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_resume_without_checkpoint(tmp_path, capsys):
    with pytest.raises(SystemExit):
        train.main(["--resume", str(tmp_path)])
    assert "no config.json" in capsys.readouterr().err
    (tmp_path / "config.json").write_text("{}")
    with pytest.raises(SystemExit):
        train.main(["--resume", str(tmp_path)])
    assert "no checkpoint" in capsys.readouterr().err


def test_final_evaluation_and_overwrite(tmp_path, capsys):
    out = tmp_path / "fe"
    argv = ["--algo", "sac", "--timesteps", "150", "--out", str(out), "--algo-kwargs",
            ALGO_KW["sac"], *FAST]
    argv[argv.index("--final-eval-episodes") + 1] = "1"
    assert train.main([*argv, "--no-compare"]) == 0
    # 150 steps and other settings than hyperparams/sac.yml's: a customised recipe
    assert "this run (sac_custom-blind-s0)" in capsys.readouterr().out
    assert (out / "eval" / "results.csv").exists()
    with pytest.raises(SystemExit):
        train.main(argv)
    assert "already holds a run" in capsys.readouterr().err
    argv[argv.index("--final-eval-episodes") + 1] = "0"
    assert train.main([*argv, "--overwrite"]) == 0


@pytest.mark.parametrize(("observation", "estimator"), [
    ("blind", None), ("oracle", None), ("estimated", "wheel_eom_delay"), ("ica", "paper_ica")])
def test_the_run_config_names_the_estimator_that_runs(observation, estimator):
    cfg = train.config_from_options({"observation": observation})
    assert (cfg["observation"], cfg["estimator"]) == (observation, estimator)


def test_a_checkout_relative_recipe_trains_from_anywhere_and_names_the_family(
        tmp_path, monkeypatch):
    """hyperparams/ppo_linear.yml from another working directory: its linear actor trains,
    and the agent's family names the recipe, customised here (other settings and budget);
    the shipped agents, trained by the recipe as it is, carry its name alone."""
    from agents.training import TrainedAgent

    monkeypatch.chdir(tmp_path)
    out = tmp_path / "linear"
    fast = [a for a in FAST if a not in ("--net-arch", "16,16")]
    assert train.main(["--hyperparams", "hyperparams/ppo_linear.yml", "--timesteps", "100",
                       "--out", str(out), "--algo-kwargs", ALGO_KW["ppo"], *fast]) == 0
    agent = TrainedAgent(out)
    assert agent.family == "ppo_linear_custom-blind"
    assert len(agent.model.policy.mlp_extractor.policy_net) == 0  # a linear actor
    shipped = Path(train.__file__).resolve().parent / "agents" / "shipped" / "paper"
    assert TrainedAgent(shipped / "ppo-blind-s0").family == "ppo-blind"
    assert TrainedAgent(shipped / "ppo_linear-blind-s0").family == "ppo_linear-blind"


@pytest.mark.parametrize("name", ["ppo-blind-s0", "ppo_linear-estimated-s1", "ppo-oracle-s2"])
def test_an_agents_deterministic_action_is_sb3_predicts(name):
    """TrainedAgent computes the deterministic action as the clipped actor mean without
    building the distribution: the same actions as SB3's predict on the same inputs, for
    one observation and for a batch (the feature filter and normalisation applied alike)."""
    from agents.features import MountVelocity
    from agents.training import TrainedAgent

    agent = TrainedAgent(Path(train.__file__).resolve().parent / "agents" / "shipped" / "paper"
                         / name)
    assert agent._mean_action
    rng = np.random.default_rng(0)
    for shape in ((agent.obs_dim,), (5, agent.obs_dim)):
        obs = rng.normal(0.0, 2.0, shape).astype(np.float32)
        agent.reset()
        ours, _ = agent.predict(obs)
        batch = obs.reshape(-1, agent.obs_dim)
        if agent.features:
            batch = MountVelocity(batch.shape[0], agent.control_dt).advance(batch)
        inputs = batch[0] if obs.ndim == 1 else batch
        if agent.normalisation is not None:
            inputs = agent.normalisation.normalize_obs(inputs.astype(np.float32))
        theirs, _ = agent.model.predict(inputs, deterministic=True)
        assert ours.shape == theirs.shape
        np.testing.assert_array_equal(ours, theirs)
