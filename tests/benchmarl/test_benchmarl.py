"""BenchMARL on our tasks: the tasks are the bundled scenarios; every discrete-action algorithm
trains a few iterations with its masks obeyed (and an algorithm that is not handed the masks is
caught); the run directory (train.yaml, weights, checkpoints, progress, resume, Ctrl-C); a
trained run in compare, in both schemes, with the scenario-mismatch refusal; the command line."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml

import ssa_marl
from ssa_marl.cli import main
from ssa_marl.errors import PolicyError, ScenarioError, TrainingError
from ssa_marl.experiments import compare, run_episode, run_episodes
from ssa_marl.experiments.training_runs import TrainingInterrupted, checkpoints
from ssa_marl.policies import make_policy
from ssa_marl.scenario import bundled_scenarios, load_scenario
from ssa_marl.torchrl import SSAEnv
from ssa_marl.torchrl import train as benchmarl_train
from ssa_marl.torchrl.policy import BenchmarlPolicy
from ssa_marl.torchrl.tasks import CONFIGS, SSATask, SSATaskClass
from ssa_marl.torchrl.train import ALGORITHMS, BenchmarlConfig, build_experiment, train

SCENARIO = "action_masking_study_corrected"
TINY = {"targets.count": 6, "horizon_steps": 10}
SMALL = {"on_policy_collected_frames_per_batch": 40, "on_policy_minibatch_size": 20,
         "on_policy_n_minibatch_iters": 1, "off_policy_collected_frames_per_batch": 40,
         "off_policy_train_batch_size": 20, "off_policy_n_optimizer_steps": 2,
         "off_policy_memory_size": 1000, "model.num_cells": [16],
         "critic_model.num_cells": [16]}  # fmt: skip


def config(algo="mappo", timesteps=80, **kwargs):
    return BenchmarlConfig(
        SCENARIO, algo, timesteps=timesteps, num_envs=2, overrides=TINY, hyper=SMALL, **kwargs
    )


def progress(out: Path) -> list[dict]:
    with open(out / "progress.csv", newline="") as handle:
        return list(csv.DictReader(handle))


@pytest.fixture(scope="module")
def run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("benchmarl") / "mappo"
    train(config(), out)
    return out


def test_the_tasks_are_the_bundled_scenarios():
    assert {task.name.lower() for task in SSATask} == set(bundled_scenarios())
    assert {p.stem for p in CONFIGS.glob("*.yaml")} == set(bundled_scenarios())
    for task in SSATask:
        built = task.get_from_yaml()
        assert built.config == {"scenario": task.name.lower(), "overrides": {}}
        assert isinstance(built, SSATaskClass) and not built.supports_continuous_actions()
    with pytest.raises(ScenarioError, match="scenario: NAME, overrides"):
        SSATask.MIXED_SENSOR_NETWORK.get_task({"scenario": SCENARIO, "size": 3}).get_env_fun(
            1, False, 0, "cpu"
        )
    with pytest.raises(ValueError, match="discrete actions only"):
        SSATask.MIXED_SENSOR_NETWORK.get_from_yaml().get_env_fun(1, True, 0, "cpu")


def test_a_task_builds_the_batched_env_with_its_overrides():
    task = SSATask.ACTION_MASKING_STUDY_CORRECTED.get_task(
        {"scenario": SCENARIO, "overrides": TINY}
    )
    env = task.get_env_fun(num_envs=3, continuous_actions=False, seed=4, device="cpu")()
    assert isinstance(env, SSAEnv) and env.batch_size == torch.Size([3])
    assert env.scenario.num_targets == 6 and task.max_steps(env) == 10
    observations, _ = ssa_marl.parallel_env(SCENARIO, overrides=TINY).reset(seed=6)
    np.testing.assert_array_equal(
        env.reset()["sensor", "observation"][2, 0].numpy(), observations["sensor_0"]["observation"]
    )
    keys = set(task.info_spec(env).keys(True, True))
    assert keys >= {("sensor", "info", "invalid_action"), ("info", "mean_trace_pos_km2")}


@pytest.mark.parametrize("algo", ALGORITHMS)
def test_every_discrete_algorithm_trains_with_its_masks_obeyed(algo, tmp_path):
    result = train(config(algo), tmp_path)
    rows = progress(tmp_path)
    assert result.env_steps == 80 and [int(r["time/env_steps"]) for r in rows] == [40, 80]
    assert all(float(r["rollout/invalid_action_fraction"]) == 0 for r in rows)
    assert any(k.startswith("train/loss") for k in rows[-1])
    assert all(float(r["rollout/episodes"]) >= 2 for r in rows)  # 10-step episodes ended
    assert (tmp_path / "policy.safetensors").exists()
    assert not SSAEnv(SCENARIO, 1, overrides=TINY).reset()["sensor", "action_mask"].all()


class MaskHidden(SSATaskClass):
    """The same task with the masks withheld from the algorithm."""

    def action_mask_spec(self, env):
        return None


def test_an_algorithm_not_handed_the_masks_is_caught():
    hyper = config().resolved_hyper
    with tempfile.TemporaryDirectory() as folder:
        scenario = load_scenario(SCENARIO, TINY)
        experiment = build_experiment(scenario, "mappo", hyper, 0, folder=Path(folder),
                                      run={"max_n_iters": 1}, task_class=MaskHidden)  # fmt: skip
        batch = next(iter(experiment.collector))
        assert batch["next", "sensor", "info", "invalid_action"].any()
        experiment.close()


def test_the_run_directory_resumes_and_refuses_another_run(run, tmp_path):
    record = yaml.safe_load((run / "train.yaml").read_text())
    assert record["framework"] == "benchmarl" and record["status"] == "finished"
    assert record["scenario"]["targets"]["count"] == 6 and record["env_steps"] == 80
    assert record["hyper"]["model"]["num_cells"] == [16]
    assert record["versions"]["benchmarl"] != "not installed"
    assert [s for s, _ in checkpoints(run, ".pt")] == [40, 80]  # a tenth of 80, in batches
    assert list((run / "tensorboard").glob("events.out.tfevents.*"))
    assert train(config(), run).already_finished
    out = tmp_path / "run"
    train(config(timesteps=40), out)
    resumed = train(config(timesteps=120), out, resume=True)
    assert resumed.resumed_from.name == "step_000000040.pt" and resumed.env_steps == 120
    assert [int(r["time/env_steps"]) for r in progress(out)] == [40, 80, 120]
    with pytest.raises(TrainingError, match=r"algo \('mappo' there, 'ippo' now\)"):
        train(config("ippo", timesteps=120), out, resume=True)
    pytest.importorskip("matplotlib")  # the plot extra
    assert (run / "learning_curve.png").stat().st_size > 0


def test_ctrl_c_saves_a_checkpoint_that_resumes(tmp_path, monkeypatch):
    calls = []

    def interrupt(self, training_td, group):
        calls.append(group)
        if len(calls) == 2:
            raise KeyboardInterrupt

    original = benchmarl_train._Progress.on_train_end
    monkeypatch.setattr(benchmarl_train._Progress, "on_train_end", interrupt)
    with pytest.raises(TrainingInterrupted) as caught:
        train(config(timesteps=120), tmp_path)
    assert caught.value.checkpoint.exists() and caught.value.env_steps == 80
    assert yaml.safe_load((tmp_path / "train.yaml").read_text())["status"] == "interrupted"
    monkeypatch.setattr(benchmarl_train._Progress, "on_train_end", original)
    assert train(config(timesteps=120), tmp_path, resume=True).env_steps == 120


def test_weights_and_checkpoint_give_the_same_decisions(run):
    from_weights = BenchmarlPolicy(str(run))
    from_checkpoint = BenchmarlPolicy(str(run / "checkpoints" / "step_000000080.pt"))
    env = SSAEnv(SCENARIO, 8, overrides=TINY)
    td = env.reset()
    observations, masks = td["sensor", "observation"].numpy(), td["sensor", "action_mask"].numpy()
    actions = from_weights.decide(observations, masks)
    np.testing.assert_array_equal(actions, from_checkpoint.decide(observations, masks))
    assert masks[np.arange(8)[:, None], np.arange(3)[None], actions].all()
    earlier = BenchmarlPolicy(str(run / "checkpoints" / "step_000000040.pt"))
    logits = [p.module(td.clone())["sensor", "logits"] for p in (from_weights, earlier)]
    assert not torch.equal(*logits)  # training changed the weights that were loaded


def test_a_run_in_compare_in_both_schemes_and_refused_elsewhere(run, tmp_path):
    spec = f"benchmarl:{run}"
    scenario = load_scenario(SCENARIO, TINY)
    compare(
        scenario, [spec, "random"], ["decentralised", "centralised"], 2, 0, tmp_path, progress=False
    )
    rows = [json.loads(line) for line in (tmp_path / "episodes.jsonl").read_text().splitlines()]
    ours = [r for r in rows if r["policy"] == spec]
    assert len(ours) == 4 and all(r["invalid_action_fraction"] == 0 for r in ours)
    with pytest.raises(PolicyError, match=r"N = 6 targets, M = 3 sensors .* N = 7, M = 3"):
        make_policy(spec).check(load_scenario(SCENARIO, {**TINY, "targets.count": 7}), "both")
    with pytest.raises(PolicyError, match="not found"):
        make_policy(f"benchmarl:{tmp_path / 'nothing'}")
    td = SSAEnv(SCENARIO, 4, overrides=TINY).reset()
    observations, masks = td["sensor", "observation"].numpy(), td["sensor", "action_mask"].numpy()
    sampled = make_policy(f"{spec}?deterministic=false")
    draws = []
    for _ in range(2):
        sampled.reset(seed=3)
        draws.append([sampled.decide(observations, masks) for _ in range(5)])
    assert np.array_equal(*draws)  # the policy's seeded generator
    assert masks[np.arange(4)[:, None], np.arange(3)[None], draws[0][0]].all()


@pytest.mark.parametrize("deterministic", ["true", "false"])
def test_a_run_observes_its_own_features_and_decides_a_batch_in_one_pass(run, deterministic):
    """On a scenario that observes other features, the run's decisions are those on its own
    scenario, episode by episode and in a batch (every instance's generator its own)."""
    spec = f"benchmarl:{run}?deterministic={deterministic}"
    other = load_scenario(SCENARIO, {**TINY, "observation.features": ["covariance_trace"]})
    for scheme in ("decentralised", "centralised"):
        alone = [
            run_episode(load_scenario(SCENARIO, TINY), spec, scheme, seed)[1] for seed in (5, 6)
        ]
        batched = [series for _, series in run_episodes(other, spec, scheme, [5, 6])]
        for a, b in zip(alone, batched, strict=True):
            np.testing.assert_array_equal(a["mean_trace_pos_km2"], b["mean_trace_pos_km2"])
    policies = [make_policy(spec) for _ in range(6)]  # two teams of M = 3
    for k, p in enumerate(policies):
        p.reset(seed=k)
    td = SSAEnv(SCENARIO, 2, overrides=TINY).reset()
    observations = td["sensor", "observation"].numpy().reshape(6, -1)
    masks = np.ones((6, 7), bool)  # every action allowed: a draw has seven to choose from
    masks[::2, 3] = False
    infos = [{"sensor": k % 3} for k in range(6)]
    together = BenchmarlPolicy.act_each(policies, observations, masks, infos)
    for k, p in enumerate(policies):
        p.reset(seed=k)
    rows = zip(policies, observations, masks, infos, strict=True)
    one_by_one = [p.act(o, m, i) for p, o, m, i in rows]
    assert together.tolist() == one_by_one and masks[np.arange(6), together].all()
    assert len(set(one_by_one)) > 1 or deterministic == "true"  # drawn, not one argmax


def test_the_command_line(run, tmp_path, capsys):
    out = tmp_path / "cli"
    argv = ["train", SCENARIO, "--framework", "benchmarl", "--algo", "iql", "--timesteps", "40",
            "--num-envs", "2", "--out", str(out), *[f"--set={k}={v}" for k, v in TINY.items()],
            *[f"--hyper={k}={v}" for k, v in SMALL.items()]]  # fmt: skip
    assert main(argv) == 0
    assert f"use it as --policies benchmarl:{out}" in capsys.readouterr().out
    with pytest.raises(PolicyError, match="iql learns action values"):
        make_policy(f"benchmarl:{out}?deterministic=false")
    assert main(["compare", SCENARIO, "--policies", f"benchmarl:{out},greedy", "--episodes", "1",
                 "--scheme", "both", "--out", str(tmp_path / "cmp"),
                 *[f"--set={k}={v}" for k, v in TINY.items()]]) == 0  # fmt: skip
    for extra, message in ((["--agent-id"], "--agent-id: options of --framework sb3"),
                           (["--scheme", "centralised"], "trains the decentralised scheme"),
                           (["--algo", "maddpg"], "acts continuously only"),
                           (["--hyper", "lrr=1"], "unknown BenchMARL setting")):  # fmt: skip
        argv = ["train", SCENARIO, "--framework", "benchmarl", "--out", str(tmp_path / "x"), *extra]
        assert main(argv) == 2
        assert message in capsys.readouterr().err
    assert (
        main(
            [
                "compare",
                SCENARIO,
                "--policies",
                f"benchmarl:{run}",
                "--episodes",
                "1",
                "--out",
                str(tmp_path / "bad"),
            ]
        )
        == 2
    )  # N = 100 here: refused
    assert "cannot run this scenario" in capsys.readouterr().err


def test_the_command_line_says_nothing_the_user_cannot_act_on(run, tmp_path):
    """torchrl's collector deprecation, torch's size_average warning and torchrl's INFO lines
    are not ours to show: a fresh process of train and of a benchmarl: policy prints none."""
    out = tmp_path / "quiet"
    cli = [sys.executable, "-m", "ssa_marl.cli"]
    tiny = [f"--set={k}={v}" for k, v in TINY.items()]
    train = subprocess.run([*cli, "train", SCENARIO, "--framework", "benchmarl", "--timesteps",
                            "40", "--num-envs", "2", "--quiet", "--out", str(out), *tiny,
                            *[f"--hyper={k}={v}" for k, v in SMALL.items()]],
                           capture_output=True, text=True, timeout=600)  # fmt: skip
    assert train.returncode == 0, train.stderr
    played = subprocess.run([*cli, "run", SCENARIO, *tiny, "--policy", f"benchmarl:{out}"],
                            capture_output=True, text=True, timeout=600)  # fmt: skip
    assert played.returncode == 0, played.stderr
    for done in (train, played):
        for noise in ("SyncDataCollector", "size_average", "[torchrl][INFO]", "Warning"):
            assert noise not in done.stdout + done.stderr, noise


def test_the_example_runs_benchmarl_s_own_experiment(tmp_path):
    import importlib.util

    path = Path(__file__).resolve().parents[2] / "examples" / "benchmarl_mappo.py"
    spec = importlib.util.spec_from_file_location("benchmarl_mappo", path)
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)
    done = example.main(
        frames=80, targets=5, horizon=10, copies=2, frames_per_batch=40, out=str(tmp_path)
    )
    assert done.total_frames == 80 and np.isfinite(done.mean_return)
    assert list(tmp_path.glob("mappo_*/*/scalars/collection_sensor_info_invalid_action.csv"))
