"""The target-scoring network's critic, forward and backward, for each ``--critic``, in one run.

Run: ``.venv/bin/python benchmarks/critic_cost.py`` (``--task``, ``--batch``, ``--repeats``).
On a task's scenario it times one PPO minibatch of agent samples (default: the ``256 M`` of
``scripts/benchmark_learned.py``'s decentralised recipes) through ``forward_critic`` and back,
with the benchmark recipes' layers ([64, 64]) and one torch thread: the local critic, the
state critic (every sensor's view of every target encoded) and the pooled state critic. The
figures in ``docs/training.md`` come from it.
"""

from __future__ import annotations

import argparse
import time

import torch

from ssa_marl.envs.observations import ObservationBuilder
from ssa_marl.experiments.tasks import TASKS
from ssa_marl.training.extractors import TargetScoringExtractor
from ssa_marl.training.layouts import CRITICS, appends_state, layout_spec


def seconds_per_minibatch(task: str, critic: str, batch: int | None, repeats: int) -> float:
    """The median wall time of ``forward_critic`` and its backward pass on one minibatch."""
    scenario = TASKS[task].load()
    n, m = scenario.num_targets, scenario.num_sensors
    builder = ObservationBuilder(scenario.observation, n, m)
    spec = layout_spec(scenario.observation, m, "agent", False, critic)
    torch.manual_seed(0)
    net = TargetScoringExtractor(spec, [64, 64], [64, 64], torch.nn.Tanh)
    size = builder.agent_size + (builder.state_size if appends_state(critic) else 0)
    x = torch.randn(batch or 256 * m, size)
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        net.forward_critic(x).sum().backward()
        times.append(time.perf_counter() - start)
    return sorted(times)[len(times) // 2]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="catalogue-v1")
    parser.add_argument("--batch", type=int, default=None, help="agent samples (default 256 M)")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    torch.set_num_threads(1)
    results = {c: seconds_per_minibatch(args.task, c, args.batch, args.repeats) for c in CRITICS}
    print(f"{args.task}: one minibatch through the critic, forward and backward (median)")
    print("| --critic | s | / local |")
    print("|---|---:|---:|")
    for critic, seconds in results.items():
        print(f"| {critic} | {seconds:.3g} | {seconds / results['local']:.3g} |")


if __name__ == "__main__":
    main()
