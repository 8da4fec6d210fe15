"""Environment steps per second while training, beside the raw environment in the same run.

Run: ``.venv/bin/python benchmarks/train_throughput.py``. For PPO and MaskablePPO in both schemes
on ``action_masking_study_corrected`` (N = 100, M = 3) with 1 and 2 copies, it times
``model.learn`` with our default hyper-parameters (updates included) and, in the same run, the
vector env of the same configuration stepped with random masked actions, and the bare parallel
env. One torch thread; the figures in ``docs/performance.md`` come from it.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

import ssa_marl
from ssa_marl.scenario import load_scenario
from ssa_marl.training import make_vec_env
from ssa_marl.training.config import TrainConfig
from ssa_marl.training.models import algorithm_class, build_model

SCENARIO = "action_masking_study_corrected"


def raw_parallel_env(steps: int) -> float:
    env = ssa_marl.parallel_env(SCENARIO)
    rng = np.random.default_rng(0)
    observations, _ = env.reset(seed=0)
    t0 = time.perf_counter()
    for _ in range(steps):
        if not env.agents:
            observations, _ = env.reset()
        actions = {
            a: int(rng.choice(np.flatnonzero(observations[a]["action_mask"]))) for a in env.agents
        }
        observations, *_ = env.step(actions)
    return steps / (time.perf_counter() - t0)


def raw_vec_env(scheme: str, num_envs: int, steps: int) -> float:
    vec = make_vec_env(SCENARIO, scheme=scheme, num_envs=num_envs)
    vec.reset()
    rng = np.random.default_rng(0)
    per_step = num_envs  # environment steps per vec step
    t0 = time.perf_counter()
    for _ in range(steps // per_step):
        masks = np.stack(vec.env_method("action_masks")).reshape(vec.num_envs, -1, 101)
        actions = np.array([[rng.choice(np.flatnonzero(m)) for m in entry] for entry in masks])
        vec.step(actions.squeeze(1) if scheme == "decentralised" else actions)
    rate = (steps // per_step) * per_step / (time.perf_counter() - t0)
    vec.close()
    return rate


def training(algo: str, scheme: str, num_envs: int, steps: int) -> float:
    config = TrainConfig(SCENARIO, scheme, algo=algo, num_envs=num_envs, timesteps=steps)
    vec = make_vec_env(SCENARIO, scheme=scheme, num_envs=num_envs)
    model = build_model(config, vec, 0, load_scenario(SCENARIO))
    entries = 3 if scheme == "decentralised" else 1
    t0 = time.perf_counter()
    model.learn(total_timesteps=steps * entries)
    rate = model.num_timesteps / entries / (time.perf_counter() - t0)
    vec.close()
    return rate


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=4096, help="environment steps per timing")
    args = parser.parse_args()
    torch.set_num_threads(1)
    algorithm_class("maskable_ppo")  # import outside the timings
    bare = raw_parallel_env(args.steps // 2)
    print(f"bare parallel env: {bare:.0f} env steps/s")
    header = ("algorithm", "scheme", "num_envs", "raw vec", "training", "ratio")
    print("{:14s} {:14s} {:>6} {:>8} {:>9} {:>6}".format(*header))
    for num_envs in (1, 2):
        for scheme in ("centralised", "decentralised"):
            raw = raw_vec_env(scheme, num_envs, args.steps // 2)
            for algo in ("ppo", "maskable_ppo"):
                rate = training(algo, scheme, num_envs, args.steps)
                print(
                    f"{algo:14s} {scheme:14s} {num_envs:8d} {raw:8.0f} {rate:9.0f} {rate / raw:.2f}"
                )


if __name__ == "__main__":
    main()
