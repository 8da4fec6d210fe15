"""Train the benchmark's learned policies from scratch on its tasks, then rank them beside the
planners with ``ssa-marl benchmark`` (the reference results of ``docs/benchmark.md``).

For each task and recipe, ``ssa-marl train`` (:func:`ssa_marl.training.train.train`, or
BenchMARL's for ``mappo`` and ``ippo``) on the task's scenario into ``OUT/<task>/<recipe>``:
training's episodes use the seeds 0, 1, ..., never the task's evaluation seeds ``10000 + k``.
Then one ``ssa-marl benchmark`` of the planners and every trained model (deterministic) on the
task and, with ``--splits``, its held-out splits (zero-shot) into ``OUT/benchmark``. Every step
resumes, so re-running after an interruption is cheap; ``--jobs N`` trains ``N`` recipes at once
(a process each).

    .venv/bin/python scripts/benchmark_learned.py --tasks coordination-v1 --timesteps 100000
    .venv/bin/python scripts/benchmark_learned.py --tasks all --recipes shared_ppo,conflict_free

The recipes:

* ``shared_ppo``: one target-scoring policy shared by the sensors (decentralised; its
  minibatches hold ``256 M`` agent samples, the ``256`` steps of a centralised minibatch);
* ``ctde``: the same with a critic on the global state (``--critic state``);
* ``ctde_pooled``: that critic on the state pooled over the sensors (``--critic pooled_state``:
  ``M`` times cheaper, for the many sensors of ``catalogue-v1``);
* ``centralised_ppo``: the target-scoring network over the state, independent per-sensor heads;
* ``conflict_free``: the same network with the conflict-free head (``--net autoregressive``);
* ``conflict_free_bc``: that head cloned from ``assignment`` first (``--pretrain assignment``);
* ``mappo``, ``ippo``: BenchMARL's (the ``benchmarl`` extra).

A task may train on another reward than its scenario's (:data:`TRAINING_OVERRIDES`): the
coordination study's default reward (a sigmoid of the mean trace centred at 100 km²) barely
changes between good and bad taskings at traces below 1 km²; centred at 0.5 km² it follows the
task's metric, the time-averaged mean trace.
"""

from __future__ import annotations

import argparse
import multiprocessing
import shlex
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

from ssa_marl.experiments.benchmark import benchmark
from ssa_marl.experiments.tasks import TASKS

REPO = Path(__file__).resolve().parents[1]
PLANNERS = ["random", "greedy", "coordinated_greedy", "forecast_greedy", "assignment"]

RECIPES: dict[str, dict[str, Any]] = {
    "shared_ppo": {"scheme": "decentralised", "net": "target_scoring"},
    "ctde": {"scheme": "decentralised", "net": "target_scoring", "critic": "state"},
    "ctde_pooled": {"scheme": "decentralised", "net": "target_scoring",
                    "critic": "pooled_state"},
    "centralised_ppo": {"scheme": "centralised", "net": "target_scoring"},
    "conflict_free": {"scheme": "centralised", "net": "autoregressive"},
    "conflict_free_bc": {"scheme": "centralised", "net": "autoregressive",
                         "pretrain": "assignment"},
    "mappo": {"framework": "benchmarl", "algo": "mappo"},
    "ippo": {"framework": "benchmarl", "algo": "ippo"},
}  # fmt: skip
"""The recipes by name: ``ssa-marl train`` settings."""

TRAINING_OVERRIDES: dict[str, dict[str, Any]] = {
    "coordination-v1": {
        "reward.components": [{"name": "mean_trace_sigmoid", "x0": 0.5, "k": -4.0}]
    },
}
"""Scenario keys a task's training sets on top of the task's own (never its evaluation)."""


def command(task: str, recipe: str, timesteps: int, out: Path, demos: int = 14_400) -> list[str]:
    """The ``ssa-marl train`` command line of ``recipe`` on ``task``."""
    spec, info = TASKS[task], RECIPES[recipe]
    overrides = {**spec.overrides, **TRAINING_OVERRIDES.get(task, {})}
    args = ["ssa-marl", "train", spec.scenario, "--timesteps", str(timesteps), "--out", str(out)]
    for key, value in overrides.items():
        args += ["--set", f"{key}={value!r}".replace("'", '"')]
    if info.get("framework") == "benchmarl":
        return [*args, "--framework", "benchmarl", "--algo", info["algo"]]
    args += ["--scheme", info["scheme"], "--net", info["net"]]
    if info["scheme"] == "decentralised":  # M agent samples per step: minibatches M times as
        sensors = spec.load().num_sensors  # large, so an update costs what a centralised one does
        args += ["--hyper", f"batch_size={256 * sensors}"]
    if "critic" in info:
        args += ["--critic", info["critic"]]
    if "pretrain" in info:
        args += ["--pretrain", info["pretrain"], "--pretrain-steps", str(demos)]
    return args


def train_one(task: str, recipe: str, timesteps: int, out: Path, demos: int) -> str:
    """Train (or resume) one recipe on one task; returns its policy spec."""
    from ssa_marl.cli import main as cli

    args = command(task, recipe, timesteps, out, demos)
    resume = ["--resume"] if (out / "train.yaml").exists() else []
    print("$", shlex.join(args))
    code = cli([*args[1:], *resume, "--quiet"])
    if code != 0:
        raise SystemExit(f"{recipe} on {task}: ssa-marl train exited {code}")
    framework = RECIPES[recipe].get("framework", "sb3")
    return f"{framework}:{out}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", default="coordination-v1", help="comma-separated, or all")
    parser.add_argument("--recipes", default="shared_ppo,ctde,centralised_ppo,conflict_free,"
                        "conflict_free_bc", help="comma-separated names of RECIPES")  # fmt: skip
    parser.add_argument("--timesteps", type=int, default=100_000)
    parser.add_argument("--pretrain-steps", type=int, default=14_400,
                        help="environment steps of the teacher's demonstrations")  # fmt: skip
    parser.add_argument("--episodes", type=int, default=30)
    parser.add_argument("--splits", action="store_true", help="also the held-out splits")
    parser.add_argument("--extra-policies", default="", help="more specs for the benchmark")
    parser.add_argument(
        "--jobs", type=int, default=1, help="recipes trained at once, each in its own process"
    )
    parser.add_argument("--out", type=Path, default=REPO / "runs" / "benchmark_learned")
    args = parser.parse_args()
    tasks = list(TASKS) if args.tasks == "all" else args.tasks.split(",")
    recipes = args.recipes.split(",")
    unknown = [r for r in recipes if r not in RECIPES] + [t for t in tasks if t not in TASKS]
    if unknown:
        parser.error(f"unknown recipe or task: {', '.join(unknown)}")
    if args.jobs < 1:
        parser.error(f"--jobs must be >= 1, got {args.jobs}")
    for task in tasks:
        jobs = [
            (task, r, args.timesteps, args.out / task / r, args.pretrain_steps) for r in recipes
        ]
        if args.jobs == 1:
            trained = [train_one(*job) for job in jobs]
        else:  # one process per run: each trains with its own torch and its own world
            context = multiprocessing.get_context("spawn")
            with ProcessPoolExecutor(args.jobs, mp_context=context) as pool:
                trained = list(pool.map(train_one, *zip(*jobs, strict=True)))
        extra = [p for p in args.extra_policies.split(",") if p]
        result = benchmark([task], [*PLANNERS, *extra, *trained], args.episodes,
                           args.out / "benchmark", splits=args.splits, batch=5,
                           command=["scripts/benchmark_learned.py"])  # fmt: skip
        print(result["leaderboard"].read_text())


if __name__ == "__main__":
    main()
