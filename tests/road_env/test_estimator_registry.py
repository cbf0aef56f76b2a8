"""The estimator plug-in point: the registry, the protocol checks, the documented example,
and which estimator each observation name runs."""

from __future__ import annotations

import re
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from road_env.estimator import (
    available_estimators,
    register_estimator,
    resolve_estimator,
)
from road_env.half_car_env import HalfCarEnv
from road_env.observation import N_BLIND

DOCS = Path(__file__).resolve().parents[2] / "docs"


class FlatRoad:
    """A road estimator that says the road is flat, ready after its first update, and
    records the speeds it is given."""

    def __init__(self, *, n_envs, sim_dt, control_dt, params, preview_steps):
        self.ready = np.zeros(n_envs, dtype=bool)
        self.preview_steps = preview_steps
        self.speeds: list[float] = []

    def reset(self, indices):
        self.ready[indices] = False

    def update(self, indices, sensors, force, speed):
        assert sensors.shape == (len(indices), 9) and force.shape == (len(indices), 2)
        self.speeds.extend(np.asarray(speed).tolist())
        self.ready[indices] = True
        return np.zeros((len(indices), self.preview_steps + 3))


def test_a_registered_estimator_feeds_the_estimated_preview():
    register_estimator("flat-road-test", FlatRoad)
    assert "flat-road-test" in available_estimators()
    env = HalfCarEnv(observation="estimated", estimator="flat-road-test", speed=30.0,
                     speed_bias_range=0.0)
    obs, _ = env.reset(seed=0, options={"speed_bias": 0.02})
    p = env.config.preview_steps
    assert np.all(obs[N_BLIND:N_BLIND + p] == 0.0)
    n_valid = min(p, int(np.floor(env.config.params.wheelbase / 30.0 / env.config.control_dt)))
    assert obs[N_BLIND + p:N_BLIND + 2 * p].tolist() == [1.0] * n_valid + [0.0] * (p - n_valid)
    est = env.core.estimator
    assert est.speeds and np.allclose(est.speeds, 30.0 * 1.02)  # the measured speed


def test_the_default_estimator_is_found_through_its_entry_point():
    assert {"wheel_eom_delay", "paper_ica"} <= set(available_estimators())
    factory = resolve_estimator("wheel_eom_delay")
    assert factory.__name__ == "OnlineRoadEstimator"


def test_registry_errors_name_what_is_wrong():
    with pytest.raises(ValueError, match="unknown estimator 'nope'; available"):
        resolve_estimator("nope")
    with pytest.raises(ValueError, match="registered already"):
        register_estimator("flat-road-test-2", FlatRoad)
        register_estimator("flat-road-test-2", lambda **kw: None)
    with pytest.raises(TypeError, match="callable"):
        register_estimator("not-callable", 3)


def test_the_estimators_get_the_measured_speed_of_the_registered_id():
    register_estimator("flat-road-test", FlatRoad)
    env = gym.make("road_env/HalfCar-v0", estimator="flat-road-test", speed=20.0)
    env.reset(seed=3)
    for _ in range(20):
        env.step(np.zeros(2, np.float32))
    seen = np.array(env.unwrapped.core.estimator.speeds)
    assert not np.any(seen == 20.0)  # never the true speed
    assert np.all(np.abs(seen / 20.0 - 1.0) < 0.02 + 5 * 0.005)
    assert np.std(seen[-20:]) > 0.0  # noisy per step


def test_the_contributing_example_runs():
    text = (DOCS / "contributing.md").read_text()
    block = re.search(r"<!-- estimator-example -->\n```python\n(.*?)```", text, re.S)
    assert block is not None, "the estimator example of docs/contributing.md is missing"
    namespace: dict = {}
    exec(compile(block.group(1), "docs/contributing.md", "exec"), namespace)
    env = namespace["env"]
    assert env.unwrapped.config.observation == "estimated"
    assert isinstance(env.unwrapped.core.estimator, namespace["FlatRoad"])


@pytest.mark.parametrize(("observation", "estimator", "runs"), [
    ("estimated", None, "wheel_eom_delay"),
    ("estimated", "paper_ica", "paper_ica"),
    ("ica", None, "paper_ica"),
    ("ica", "paper_ica", "paper_ica"),
])
def test_each_observation_name_runs_its_estimator(observation, estimator, runs):
    from estimators.online import OnlineRoadEstimator
    from estimators.paper_ica import PaperICAEstimator

    cls = {"wheel_eom_delay": OnlineRoadEstimator, "paper_ica": PaperICAEstimator}[runs]
    env = HalfCarEnv(observation=observation, estimator=estimator)
    assert type(env.core.estimator) is cls
    assert (env.config.observation, env.config.estimator) == ("estimated", runs)


@pytest.mark.parametrize("observation", ["blind", "oracle", "oracle_rear"])
def test_blind_and_oracle_run_no_estimator(observation):
    env = HalfCarEnv(observation=observation)
    assert env.core.estimator is None and env.config.estimator is None
