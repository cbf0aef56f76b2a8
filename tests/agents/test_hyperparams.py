"""Training recipes in rl-zoo3's format: the shipped files, bad input, rl-zoo3 itself."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

import train
from agents.hyperparams import ENV_ID, load_recipe, parse_recipe

ROOT = Path(train.__file__).resolve().parent


@pytest.mark.parametrize("algo, name", [("ppo", "ppo"), ("ppo", "ppo_linear"),
                                       ("ppo", "ppo_linear_10m"), ("ppo", "ppo_linear_comfort"),
                                       ("ppo", "ppo_linear_comfort_halflr"),
                                       ("ppo", "ppo_linear_comfort_halflr_10m"),
                                       ("ppo", "ppo_linear_comfort_hp"),
                                       ("ppo", "ppo_linear_comfort_from_rest"),
                                       ("ppo", "ppo_linear_comfort_no_flags"),
                                       ("ppo", "ppo_linear_comfort_halflr_no_flags"),
                                       ("sac", "sac"), ("td3", "td3")])
def test_shipped_recipes_parse_and_build_their_model(algo, name):
    recipe = load_recipe(ROOT / "hyperparams" / f"{name}.yml", algo)
    assert recipe.n_envs >= 1 and recipe.n_timesteps >= 1
    assert recipe.wrapper_kwargs("agents.training.RandomRoadWrapper")["classes"]
    from agents.vec_env import HalfCarVecEnv

    venv = HalfCarVecEnv(recipe.n_envs, observation="blind", episode_seconds=0.1)
    kwargs = recipe.model_kwargs()
    if algo != "ppo":
        kwargs["buffer_size"] = 100
    model = train.builder_of(recipe)(recipe.policy, venv, device="cpu", **kwargs)
    assert model.gamma == recipe.algo_kwargs["gamma"]
    venv.close()


def _entry(name: str) -> dict:
    import yaml

    return yaml.safe_load((ROOT / "hyperparams" / f"{name}.yml").read_text())[ENV_ID]


def test_the_half_learning_rate_recipe_is_the_comfort_recipe_at_half_its_rate():
    comfort, half = _entry("ppo_linear_comfort"), _entry("ppo_linear_comfort_halflr")
    assert half.pop("learning_rate") == comfort.pop("learning_rate") / 2
    assert half == comfort


def test_the_10m_half_learning_rate_recipe_differs_only_in_its_budget():
    half, longer = _entry("ppo_linear_comfort_halflr"), _entry("ppo_linear_comfort_halflr_10m")
    assert (half.pop("n_timesteps"), longer.pop("n_timesteps")) == (5e6, 1e7)
    assert longer == half


def test_the_from_rest_recipe_is_the_comfort_recipe_without_the_warm_up():
    recipe, rest = _entry("ppo_linear_comfort"), _entry("ppo_linear_comfort_from_rest")
    assert rest["env_kwargs"].pop("warmup_seconds") == 0.0
    assert rest == recipe


@pytest.mark.parametrize("base", ["ppo_linear_comfort", "ppo_linear_comfort_halflr"])
def test_a_no_flags_recipe_is_its_base_recipe_with_the_flags_wrapper(base):
    from agents.hyperparams import DROP_FLAGS_WRAPPER

    recipe, no_flags = _entry(base), _entry(f"{base}_no_flags")
    no_flags["env_wrapper"].remove(DROP_FLAGS_WRAPPER)
    assert no_flags == recipe


@pytest.mark.parametrize("entry, message", [
    ({"n_stepz": 5}, "ppo.yml[road_env/HalfCar-v0]: n_stepz: unknown key for ppo; allowed:"),
    ({"n_steps": "many"}, "n_steps must be int, got 'many'"),
    ({"gamma": 1.5}, "gamma = 1.5 is out of range; allowed: (0.0, 1.0]"),
    ({"learning_rate": -1e-3}, "learning_rate = -0.001 is out of range"),
    ({"learning_rate": "fast"}, "a number or 'lin_<number>'"),
    ({"n_envs": 0}, "n_envs must be an int >= 1, got 0"),
    ({"n_timesteps": 2.5}, "n_timesteps must be a whole number >= 1"),
    ({"policy": "CnnPolicy"}, "allowed: ['MlpPolicy']"),
    ({"normalize": "{'norm_obz': True}"}, "normalize: unknown key 'norm_obz'"),
    ({"policy_kwargs": "dict(net_arch=[64, -1])"}, "net_arch must hold ints >= 1"),
    ({"policy_kwargs": "dict(depth=3)"}, "policy_kwargs: unknown key 'depth'"),
    ({"policy_kwargs": "dict(activation_fn=nn.Softmax)"}, "nn.Softmax is not allowed"),
    ({"policy_kwargs": "__import__('os')"}, "only literals, dict(...) and nn.<Activation>"),
    ({"env_wrapper": ["gymnasium.wrappers.ClipAction"]}, "is not allowed; allowed:"),
    ({"use_sde": "yes"}, "use_sde must be bool, got 'yes'"),
    ({"env_kwargs": {"speed": 20.0}}, "env_kwargs: unknown key 'speed'; allowed: "
                                      "['estimator', 'termination_penalty', 'w_actuator',"),
    ({"env_kwargs": {"w_travel": "low"}}, "env_kwargs.w_travel must be float, got 'low'"),
    ({"env_kwargs": {"w_travel": -0.2}}, "env_kwargs.w_travel = -0.2 is out of range; "
                                         "allowed: a finite number >= 0"),
    ({"env_kwargs": {"warmup_seconds": -10.0}}, "env_kwargs.warmup_seconds = -10.0 is out "
                                                "of range; allowed: a finite number >= 0"),
    ({"env_kwargs": "dict(w_travel=float('nan'))"}, "only literals"),
    ({"env_kwargs": [0.2]}, "env_kwargs must be a dict, got [0.2]"),
    ({"env_kwargs": {"estimator": "kalman"}}, "env_kwargs.estimator = 'kalman' is not a "
                                              "registered estimator; allowed: ['paper_ica', "),
    ({"env_kwargs": {"estimator": 3}}, "env_kwargs.estimator must be str, got 3"),
])
def test_bad_recipe_entries_are_named(entry, message):
    with pytest.raises(ValueError) as exc:
        parse_recipe("ppo", entry, source=f"ppo.yml[{ENV_ID}]")
    assert message in str(exc.value)


def test_sac_specific_values():
    assert parse_recipe("sac", {"train_freq": [1, "episode"]}).algo_kwargs["train_freq"] == (
        1, "episode")
    for bad in ({"train_freq": 0}, {"gradient_steps": 0}, {"tau": 0.0}, {"ent_coef": "x"}):
        with pytest.raises(ValueError):
            parse_recipe("sac", bad)
    assert parse_recipe("ppo", {"learning_rate": "lin_3e-4"}).model_kwargs()[
        "learning_rate"](0.5) == pytest.approx(1.5e-4)


def test_train_rejects_a_bad_recipe_before_any_run(tmp_path, capsys):
    bad = tmp_path / "bad.yml"
    bad.write_text(f"{ENV_ID}:\n  n_steps: 64\n  gamma: 2.0\n")
    with pytest.raises(SystemExit) as exc:
        train.main(["--hyperparams", str(bad), "--out", str(tmp_path / "run")])
    assert exc.value.code == 2
    assert "bad.yml[road_env/HalfCar-v0]: gamma = 2.0 is out of range" in capsys.readouterr().err
    assert not (tmp_path / "run").exists()
    with pytest.raises(SystemExit):
        train.main(["--algo-kwargs", '{"clip_range": "wide"}', "--out", str(tmp_path / "r")])
    assert "clip_range must be float, got 'wide'" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        train.main(["--algo-kwargs", '{"env_kwargs": {"warmup_seconds": 0.005}}',
                    "--out", str(tmp_path / "r")])
    assert ("env_kwargs: warmup_seconds must be a whole multiple of control_dt, got "
            "warmup_seconds=0.005" in capsys.readouterr().err)
    assert not (tmp_path / "r").exists()
    with pytest.raises(SystemExit):  # a command-line setting is not blamed on the recipe
        train.main(["--episode-seconds", "10.005", "--out", str(tmp_path / "r")])
    err = capsys.readouterr().err
    assert "error: episode_seconds must be a whole multiple of control_dt" in err
    assert not (tmp_path / "r").exists()
    (tmp_path / "other.yml").write_text("CartPole-v1:\n  n_envs: 1\n")
    with pytest.raises(SystemExit):
        train.main(["--hyperparams", str(tmp_path / "other.yml"), "--out", str(tmp_path / "r")])
    assert "has no entry 'road_env/HalfCar-v0'" in capsys.readouterr().err


@pytest.mark.slow
@pytest.mark.parametrize(("name", "observation", "policy_inputs"), [
    ("ppo", "blind", 12 + 2), ("ppo_linear_comfort_no_flags", "estimated", 33 - 10 + 2)])
def test_rl_zoo3_trains_from_the_shipped_recipe(tmp_path, name, observation, policy_inputs):
    """rl-zoo3 reads a shipped recipe as it is (its wrappers included: the policy's input is
    the observation without the validity flags where the recipe drops them, plus the two
    mount-velocity features)."""
    from stable_baselines3 import PPO

    cmd = [sys.executable, "-m", "rl_zoo3.train", "--algo", "ppo", "--env", ENV_ID,
           "--gym-packages", "road_env", "--conf-file",
           str(ROOT / "hyperparams" / f"{name}.yml"), "-n", "1024", "--eval-freq", "-1",
           "--log-folder", str(tmp_path), "--env-kwargs", f"observation:'{observation}'",
           "--hyperparams", "n_envs:2", "n_steps:256", "batch_size:256"]
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    runs = list((tmp_path / "ppo").glob("road_env-HalfCar-v0_*"))
    assert runs and (runs[0] / "road_env-HalfCar-v0.zip").exists()
    assert (runs[0] / "road_env-HalfCar-v0" / "vecnormalize.pkl").exists()
    model = PPO.load(runs[0] / "road_env-HalfCar-v0.zip", device="cpu")
    assert model.observation_space.shape == (policy_inputs,)


def test_a_recipes_reward_weights_set_the_training_and_validation_envs_only():
    """``env_kwargs: {w_travel: 0.2}`` reaches both envs train.py builds; the run's final
    evaluation and agents.evaluate keep the environment's own reward (the run config's
    env_kwargs do not carry it)."""
    entry = {**load_recipe(ROOT / "hyperparams" / "ppo_linear.yml", "ppo").as_record()}
    cfg = train.config_from_options({"hyperparams": "hyperparams/ppo_linear.yml",
                                     "n_envs": 2,
                                     "algo_kwargs": '{"env_kwargs": {"w_travel": 0.2}}'})
    assert entry["env_kwargs"] == {}
    recipe = train.recipe_of(cfg)
    assert recipe.env_kwargs == {"w_travel": 0.2}
    assert "w_travel" not in cfg["env_kwargs"]
    venv, eval_env = train._build_envs({**cfg, "eval_episodes": 1}, recipe, seed_offset=0)
    try:
        assert venv.unwrapped.venv.config.w_travel == 0.2
        assert eval_env.unwrapped.venv.config.w_travel == 0.2
        assert venv.unwrapped.venv.config.w_comfort == 1.0
    finally:
        venv.close()
        eval_env.close()


@pytest.mark.parametrize("name, warmup", [("ppo_linear_comfort_from_rest", 0.0),
                                          ("ppo_linear_comfort", 10.0)])
def test_a_recipes_warm_up_sets_the_training_and_validation_envs_only(name, warmup):
    """``env_kwargs: {warmup_seconds: 0}`` starts every drive of both envs train.py builds
    from rest (a recipe without it keeps the registered warm-up); the run's configuration
    (which its evaluation reads) does not carry it."""
    cfg = train.config_from_options({"hyperparams": f"hyperparams/{name}.yml", "n_envs": 2,
                                     "observation": "estimated"})
    recipe = train.recipe_of(cfg)
    assert recipe.env_kwargs.get("warmup_seconds", 10.0) == warmup
    assert "warmup_seconds" not in cfg["env_kwargs"]
    venv, eval_env = train._build_envs({**cfg, "eval_episodes": 1}, recipe, seed_offset=0)
    try:
        for env in (venv, eval_env):
            assert env.unwrapped.venv.config.warmup_seconds == warmup
    finally:
        venv.close()
        eval_env.close()


def test_a_recipes_estimator_is_the_runs_in_training_and_in_evaluation():
    """``env_kwargs: {estimator: ...}`` sets the estimator of the training envs and of the
    run's configuration (which the trained agent and its evaluation read); a mode without an
    estimated preview refuses it, naming it."""
    kwargs = '{"env_kwargs": {"estimator": "wheel_eom_delay_hp"}}'
    cfg = train.config_from_options({"hyperparams": "hyperparams/ppo_linear.yml", "n_envs": 2,
                                     "observation": "estimated", "algo_kwargs": kwargs})
    assert cfg["estimator"] == "wheel_eom_delay_hp"
    venv, eval_env = train._build_envs({**cfg, "eval_episodes": 1}, train.recipe_of(cfg),
                                       seed_offset=0)
    try:
        for env in (venv, eval_env):
            assert env.unwrapped.venv.config.estimator == "wheel_eom_delay_hp"
            assert env.unwrapped.venv.core.estimator.options["preview_hp"] == 0.1
    finally:
        venv.close()
        eval_env.close()
    with pytest.raises(ValueError, match="env_kwargs.estimator = 'wheel_eom_delay_hp' runs only "
                                         "with --observation estimated, got --observation "
                                         "'blind'"):
        train.config_from_options({"hyperparams": "hyperparams/ppo_linear.yml", "n_envs": 2,
                                   "observation": "blind", "algo_kwargs": kwargs})
