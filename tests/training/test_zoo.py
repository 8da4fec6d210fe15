"""The model zoo (the `train` extra): every model loads and runs an episode of its scenario,
each corrected scenario has one, the zoo stays small and holds no pickle, its weights make the
decisions the pickled models made, and target-scoring models run at any N."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np
import pytest
import yaml

from ssa_marl.errors import PolicyError
from ssa_marl.experiments import run_episode, run_episodes
from ssa_marl.policies import make_policy
from ssa_marl.scenario import bundled_scenarios, load_scenario

ZOO = Path(__file__).resolve().parents[2] / "zoo"
MODELS = sorted(p for p in ZOO.iterdir() if (p / "train.yaml").exists()) if ZOO.is_dir() else []
DECISIONS = Path(__file__).resolve().parents[1] / "data" / "zoo_decisions.json"
"""Every action of two episodes per scheme of each zoo model, recorded from its pickled
``model.zip`` (SB3's ``load``) before the zoo was converted to weights."""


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
        assert (model / "policy.safetensors").exists()
    for file in ZOO.rglob("*"):  # weights and YAML only: nothing that unpickles
        assert file.suffix not in (".zip", ".pkl", ".pt", ".pth"), file
        if file.is_file():
            assert not zipfile.is_zipfile(file), file


@pytest.mark.parametrize("name", sorted(json.loads(DECISIONS.read_text())))
def test_the_weights_make_the_decisions_of_the_pickled_model(name):
    recorded = json.loads(DECISIONS.read_text())[name]
    scenario = load_scenario(recorded["scenario"], recorded["overrides"])
    assert len(recorded["episodes"]) == 4  # two seeds in each scheme
    for key, episode in recorded["episodes"].items():
        scheme, seed = key.split("/")
        actions: list[list[int]] = []

        def keep(env, action, actions=actions):
            actions.append(action.tolist())

        metrics, _ = run_episode(scenario, f"sb3:zoo/{name}", scheme, seed=int(seed), on_step=keep)
        assert actions == episode["actions"], key
        assert np.isclose(
            metrics["mean_trace_pos_final_km2"], episode["mean_trace_pos_final_km2"], rtol=1e-6
        )


@pytest.mark.parametrize("name", sorted(json.loads(DECISIONS.read_text())))
def test_on_the_bundled_scenario_a_model_observes_its_own_features(name):
    """No ``--set`` of the observation features the model was trained with: the same decisions
    again, the episodes of a scheme played as one batch (one forward pass per step)."""
    recorded = json.loads(DECISIONS.read_text())[name]
    overrides = {k: v for k, v in recorded["overrides"].items() if not k.startswith("observation")}
    scenario = load_scenario(recorded["scenario"], overrides)
    for scheme in ("decentralised", "centralised"):
        seeds = sorted(
            int(key.split("/")[1]) for key in recorded["episodes"] if key.startswith(scheme)
        )
        for seed, (metrics, _) in zip(
            seeds, run_episodes(scenario, f"sb3:zoo/{name}", scheme, seeds), strict=True
        ):
            episode = recorded["episodes"][f"{scheme}/{seed}"]
            assert np.isclose(
                metrics["mean_trace_pos_final_km2"], episode["mean_trace_pos_final_km2"], rtol=1e-6
            )
            assert metrics["steps"] == len(episode["actions"])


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


@pytest.mark.parametrize("model", MODELS, ids=lambda p: p.name)
def test_a_zoo_model_carries_the_checksums_of_its_files_and_a_damaged_copy_is_refused(
    model, tmp_path
):
    """``SHA256SUMS`` lists what ``sb3:zoo/NAME`` reads, right; a copy with one weight's byte
    flipped (which loads without it) is refused with one line naming the file."""
    import hashlib
    import shutil

    sums = dict(
        reversed(line.split("  ")) for line in (model / "SHA256SUMS").read_text().splitlines()
    )
    assert set(sums) == {"train.yaml", "policy.safetensors"}
    for name, digest in sums.items():
        assert hashlib.sha256((model / name).read_bytes()).hexdigest() == digest
    copy = tmp_path / model.name
    shutil.copytree(model, copy)
    weights = bytearray((copy / "policy.safetensors").read_bytes())
    weights[-3] ^= 0x01  # the low bits of the last weight: a model that still loads
    (copy / "policy.safetensors").write_bytes(bytes(weights))
    with pytest.raises(
        PolicyError, match=r"policy\.safetensors: damaged or changed since training"
    ):
        make_policy(f"sb3:{copy}")
    (copy / "SHA256SUMS").unlink()  # as a run of 0.5: loads unchecked
    assert make_policy(f"sb3:{copy}").run.config == record(model)


def test_a_misspelt_argument_names_the_arguments_the_model_takes():
    with pytest.raises(PolicyError) as info:
        make_policy("sb3:zoo/masking100_bc?determinstic=false")  # codespell:ignore
    message = str(info.value)
    assert "unknown argument 'determinstic' (did you mean 'deterministic'?)" in message
    assert message.endswith("allowed: deterministic, masked, threads, trust, numpy")
    assert "path" not in message.replace("sb3:zoo", "")  # never the internal name


def test_a_pickle_loads_only_when_trusted(tmp_path):
    from stable_baselines3.common.save_util import save_to_zip_file

    from ssa_marl.training.loading import TrainedRun, load_model

    run = TrainedRun.from_path("zoo/encoding10_ts")
    assert run.model_path.name == "policy.safetensors"
    pickled = tmp_path / "model.zip"  # a model file from elsewhere: SB3's zip, no weights
    model = load_model(run)
    save_to_zip_file(pickled, data={"policy_class": type(model.policy)},
                     params={"policy": model.policy.state_dict()})  # fmt: skip
    (tmp_path / "train.yaml").write_text((ZOO / "encoding10_ts" / "train.yaml").read_text())
    with pytest.raises(PolicyError, match="runs whatever code the file carries"):
        make_policy(f"sb3:{tmp_path}")
    with pytest.raises(PolicyError, match="trust=true"):
        make_policy(f"sb3:{pickled}")
    assert TrainedRun.from_path(tmp_path, trust=True).model_path == pickled


def test_a_zoo_model_runs_on_the_public_catalogue_with_its_own_observations():
    """Trained on the masking study (N = 100, M = 3, its own four features), it tasks 17
    sensors of the real catalogue (any N; its inputs do not depend on M)."""
    scenario = load_scenario("public_catalogue_study", {"targets.count": 60, "horizon_steps": 8})
    ((metrics, _),) = run_episodes(scenario, "sb3:zoo/masking100_bc", "decentralised", [0])
    assert metrics["steps"] == 8 and metrics["measurements"] > 0
    assert metrics["invalid_action_fraction"] == 0


def test_the_conflict_free_zoo_model_shares_the_arc_out_as_the_assignment_does():
    """zoo/coordination_ar (--net autoregressive, from scratch) never tasks an object twice and
    ends far below greedy, within a fraction of a percent of the assignment (docs/benchmark.md:
    0.315 km² for both over 30 episodes, greedy 1.06)."""
    scenario = load_scenario("coordination_study", {"horizon_steps": 40})
    results = {spec: run_episodes(scenario, spec, "centralised", [3, 4])
               for spec in ("sb3:zoo/coordination_ar", "greedy", "assignment")}  # fmt: skip
    trace = {spec: np.array([m["mean_trace_pos_avg_km2"] for m, _ in rows])
             for spec, rows in results.items()}  # fmt: skip
    ours = trace["sb3:zoo/coordination_ar"]
    assert all(m["duplicate_tasking_fraction"] == 0 for m, _ in results["sb3:zoo/coordination_ar"])
    assert (ours < 0.8 * trace["greedy"]).all()
    np.testing.assert_allclose(ours, trace["assignment"], rtol=0.02)


@pytest.mark.parametrize("scheme", ["decentralised", "centralised"])
def test_the_numpy_actor_makes_torchs_decisions(scheme):
    """An sb3: model acts with its numpy copy (the default) as with torch's forward pass
    (?numpy=false): every action of an episode of the masking study (no near-ties there)."""
    scenario = load_scenario("action_masking_study_corrected", {"horizon_steps": 60})
    runs = {}
    for flag in ("true", "false"):
        actions: list[list[int]] = []

        def keep(env, action, actions=actions):
            actions.append(np.asarray(action).tolist())

        run_episode(scenario, f"sb3:zoo/masking100_bc?numpy={flag}", scheme, seed=5, on_step=keep)
        runs[flag] = actions
    assert make_policy("sb3:zoo/masking100_bc").actor is not None
    assert make_policy("sb3:zoo/masking100_bc?numpy=false").actor is None
    assert runs["true"] == runs["false"] and len(runs["true"]) == 60


@pytest.mark.parametrize(
    ("name", "scenario"),
    [
        ("masking100_bc", "action_masking_study_corrected"),
        ("coordination_ar", "coordination_study"),
    ],
)
def test_the_numpy_actor_draws_what_torch_draws(name, scenario):
    """Sampled (?deterministic=false), from generators seeded alike: the same joint actions
    step after step, the conflict-free head's included. (Argmax decisions may differ where
    targets tie to float32 round-off, as the coordination study's identical objects do at
    first; a draw only where the uniform falls within round-off of a boundary.)"""
    import ssa_marl
    from ssa_marl.policies.base import observed_scenario

    spec = f"sb3:zoo/{name}?deterministic=false"
    ours, torch_ = make_policy(spec), make_policy(f"{spec}&numpy=false")
    observed = observed_scenario(ours, load_scenario(scenario, {"horizon_steps": 25}))
    tasker = ssa_marl.envs.centralised_tasker(observed)
    for policy in (ours, torch_):
        policy.check(observed, "centralised")
        policy.reset(seed=7)
    observation, info = tasker.reset(seed=3)
    for _ in range(25):
        masks = info["action_mask"].reshape(observed.num_sensors, -1).astype(bool)
        joint = [p.act_joint(observation, masks, info) for p in (ours, torch_)]
        np.testing.assert_array_equal(joint[0], joint[1])
        observation, _, _, _, info = tasker.step(joint[0])


def test_the_catalogue_zoo_model_keeps_the_real_catalogue_tighter_than_greedy():
    """zoo/catalogue100_bc on catalogue-v1's first evaluation episodes (100 objects of the public
    catalogue, 17 constrained sites): a lower final mean trace than greedy in each
    (docs/benchmark.md: 130 km² against 189 over 30 episodes, better than forecast_greedy too)."""
    from ssa_marl.experiments.tasks import TASKS

    spec = TASKS["catalogue-v1"]
    scenario = spec.load()
    seeds = [spec.seed, spec.seed + 1]
    ours = [m["mean_trace_pos_final_km2"] for m, _ in
            run_episodes(scenario, "sb3:zoo/catalogue100_bc", "decentralised", seeds)]  # fmt: skip
    greedy = [m["mean_trace_pos_final_km2"] for m, _ in
              run_episodes(scenario, "greedy", "decentralised", seeds)]  # fmt: skip
    assert all(o < 0.85 * g for o, g in zip(ours, greedy, strict=True)), (ours, greedy)
