"""BenchMARL's own ``Experiment``: MAPPO on a bundled scenario, through its task interface.

Uses only public API: ``ssa_marl.torchrl.tasks.SSATask`` (a bundled scenario as a BenchMARL
task, built on the batched TorchRL env ``ssa_marl.torchrl.SSAEnv``) and BenchMARL's configs.
BenchMARL's CSV logger writes under ``--out``; ``ssa-marl train --framework benchmarl`` does
the same with the run-directory layout and model files of ``ssa-marl``.

    python examples/benchmarl_mappo.py --frames 60000 --targets 20 --out runs/benchmarl_example
"""

from __future__ import annotations

import argparse
from pathlib import Path

import torch
from benchmarl.algorithms import MappoConfig
from benchmarl.experiment import Experiment, ExperimentConfig
from benchmarl.models import MlpConfig

from ssa_marl.torchrl.tasks import SSATask


def main(
    frames: int = 60_000,
    targets: int = 20,
    horizon: int = 288,
    copies: int = 16,
    frames_per_batch: int = 6_000,
    out: str = "runs/benchmarl_example",
) -> Experiment:
    """Train MAPPO for ``frames`` environment steps.

    Args:
        frames: environment steps (BenchMARL frames) to train.
        targets: the catalogue size (``targets.count``).
        horizon: the episode length (``horizon_steps``).
        copies: copies of the world collected together.
        frames_per_batch: environment steps per iteration.
        out: BenchMARL's save folder.

    Returns:
        The finished experiment (``experiment.total_frames``, ``experiment.mean_return``).
    """
    torch.set_num_threads(1)
    task = SSATask.ACTION_MASKING_STUDY_CORRECTED.get_task(
        {
            "scenario": "action_masking_study_corrected",
            "overrides": {"targets.count": targets, "horizon_steps": horizon},
        }
    )
    config = ExperimentConfig.get_from_yaml()
    config.sampling_device = config.train_device = config.buffer_device = "cpu"
    config.max_n_frames = frames
    config.on_policy_n_envs_per_worker = copies
    config.on_policy_collected_frames_per_batch = frames_per_batch
    config.on_policy_minibatch_size = min(400, frames_per_batch)
    config.lr = 3e-4
    config.loggers = ["csv"]
    config.evaluation = False
    config.render = False
    config.checkpoint_at_end = False
    Path(out).mkdir(parents=True, exist_ok=True)
    config.save_folder = out
    experiment = Experiment(
        task=task,
        algorithm_config=MappoConfig.get_from_yaml(),
        model_config=MlpConfig.get_from_yaml(),
        critic_model_config=MlpConfig.get_from_yaml(),
        seed=0,
        config=config,
    )
    experiment.run()
    return experiment


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=60_000)
    parser.add_argument("--targets", type=int, default=20)
    parser.add_argument("--copies", type=int, default=16)
    parser.add_argument("--out", default="runs/benchmarl_example")
    args = parser.parse_args()
    done = main(args.frames, args.targets, copies=args.copies, out=args.out)
    print(f"trained {done.total_frames} frames; last mean return {done.mean_return:.1f}")
