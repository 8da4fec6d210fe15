"""The model zoo (the `train` extra): every model loads and runs an episode of its scenario,
each corrected scenario has one, the zoo stays small, and target-scoring models run at any N."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from ssa_marl.errors import PolicyError
from ssa_marl.experiments import run_episode
from ssa_marl.policies import make_policy
from ssa_marl.scenario import bundled_scenarios, load_scenario

ZOO = Path(__file__).resolve().parents[2] / "zoo"
MODELS = sorted(p for p in ZOO.iterdir() if (p / "model.zip").exists()) if ZOO.is_dir() else []


def record(model: Path) -> dict:
    return yaml.safe_load((model / "train.yaml").read_text())


def test_every_corrected_scenario_has_a_zoo_model_and_the_zoo_is_small():
    trained_on = {record(m)["scenario"]["name"] for m in MODELS}
    corrected = {n for n in bundled_scenarios() if n.endswith("_corrected")}
    assert corrected <= trained_on
    size = sum(f.stat().st_size for f in ZOO.rglob("*") if f.is_file())
    assert size < 10 * 2**20
    for model in MODELS:
        assert (model / "README.md").read_text().count("ssa-marl train") >= 1


@pytest.mark.parametrize("model", MODELS, ids=[m.name for m in MODELS])
def test_a_zoo_model_runs_an_episode_of_its_scenario(model):
    config = record(model)
    scenario = load_scenario(config["scenario"], {"horizon_steps": 30})
    metrics, _ = run_episode(scenario, f"sb3:zoo/{model.name}", config["scheme"], seed=7)
    assert metrics["steps"] == 30 and metrics["invalid_action_fraction"] == 0


@pytest.mark.parametrize("model", [m for m in MODELS if record(m)["net"] == "target_scoring"])
def test_target_scoring_zoo_models_run_at_another_catalogue_size(model):
    config = record(model)
    size = config["scenario"]["targets"]["count"]
    other = 2 * size if size <= 50 else size // 2
    scenario = load_scenario(config["scenario"], {"horizon_steps": 20, "targets.count": other})
    metrics, _ = run_episode(scenario, f"sb3:{model}", config["scheme"], seed=8)
    assert metrics["steps"] == 20


def test_a_misspelt_argument_names_the_arguments_the_model_takes():
    with pytest.raises(PolicyError) as info:
        make_policy("sb3:zoo/masking100_bc?determinstic=false")
    message = str(info.value)
    assert "unknown argument 'determinstic' (did you mean 'deterministic'?)" in message
    assert message.endswith("allowed: deterministic, masked, threads")
    assert "path" not in message.replace("sb3:zoo", "")  # never the internal name
