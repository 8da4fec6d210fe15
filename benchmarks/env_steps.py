"""Parallel-env steps per second, all dict plumbing included, random masked actions.

Run: ``.venv/bin/python benchmarks/env_steps.py [--kernel numba]``. The figures in
``docs/performance.md`` come from it. "Ch. 5 observation" = the features, scaling and mask
layers of the environment encoding study (Table 5.1), applied to the masking study's catalogue
where named so.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from common import sites

import ssa_marl
from ssa_marl.physics import kernels
from ssa_marl.scenario import load_scenario

CH5 = load_scenario("environment_encoding_study")
CH5_SETTINGS = {
    "observation": CH5.observation.model_dump(mode="json"),
    "masks": CH5.masks.model_dump(mode="json"),
    "reward": CH5.reward.model_dump(mode="json"),
    "custody_threshold_km2": 4000.0,
    "filter.measurement_noise_diag": list(CH5.filter.measurement_noise_diag),
}


CONFIGS = [
    ("action_masking_study (Ch. 3 observation)", "action_masking_study", {}),
    ("action_masking_study, Ch. 5 observation", "action_masking_study", CH5_SETTINGS),
    ("environment_encoding_study (N=10, M=1)", "environment_encoding_study", {}),
    (
        "N=1000, M=10, Ch. 5 observation",
        "action_masking_study",
        {**CH5_SETTINGS, "targets.count": 1000, "sensors.sites": sites(10)},
    ),
]


def steps_per_second(
    name: str, overrides: dict, steps: int, repeats: int
) -> tuple[float, int, int]:
    env = ssa_marl.parallel_env(name, overrides={**overrides, "horizon_steps": steps + 1})
    rng = np.random.default_rng(0)
    best = 0.0
    for r in range(repeats):
        observations, _ = env.reset(seed=r)
        t0 = time.perf_counter()
        for _ in range(steps):
            actions = {
                a: int(rng.choice(np.flatnonzero(observations[a]["action_mask"])))
                for a in env.agents
            }
            observations, *_ = env.step(actions)
        best = max(best, steps / (time.perf_counter() - t0))
    return best, env.num_targets, env.num_sensors


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--kernel", choices=kernels.KERNELS, default="numpy")
    args = parser.parse_args()
    kernels.set_kernel(args.kernel)
    print(f"{'configuration':45s} {'N':>5} {'M':>3} {'steps/s':>9} {'us/(N*M)':>9}")
    for label, name, overrides in CONFIGS:
        steps = args.steps if "1000" not in label else max(10, args.steps // 10)
        rate, n, m = steps_per_second(name, overrides, steps, args.repeats)
        print(f"{label:45s} {n:5d} {m:3d} {rate:9.0f} {1e6 / rate / (n * m):9.2f}")


if __name__ == "__main__":
    main()
