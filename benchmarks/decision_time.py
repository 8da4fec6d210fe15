"""Decision time per step of tasking policies on a benchmark task, in one run.

Each policy plays the same episodes (the task's evaluation seeds); the time of every step's
decision is summed: the policy's own observations where it has them
(``ObservationBuilder.build``, a trained model's forecast features, say) and its
``Team.decide`` (every sensor's action, a planner's lookahead included). The world's step is
not counted. Prints the median per-step time of each policy and its ratio to the slowest.

    .venv/bin/python benchmarks/decision_time.py --task masking-v1 \
        --policies greedy,assignment,rollout,sb3:zoo/masking100_bc --episodes 2
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from ssa_marl.experiments import episodes
from ssa_marl.experiments.tasks import TASKS


def decision_times(task: str, policy: str, scheme: str, episode_count: int) -> np.ndarray:
    """Seconds per step spent deciding (the policy's own observations + ``Team.decide``),
    every step of ``episode_count`` episodes."""
    spent: list[float] = []

    class TimedTeam(episodes.Team):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            if self.builder is not None:  # the policy's own observations: part of deciding
                build = self.builder.build

                def timed_build(*a, **k):
                    start = time.perf_counter()
                    out = build(*a, **k)
                    spent.append(time.perf_counter() - start)
                    return out

                self.builder.build = timed_build  # type: ignore[method-assign]

        def decide(self, *args, **kwargs):
            start = time.perf_counter()
            out = super().decide(*args, **kwargs)
            spent.append(time.perf_counter() - start)
            return out

    spec = TASKS[task]
    scenario = spec.load()
    original, episodes.Team = episodes.Team, TimedTeam
    per_step = []
    try:
        for k in range(episode_count):
            spent.clear()
            episodes.run_episode(scenario, policy, scheme, spec.seed + k)
            per_step.append(np.array(spent).reshape(scenario.horizon_steps, -1).sum(axis=1))
    finally:
        episodes.Team = original
    return np.concatenate(per_step)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="masking-v1")
    parser.add_argument("--policies", default="greedy,assignment,rollout,sb3:zoo/masking100_bc")
    parser.add_argument("--scheme", default="centralised")
    parser.add_argument("--episodes", type=int, default=2)
    args = parser.parse_args()
    results = {p: decision_times(args.task, p, args.scheme, args.episodes)
               for p in args.policies.split(",")}  # fmt: skip
    slowest = max(float(np.median(t)) for t in results.values())
    print(f"{args.task}, {args.scheme}, {args.episodes} episodes: decision time per step")
    print("| policy | median ms | mean ms | slowest / this |")
    print("|---|---:|---:|---:|")
    for policy, times in results.items():
        median = float(np.median(times))
        print(
            f"| {policy} | {median * 1e3:.3g} | {times.mean() * 1e3:.3g} | {slowest / median:.3g} |"
        )


if __name__ == "__main__":
    main()
