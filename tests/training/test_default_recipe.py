"""The default ``ssa-marl train`` learns, at a small budget: from a first checkpoint no better
than random to a deterministic policy that beats random on seeds training never saw and is as
good as greedy (docs/training.md, "The default train", measures the full budget)."""

from __future__ import annotations

import numpy as np

from ssa_marl.cli import main
from ssa_marl.experiments import run_episode
from ssa_marl.experiments.training_runs import checkpoints
from ssa_marl.scenario import load_scenario
from ssa_marl.training.config import TrainConfig

SCENARIO = "action_masking_study_corrected"
SMALL = {"targets.count": 8, "horizon_steps": 60}
EPISODES = range(1000, 1020)  # seeds training never uses (it uses 0 and up)


def final_traces(spec: str) -> np.ndarray:
    scenario = load_scenario(SCENARIO, SMALL)
    return np.array([run_episode(scenario, spec, "decentralised", seed=seed)[0]
                     ["mean_trace_pos_final_km2"] for seed in EPISODES])  # fmt: skip


def test_the_default_train_learns_to_beat_random_and_match_greedy(tmp_path):
    out = tmp_path / "default"
    argv = ["train", SCENARIO, "--scheme", "decentralised", "--timesteps", "6144",
            "--checkpoint-every", "256", "--hyper", "rollout_steps=256", "--hyper",
            "batch_size=64", "--out", str(out), "--quiet",
            *[f"--set={k}={v}" for k, v in SMALL.items()]]  # fmt: skip
    assert main(argv) == 0
    assert TrainConfig(SCENARIO, "decentralised").net == "target_scoring"  # what ran
    first = checkpoints(out)[0][1].with_suffix(".safetensors")  # after one update
    trained, early = final_traces(f"sb3:{out}"), final_traces(f"sb3:{first}")
    random, greedy = final_traces("random"), final_traces("greedy")
    assert (trained < random).sum() >= 16  # of 20 paired episodes
    assert np.median(trained) <= 1.1 * np.median(greedy)
    assert np.median(early) > 1.3 * np.median(trained)  # it learned: the start was far worse
