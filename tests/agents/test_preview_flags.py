"""The policy-side removal of the preview's validity flags: what it keeps, batched = single
envs, a recipe that trains and acts with it, and the recipe checks."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml
from stable_baselines3.common.vec_env import DummyVecEnv

import road_env  # noqa: F401  (registers the id)
import train
from agents.hyperparams import DROP_FLAGS_WRAPPER, ENV_ID, FEATURES_WRAPPER, load_recipe
from agents.preview_flags import DropValidityFlagsWrapper, flag_filter
from agents.vec_env import HalfCarVecEnv, VecDropValidityFlags
from tests.agents.vec_compare import drive_both

ROOT = Path(train.__file__).resolve().parent
KW = {"observation": "estimated", "episode_seconds": 0.3, "warmup_seconds": 0.0,
      "road_class": "D", "preview_steps": 4}


def _names(observation: str = "estimated", preview_steps: int = 4) -> list[str]:
    return [n for n, _, _ in road_env.observation.observation_layout(observation,
                                                                     preview_steps)]


def test_an_estimator_that_is_not_ready_leaves_only_zero_entries():
    """From rest the estimator is not ready: the raw observation's flags are all 0 and so
    are its preview entries; once it is ready they are 1. The wrapped observation is the
    raw one without the flags at every step."""
    raw = gym.make("road_env/HalfCar-v0", **{**KW, "episode_seconds": 30.0})
    wrapped = DropValidityFlagsWrapper(gym.make("road_env/HalfCar-v0",
                                                **{**KW, "episode_seconds": 30.0}))
    o_raw, _ = raw.reset(seed=3)
    o_wr, _ = wrapped.reset(seed=3)
    names = _names()
    flags = [i for i, n in enumerate(names) if n.startswith("rear_preview_valid_")]
    preview = [i for i, n in enumerate(names) if n.startswith("rear_preview_")
               and i not in flags]
    kept = [i for i in range(len(names)) if i not in flags]
    assert len(flags) == 4 and wrapped.observation_space.shape == (len(names) - 4,)
    assert not o_raw[flags].any() and not o_raw[preview].any()
    assert o_wr.dtype == np.float32 and o_wr.shape == wrapped.observation_space.shape
    ready = False
    for t in range(1500):
        np.testing.assert_array_equal(o_wr, o_raw[kept].astype(np.float32), err_msg=f"{t}")
        assert set(np.unique(o_raw[flags])) <= {0.0, 1.0}
        if not o_raw[flags].any():
            assert not o_raw[preview].any()
        ready = ready or bool(o_raw[flags].all())
        a = np.zeros(2, np.float32)
        o_raw, *_ = raw.step(a)
        o_wr, *_ = wrapped.step(a)
    assert ready


def test_the_filter_keeps_every_entry_but_the_flags_and_takes_only_its_layout():
    assert flag_filter("blind").kept.tolist() == list(range(12))
    np.testing.assert_array_equal(flag_filter("ica", 10).kept, flag_filter("estimated", 10).kept)
    names = _names("oracle", 4)
    f = flag_filter("oracle", 4)
    assert [names[i] for i in f.kept] == [n for n in names
                                          if not n.startswith("rear_preview_valid_")]
    with pytest.raises(ValueError, match="of length 33"):
        flag_filter("estimated")(np.zeros((2, 35)))  # the features already appended
    with pytest.raises(ValueError, match="put it before wrappers that add entries"):
        flag_filter("estimated").space(gym.spaces.Box(-1, 1, (35,)))


def test_batched_flag_removal_equals_single_env_wrappers_across_episode_ends():
    n = 3
    batched = VecDropValidityFlags(HalfCarVecEnv(n, **KW))
    dummy = DummyVecEnv([lambda: DropValidityFlagsWrapper(gym.make("road_env/HalfCar-v0", **KW))
                         for _ in range(n)])
    assert batched.observation_space == dummy.observation_space
    assert batched.observation_space.shape == (len(_names()) - 4,)
    assert drive_both(batched, dummy, seed=5, steps=70, action_seed=1) >= 2 * n
    batched.close()


def test_the_flags_wrapper_rejects_an_observation_that_is_not_the_envs():
    from agents.features import MountVelocityWrapper
    from agents.vec_env import VecMountVelocity

    with pytest.raises(ValueError, match="put it before wrappers that add entries"):
        DropValidityFlagsWrapper(MountVelocityWrapper(gym.make("road_env/HalfCar-v0", **KW)))
    with pytest.raises(ValueError, match="put it before wrappers that add entries"):
        VecDropValidityFlags(VecMountVelocity(HalfCarVecEnv(1, **KW), 0.01))


def _recipe_with(tmp_path: Path, wrappers: list) -> Path:
    entry = yaml.safe_load((ROOT / "hyperparams" / "ppo_linear_comfort_no_flags.yml")
                           .read_text())[ENV_ID]
    entry["env_wrapper"] = wrappers
    path = tmp_path / "recipe.yml"
    path.write_text(yaml.safe_dump({ENV_ID: entry}))
    return path


def test_recipe_checks_of_the_flags_wrapper(tmp_path):
    with pytest.raises(ValueError, match="must come before"):
        load_recipe(_recipe_with(tmp_path, [FEATURES_WRAPPER, DROP_FLAGS_WRAPPER]), "ppo")
    with pytest.raises(ValueError, match="takes no arguments"):
        load_recipe(_recipe_with(tmp_path, [{DROP_FLAGS_WRAPPER: {"keep": 1}}]), "ppo")
    with pytest.raises(ValueError, match="listed twice"):
        load_recipe(_recipe_with(tmp_path, [DROP_FLAGS_WRAPPER, FEATURES_WRAPPER,
                                            DROP_FLAGS_WRAPPER]), "ppo")
    recipe = load_recipe(ROOT / "hyperparams" / "ppo_linear_comfort_no_flags.yml", "ppo")
    assert recipe.wrapper_kwargs(DROP_FLAGS_WRAPPER) == {}


@pytest.mark.parametrize("vec_env", ["batched", "dummy"])
def test_a_recipe_without_flags_trains_and_its_agent_acts_on_the_envs_observation(
        tmp_path, vec_env):
    """The shipped recipe at a tiny budget: the policy's input is the observation without
    the flags plus the two features; the agent takes the environment's observation and
    acts as its model does on that input, normalised."""
    from agents.features import MountVelocity
    from agents.training import TrainedAgent

    out = tmp_path / "run"
    assert train.main([
        "--hyperparams", str(ROOT / "hyperparams" / "ppo_linear_comfort_no_flags.yml"),
        "--observation", "estimated", "--timesteps", "128", "--n-envs", "2",
        "--vec-env", vec_env, "--episode-seconds", "1", "--eval-freq", "64",
        "--eval-episodes", "1", "--final-eval-episodes", "0", "--no-progress",
        "--algo-kwargs", '{"n_steps": 64, "batch_size": 64, "n_epochs": 1}',
        "--out", str(out)]) == 0
    agent = TrainedAgent(out)
    assert agent.obs_dim == 33  # 12 + 10 entries + 10 flags + the front-rear difference
    assert agent.model.observation_space.shape == (33 - 10 + 2,)
    assert json.loads((out / "config.json").read_text())["observation"] == "estimated"
    env = gym.make("road_env/HalfCar-v0", observation="estimated", warmup_seconds=0.0)
    obs, _ = env.reset(seed=0)
    agent.reset()
    ours, _ = agent.predict(obs)
    kept = [i for i, n in enumerate(_names("estimated", 10))
            if not n.startswith("rear_preview_valid_")]
    inputs = MountVelocity(1, agent.control_dt).advance(obs[kept][None, :])
    inputs = agent.normalisation.normalize_obs(inputs.astype(np.float32))
    theirs, _ = agent.model.predict(inputs, deterministic=True)
    np.testing.assert_array_equal(ours, theirs[0])


def test_the_training_and_validation_chains_match_level_by_level():
    """SB3 syncs the observation normalisation of the validation env from the training env
    level by level: with the flags dropped, both batched chains hold the same wrappers in
    the same places and the same observation space."""
    cfg = train.config_from_options({
        "hyperparams": "hyperparams/ppo_linear_comfort_no_flags.yml", "n_envs": 2,
        "observation": "estimated"})
    venv, eval_env = train._build_envs({**cfg, "eval_episodes": 1}, train.recipe_of(cfg),
                                       seed_offset=0)

    def chain(env):
        out = []
        while hasattr(env, "venv"):
            out.append(type(env).__name__)
            env = env.venv
        return out

    try:
        got = chain(venv)
        assert got[:3] == ["VecNormalize", "VecMountVelocity", "VecDropValidityFlags"]
        assert chain(eval_env)[:3] == got[:3] and len(chain(eval_env)) == len(got)
        assert venv.observation_space == eval_env.observation_space
        assert venv.observation_space.shape == (33 - 10 + 2,)
    finally:
        venv.close()
        eval_env.close()
