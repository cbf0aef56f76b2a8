"""agents.sweep: sweeps of train.py on local Ray and a simulated two-node cluster, worker and
driver kills, the evaluation of a sweep, RLlib's env creator, and bad input.

The tests that start Ray are marked slow (``pytest -m slow``); the bad-input tests start no
Ray and run in ``make test``.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from agents import sweep
from agents.sweep import SweepError

ROOT = Path(sweep.__file__).resolve().parent.parent
TINY = {
    "name": "tiny", "timesteps": 300, "grid": {"algo": ["sac", "td3"], "seed": [0, 1]},
    "train": {"episode_seconds": 1.0, "eval_freq": 100, "eval_episodes": 1,
              "checkpoint_freq": 100, "final_eval_episodes": 0, "net_arch": [16, 16],
              "n_envs": 2,
              "algo_kwargs": {"learning_starts": 50, "batch_size": 32, "buffer_size": 2000}},
    "resources_per_trial": {"cpu": 1}, "max_concurrent_trials": 2, "max_failures": 2}


def _write(tmp_path: Path, **changes) -> Path:
    spec = {**TINY, **changes}
    if "algo" not in spec["grid"]:  # TINY's algo_kwargs are the off-policy algorithms'
        spec["train"] = {**spec["train"], "algo": "sac"}
    path = tmp_path / "sweep.yaml"
    path.write_text(yaml.safe_dump(spec))
    return path


def _starts(run_dir: Path) -> list[dict]:
    return json.loads((run_dir / "trial.json").read_text())


@pytest.fixture
def local_ray():
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False)
    yield ray
    ray.shutdown()


pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning",
                                        "ignore::ResourceWarning",
                                        "ignore::pytest.PytestUnraisableExceptionWarning")


# ---------------------------------------------------------------------- sweeps on Ray
@pytest.mark.slow
def test_grid_sweep_writes_runs_that_evaluate_reads(tmp_path, local_ray, monkeypatch):
    from agents import evaluate

    config = _write(tmp_path)
    monkeypatch.chdir(tmp_path)  # a relative --storage, resolved before Ray starts
    results = sweep.run_sweep(config.name, "storage")
    storage = tmp_path / "storage"
    assert sweep.summary(results)[1] == 0
    runs = sweep.finished_runs(storage)
    assert len(runs) == 4
    names = {(json.loads((r / "config.json").read_text())["algo"],
              json.loads((r / "config.json").read_text())["seed"]) for r in runs}
    assert names == {("sac", 0), ("sac", 1), ("td3", 0), ("td3", 1)}
    for r in runs:
        for f in ("config.json", "versions.json", "model.zip", "run.json"):
            assert (r / f).exists(), (r, f)
        assert json.loads((r / "run.json").read_text())["num_timesteps"] == 300
        assert len(_starts(r)) == 1
    out = tmp_path / "eval"
    assert evaluate.main(["--controllers", str(storage), "--episodes", "1", "--classes", "C",
                          "--speeds", "20", "--events", "none", "--out", str(out),
                          "--no-plots"]) == 0
    table = (out / "results.md").read_text()
    # 300-step trials of the recipes: customised recipes, families of their own
    assert all(f"| {algo}_custom-blind-s{seed} |" in table for algo, seed in names)


@pytest.mark.slow
def test_optuna_search_samples_the_space(tmp_path, local_ray):
    space = {"algo_kwargs.learning_rate": {"loguniform": [1.0e-4, 1.0e-2]},
             "algo_kwargs.batch_size": {"choice": [16, 32]}}
    config = _write(tmp_path, grid={"algo": ["sac"]}, timesteps=200,
                    search={"num_samples": 2, "space": space})
    sweep.run_sweep(config, tmp_path / "storage")
    runs = sweep.finished_runs(tmp_path / "storage")
    assert len(runs) == 2
    kwargs = [json.loads((r / "config.json").read_text())["hyperparams"] for r in runs]
    assert all(1e-4 <= k["learning_rate"] <= 1e-2 and k["batch_size"] in (16, 32)
               and k["learning_starts"] == 50 for k in kwargs)
    assert kwargs[0]["learning_rate"] != kwargs[1]["learning_rate"]
    # The sampler is seeded (search.seed, 0 by default): the same config draws the same trials.
    sweep.run_sweep(config, tmp_path / "again")
    again = [json.loads((r / "config.json").read_text())["hyperparams"]
             for r in sweep.finished_runs(tmp_path / "again")]
    assert (sorted(k["learning_rate"] for k in again)
            == sorted(k["learning_rate"] for k in kwargs))


@pytest.mark.slow
def test_killed_worker_resumes_from_its_checkpoint(tmp_path, local_ray):
    config = _write(tmp_path, timesteps=1500, grid={"seed": [0]})
    storage = tmp_path / "storage"
    killed = {}

    def kill_when_checkpointed():
        import train

        deadline = time.time() + 120
        while time.time() < deadline:
            for run in (storage / "runs").glob("*"):
                ckpt = train.latest_checkpoint(run)
                if (run / "trial.json").exists() and ckpt and ckpt[0] >= 300:
                    killed["pid"] = _starts(run)[0]["pid"]
                    os.kill(killed["pid"], signal.SIGKILL)
                    return
            time.sleep(0.1)

    killer = threading.Thread(target=kill_when_checkpointed)
    killer.start()
    results = sweep.run_sweep(config, storage)
    killer.join()
    assert "pid" in killed, "the trial never checkpointed"
    (run,) = sweep.finished_runs(storage)
    starts = _starts(run)
    assert len(starts) == 2 and starts[0]["pid"] == killed["pid"] != starts[1]["pid"]
    resumed_from = starts[1]["from_steps"]
    assert 300 <= resumed_from < 1500
    assert json.loads((run / "resume_log.json").read_text())[-1]["resumed_from"] == resumed_from
    assert json.loads((run / "run.json").read_text())["num_timesteps"] == 1500
    steps = results[0].metrics_dataframe["timesteps"].to_numpy()
    assert np.all(np.diff(steps) >= 0) and steps[-1] == 1500, steps  # one continuing count


@pytest.mark.slow
def test_killed_driver_then_resume(tmp_path):
    config = _write(tmp_path, timesteps=800, grid={"seed": [0, 1, 2]}, max_concurrent_trials=1)
    storage = tmp_path / "storage"
    cmd = [sys.executable, "-m", "agents.sweep", str(config), "--storage", str(storage)]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    import train

    try:
        deadline = time.time() + 180
        while time.time() < deadline:
            done = sweep.finished_runs(storage)
            running = [r for r in (storage / "runs").glob("*")
                       if r not in done and train.latest_checkpoint(r)]
            if done and running:
                break
            assert proc.poll() is None, "the sweep ended before it could be killed"
            time.sleep(0.1)
        else:
            pytest.fail("no finished trial within 180 s")
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    finished_before = {r.name: ((r / "run.json").read_text(), (r / "model.zip").stat().st_mtime)
                       for r in sweep.finished_runs(storage)}
    with pytest.raises(SweepError, match="holds another sweep"):
        sweep.run_sweep(config, storage)
    proc = subprocess.run([*cmd, "--resume"], cwd=ROOT, env=env, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    runs = sweep.finished_runs(storage)
    assert len(runs) == 3
    for r in runs:
        starts = _starts(r)
        if r.name in finished_before:  # may be relaunched if Tune had not saved it as done
            assert not any(s["trained"] for s in starts[1:]), f"{r.name} was trained again"
            assert finished_before[r.name] == ((r / "run.json").read_text(),
                                               (r / "model.zip").stat().st_mtime)
            assert not (r / "resume_log.json").exists()
        assert json.loads((r / "run.json").read_text())["num_timesteps"] == 800
    resumed = [_starts(r)[-1]["from_steps"] for r in runs if r.name not in finished_before
               and len(_starts(r)) > 1]
    assert resumed and all(s > 0 for s in resumed), "the killed trial restarted from zero"


@pytest.mark.slow
def test_trials_spread_over_two_nodes(tmp_path):
    from ray.cluster_utils import Cluster

    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 1})
    try:
        cluster.add_node(num_cpus=1)
        cluster.wait_for_nodes()
        too_big = _write(tmp_path, resources_per_trial={"cpu": 2})
        t0 = time.time()
        with pytest.raises(SweepError, match="largest node of the Ray cluster has 1 CPU"):
            sweep.run_sweep(too_big, tmp_path / "big", address=cluster.address)
        assert time.time() - t0 < 30
        config = _write(tmp_path, grid={"seed": [0, 1]})
        sweep.run_sweep(config, tmp_path / "storage", address=cluster.address)
        runs = sweep.finished_runs(tmp_path / "storage")
        assert len(runs) == 2
        assert len({_starts(r)[0]["node_id"] for r in runs}) == 2
    finally:
        cluster.shutdown()


@pytest.mark.slow
def test_rllib_ppo_new_api_stack_two_env_runners(local_ray):
    from ray.rllib.algorithms.ppo import PPOConfig

    from agents.rllib_env import ENV_NAME, register

    register()
    config = (PPOConfig()
              .environment(ENV_NAME, env_config={"observation": "blind", "episode_seconds": 1.0,
                                                 "params": "typical_passenger_car"})
              .env_runners(num_env_runners=2, rollout_fragment_length=100)
              .training(train_batch_size=400, minibatch_size=100, num_epochs=1))
    assert config.enable_rl_module_and_learner and config.enable_env_runner_and_connector_v2
    algo = config.build_algo()
    try:
        for i in (1, 2):
            result = algo.train()
            assert result["training_iteration"] == i
        assert result["env_runners"]["num_env_steps_sampled_lifetime"] >= 800
        assert np.isfinite(result["env_runners"]["episode_return_mean"])
    finally:
        algo.stop()


def test_rllib_env_creator_takes_the_env_keywords():
    from agents.rllib_env import env_creator

    env = env_creator({"observation": "oracle", "episode_seconds": 0.5,
                       "params": "typical_passenger_car"})
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    assert env.unwrapped.config.params.b_s == 200.0
    for _ in range(50):
        *_, terminated, truncated, _ = env.step(env.action_space.sample())
    assert truncated or terminated
    with pytest.raises(ValueError, match="vehicle 'bus' is unknown"):
        env_creator({"params": "bus"})


# ---------------------------------------------------------------------- bad input
@pytest.mark.parametrize("changes, message", [
    ({"budget": 5}, "unknown key(s) ['budget']"),
    ({"grid": {"algorithm": ["sac"]}}, "unknown train.py option 'algorithm'"),
    ({"timesteps": "many"}, "timesteps must be int"),
    ({"grid": {"seed": ["a"]}}, "grid.seed: seed must be int"),
    ({"grid": {"seed": 0}}, "grid.seed must be a list of values"),
    ({"grid": {}}, "grid is empty"),
    ({"grid": {"seed": []}}, "grid.seed is an empty list"),
    ({"grid": {"algo": ["dqn"]}}, "--algo 'dqn' is unknown"),
    ({"grid": {"vehicle": ["bus"]}}, "--vehicle 'bus' is unknown"),
    ({"grid": {"timesteps": [5]}}, "'timesteps' is set by the sweep"),
    ({"resources_per_trial": {"cpus": 1}}, "unknown key(s) ['cpus']"),
    ({"max_concurrent_trials": 0}, "max_concurrent_trials must be >= 1"),
    ({"search": {"algorithm": "hyperopt"}}, "search.algorithm 'hyperopt' is unknown"),
    ({"search": {"space": {"algo_kwargs.learning_rate": {"normal": [0, 1]}}}},
     "space.algo_kwargs.learning_rate must be one of"),
    ({"search": {"seed": 0.5}}, "search.seed must be int"),
])
def test_bad_config_is_named(tmp_path, changes, message):
    t0 = time.time()
    with pytest.raises(SweepError) as exc:
        sweep.load_spec(_write(tmp_path, **changes))
    assert message in str(exc.value)
    assert time.time() - t0 < 30


def test_bad_input_before_ray_starts(tmp_path, capsys):
    ray = pytest.importorskip("ray")
    config = _write(tmp_path)
    t0 = time.time()
    with pytest.raises(SweepError, match=r"resources_per_trial.cpu = 64 but this machine"):
        sweep.run_sweep(_write(tmp_path, resources_per_trial={"cpu": 64}), tmp_path / "a")
    with pytest.raises(SweepError, match="no Ray cluster reachable"):
        sweep.run_sweep(config, tmp_path / "b", address="127.0.0.1:1")
    with pytest.raises(SweepError, match="must be 'auto' or HOST:PORT"):
        sweep.run_sweep(config, tmp_path / "b", address="nowhere")
    with pytest.raises(SweepError, match="holds no sweep to resume"):
        sweep.run_sweep(config, tmp_path / "c", resume=True)
    (tmp_path / "d").mkdir()
    (tmp_path / "d" / sweep.SPEC_FILE).write_text("{}")
    with pytest.raises(SweepError, match="holds another sweep; pass --resume"):
        sweep.run_sweep(config, tmp_path / "d")
    with pytest.raises(SystemExit) as exit_:
        sweep.main([str(tmp_path / "missing.yaml"), "--storage", str(tmp_path / "e")])
    assert exit_.value.code == 2 and "does not exist" in capsys.readouterr().err
    assert time.time() - t0 < 30
    assert not ray.is_initialized()


def test_without_ray_the_command_says_how_to_install_it(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray raises ImportError
    with pytest.raises(SystemExit) as exc:
        sweep.main([str(_write(tmp_path)), "--storage", str(tmp_path / "s")])
    assert exc.value.code == 2
    assert 'pip install -e ".[cluster]"' in capsys.readouterr().err


def test_shipped_sweep_configs_are_valid():
    configs = sorted((ROOT / "sweeps").glob("*.yaml"))
    assert configs
    for path in configs:
        sweep.load_spec(path)


def test_expand_sweeps_lists_finished_runs_only(tmp_path):
    storage = tmp_path / "s"
    for name, steps in (("a", 300), ("b", 100)):
        run = storage / "runs" / name
        run.mkdir(parents=True)
        (run / "config.json").write_text(json.dumps({"timesteps": 300, "vehicle": "paper"}))
        (run / "run.json").write_text(json.dumps({"num_timesteps": steps}))
        (run / "model.zip").write_bytes(b"")
    (storage / sweep.SPEC_FILE).write_text("{}")
    assert sweep.expand_sweeps(["passive", str(storage)]) == ["passive", str(storage / "runs/a")]
    typical = storage / "runs" / "c"  # finished, on the other vehicle
    typical.mkdir()
    (typical / "config.json").write_text(json.dumps({"timesteps": 300,
                                                    "vehicle": "typical_passenger_car"}))
    (typical / "run.json").write_text(json.dumps({"num_timesteps": 300}))
    (typical / "model.zip").write_bytes(b"")
    assert sweep.expand_sweeps([str(storage)]) == [str(storage / "runs/a")]
    assert sweep.expand_sweeps([str(storage)], "typical_passenger_car") == [str(typical)]
    (tmp_path / "empty").mkdir()
    (tmp_path / "empty" / sweep.SPEC_FILE).write_text("{}")
    with pytest.raises(ValueError, match="no finished trial"):
        sweep.expand_sweeps([str(tmp_path / "empty")])


def test_train_config_from_options_and_vehicle():
    import train

    cfg = train.config_from_options({"vehicle": "typical_passenger_car", "seed": 3,
                                     "n_envs": 2})
    assert cfg["vehicle"] == "typical_passenger_car" and cfg["seed"] == 3
    cfg = {**cfg, "eval_episodes": 1}
    venv, eval_env = train._build_envs(cfg, train.recipe_of(cfg), seed_offset=0)
    try:
        assert venv.unwrapped.venv.config.params.b_b1 == 1500.0
        assert eval_env.unwrapped.venv.config.params.b_b1 == 1500.0
    finally:
        venv.close()
        eval_env.close()
    with pytest.raises(ValueError, match=r"unknown train.py options \['speed'\]"):
        train.config_from_options({"speed": 3})
    with pytest.raises(ValueError, match="--vehicle 'bus' is unknown"):
        train.config_from_options({"vehicle": "bus"})
    with pytest.raises(ValueError, match="--actuation 'bogus' is unknown"):
        train.config_from_options({"actuation": "bogus"})


def test_run_directories_are_named_for_the_family_they_load_as():
    import train

    linear = train.config_from_options({"hyperparams": "hyperparams/ppo_linear.yml",
                                        "observation": "estimated", "seed": 2})
    assert sweep.run_name(linear, "ab_00001") == "ppo_linear-estimated-paper-s2-ab_00001"
    mlp = train.config_from_options({"algo": "ppo", "observation": "oracle", "seed": 0})
    assert sweep.run_name(mlp, "ab_00002") == "ppo-oracle-paper-s0-ab_00002"
    short = train.config_from_options({"algo": "sac", "timesteps": 300})
    assert sweep.run_name(short, "ab_00003").startswith("sac_custom-blind-paper-s")
