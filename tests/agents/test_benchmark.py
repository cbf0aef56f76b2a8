"""The benchmark's declaration: a recipe per vehicle whose agents are shipped in every mode."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from agents.benchmark import BENCHMARK_RECIPES, benchmark_recipe
from agents.report import learned_families
from agents.training import VEHICLES

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("vehicle", sorted(BENCHMARK_RECIPES))
def test_each_benchmark_recipe_is_shipped_in_every_mode_with_five_seeds(vehicle):
    recipe = benchmark_recipe(vehicle)
    assert (ROOT / "hyperparams" / f"{recipe}.yml").is_file()
    shipped = ROOT / "agents" / "shipped" / vehicle
    runs = [p.name for p in shipped.iterdir() if (p / "config.json").is_file()]
    families = sorted({name.rsplit("-s", 1)[0] for name in runs})
    modes = learned_families(families)[recipe]
    assert set(modes) == {"blind", "estimated", "oracle_rear", "oracle"}
    budgets = set()
    for family in modes.values():
        seeds = sorted(n for n in runs if n.rsplit("-s", 1)[0] == family)
        assert len(seeds) == 5, family
        for name in seeds:
            config = json.loads((shipped / name / "config.json").read_text())
            assert config["vehicle"] == vehicle
            budgets.add(config["timesteps"])
    assert len(budgets) == 1  # the same training budget in every mode


def test_a_vehicle_without_shipped_agents_has_no_benchmark_recipe():
    assert set(BENCHMARK_RECIPES) < set(VEHICLES)
    assert benchmark_recipe("typical_passenger_car") is None
    with pytest.raises(ValueError, match="vehicle 'tank' is unknown; allowed"):
        benchmark_recipe("tank")


def _policy(run: Path) -> dict:
    import io
    import zipfile

    import torch

    with zipfile.ZipFile(run / "model.zip") as z:
        return torch.load(io.BytesIO(z.read("policy.pth")), map_location="cpu")


@pytest.mark.slow
@pytest.mark.parametrize("vehicle", sorted(BENCHMARK_RECIPES))
def test_a_borrowed_blind_family_is_what_the_benchmark_recipe_trains(tmp_path, vehicle):
    """The benchmark recipe's blind agents are its base recipe's: trained blind, the two
    recipes give the same policy, bit for bit (one PPO update)."""
    import torch

    import train
    from agents.statistics import base_recipe

    recipe = benchmark_recipe(vehicle)
    base = base_recipe(recipe, [p.stem for p in (ROOT / "hyperparams").glob("*.yml")])
    assert base is not None
    policies = []
    for name in (recipe, base):
        out = tmp_path / name
        assert train.main(["--hyperparams", str(ROOT / "hyperparams" / f"{name}.yml"),
                           "--observation", "blind", "--vehicle", vehicle, "--seed", "3",
                           "--timesteps", "16384", "--final-eval-episodes", "0",
                           "--no-compare", "--no-progress", "--eval-freq", "10000000",
                           "--out", str(out)]) == 0
        policies.append(_policy(out))
    assert policies[0].keys() == policies[1].keys()
    assert all(torch.equal(policies[0][k], policies[1][k]) for k in policies[0])
