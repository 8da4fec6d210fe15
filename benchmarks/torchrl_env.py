"""The native TorchRL env against the batched engine it wraps, and BenchMARL's MAPPO against the
SB3 recipe, in one run.

Run: ``.venv/bin/python benchmarks/torchrl_env.py [--quick]`` (needs the benchmarl extra). One
thread. Prints the tables of ``docs/performance.md``:

* environment steps per second (copies x steps) of :class:`~ssa_marl.torchrl.SSAEnv` with
  ``E`` copies (``env.rollout`` with the masked action spec's random actions: TorchRL's own
  loop, tensordicts and resets of the copies that end) and of the raw
  :class:`~ssa_marl.envs.vector.BatchedTaskers` (numpy arrays, random allowed actions,
  auto-reset), on the corrected masking study at N = 20 (M = 3), E in {1, 8, 64, 256}, the first
  reset untimed in both;
* training throughput (environment steps per second, updates included) of BenchMARL's MAPPO
  (16 copies, BenchMARL's own on-policy settings) and of the SB3 recipe (the
  default ``ssa-marl train``: MaskablePPO with the target-scoring network, decentralised, one
  copy), on the same scenario.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from ssa_marl.envs.engine import BatchedTaskers
from ssa_marl.torchrl import SSAEnv

SCENARIO = "action_masking_study_corrected"
N = 20
OVERRIDES = {"targets.count": N}


def engine_rate(e: int, steps: int) -> float:
    """The raw engine: ``steps`` batched steps of random allowed actions, auto-reset."""
    engine = BatchedTaskers(SCENARIO, e, OVERRIDES)
    engine.reset(list(range(e)))
    rng = np.random.default_rng(0)
    t0 = time.perf_counter()
    for _ in range(steps):
        scores = np.where(engine.masks, rng.random(engine.masks.shape), -1.0)
        engine.step(scores.argmax(axis=1))
    return e * steps / (time.perf_counter() - t0)


def torchrl_rate(e: int, steps: int) -> float:
    """``SSAEnv.rollout`` with the masked action spec's random actions (TorchRL resets copies)."""
    env = SSAEnv(SCENARIO, num_envs=e, overrides=OVERRIDES)
    td = env.reset()  # as the engine's: the first reset (the forecasts) is not timed
    t0 = time.perf_counter()
    env.rollout(steps, break_when_any_done=False, auto_reset=False, tensordict=td)
    return e * steps / (time.perf_counter() - t0)


def mappo_rate(frames: int) -> float:
    from ssa_marl.torchrl.train import BenchmarlConfig, train

    benchmarl_own = {
        "lr": 5e-5,
        "on_policy_collected_frames_per_batch": 6000,
        "on_policy_minibatch_size": 400,
        "on_policy_n_minibatch_iters": 45,
    }
    config = BenchmarlConfig(
        SCENARIO, "mappo", timesteps=frames, overrides=OVERRIDES, hyper=benchmarl_own
    )
    with tempfile.TemporaryDirectory() as out:
        result = train(config, Path(out) / "run")
    return result.env_steps / result.wall_time_s


def sb3_rate(steps: int) -> float:
    from ssa_marl.training.config import TrainConfig
    from ssa_marl.training.train import train

    config = TrainConfig(SCENARIO, "decentralised", timesteps=steps, overrides=OVERRIDES)
    with tempfile.TemporaryDirectory() as out:
        result = train(config, Path(out) / "run", progress=False)
    return result.env_steps / result.wall_time_s


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="small budgets (a smoke run)")
    args = parser.parse_args()
    torch.set_num_threads(1)
    copies = (1, 8) if args.quick else (1, 8, 64, 256)
    print(f"env steps per second, {SCENARIO} N = {N}, M = 3")
    print("| E | BatchedTaskers | SSAEnv.rollout | SSAEnv / engine |")
    print("| ---: | ---: | ---: | ---: |")
    for e in copies:
        steps = max(20, (600 if not args.quick else 40) // e**0.5)
        steps = int(steps)
        raw, tr = engine_rate(e, steps), torchrl_rate(e, steps)
        print(f"| {e} | {raw:,.0f} | {tr:,.0f} | {tr / raw:.2f} |")
    frames = 9_216 if args.quick else 46_080
    mappo, sb3 = mappo_rate(frames), sb3_rate(frames // (8 if args.quick else 4))
    print("\ntraining throughput (environment steps per second, updates included)")
    print(f"| BenchMARL MAPPO, 16 copies | {mappo:,.0f} |")
    print(f"| SB3 default recipe, 1 copy | {sb3:,.0f} |")
    print(f"| ratio | {mappo / sb3:.1f} |")


if __name__ == "__main__":
    main()
