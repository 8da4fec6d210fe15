"""What each backend costs: ``compare`` episodes per second and sweep trials per hour, local
processes against Ray on the same cores, and Ray's own per-task and start-up overhead.

Run: ``.venv/bin/python benchmarks/scaling.py`` (needs the train and ray extras). Prints the
tables of ``docs/scaling.md``:

* Ray start-up (``ray.init`` of a local instance) and the round trip of an empty task;
* ``compare`` of greedy on ``action_masking_study_corrected`` (N = 100, M = 3, 288 steps) and on
  ``environment_encoding_study_corrected`` at N = 10 (M = 1, 200 steps, a cheap episode where
  the overhead shows), ``--backend local`` and ``--backend ray`` with the same ``--workers``, in
  one run; Ray's time is measured with the instance already started (one instance serves a
  whole run) and its start-up is reported apart;
* a sweep of four 2,000-step trials (``tiny``, no validation) on each backend: trials per hour;
* a measured slice of the Chapter 6 grid (one ``dissertation_ch6`` trial at N = 10, T = 200,
  ``--steps`` environment steps) extrapolated to the full 1,440 trials x 80,000 steps.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import ray
import torch

from ssa_marl.experiments import compare
from ssa_marl.experiments.backends import ray_session, run_jobs
from ssa_marl.scenario import load_scenario
from ssa_marl.training.sweep import sweep
from ssa_marl.training.sweep_runner import run_trial
from ssa_marl.training.sweep_spec import read_sweep, trials


def _nothing(x: int) -> int:
    return x


def ray_overheads(workers: int, tasks: int = 200) -> tuple[float, float]:
    """(seconds to start a local instance, milliseconds per empty task, pipelined)."""
    t0 = time.perf_counter()
    ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
    start = time.perf_counter() - t0
    list(run_jobs(_nothing, [(i,) for i in range(20)], backend="ray"))  # warm the workers
    t0 = time.perf_counter()
    list(run_jobs(_nothing, [(i,) for i in range(tasks)], backend="ray"))
    return start, (time.perf_counter() - t0) / tasks * 1e3


def compare_rate(scenario, episodes: int, workers: int, backend: str) -> float:
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        compare(scenario, ["greedy"], ["decentralised"], episodes, 0, Path(out),
                workers=workers, backend=backend, progress=False)  # fmt: skip
        return episodes / (time.perf_counter() - t0)


def sweep_rate(workers: int, backend: str) -> float:
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        result = sweep(
            "tiny", out, backend=backend, workers=workers, validate=False, progress=False
        )
        return result["trials"] / (time.perf_counter() - t0) * 3600


def ch6_slice(steps: int) -> tuple[float, float]:
    """(environment steps per second of one Chapter 6 trial, hours for the whole grid on one
    core)."""
    spec = read_sweep("dissertation_ch6")
    every = trials(spec)
    trial = next(t for t in every if t.params["set.targets.count"] == 10
                 and t.params["set.horizon_steps"] == 200)  # fmt: skip
    fields = {**trial.fields, "timesteps": steps}
    with tempfile.TemporaryDirectory() as out:
        result = run_trial(fields, str(Path(out) / "t"))
    rate = result["env_steps"] / result["wall_time_s"]
    total = len(every) * spec["train"]["timesteps"]
    return rate, total / rate / 3600


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--episodes", type=int, default=40)
    parser.add_argument("--steps", type=int, default=8000, help="steps of the Ch. 6 slice")
    args = parser.parse_args()
    torch.set_num_threads(1)
    cases = {
        "masking N=100 M=3": load_scenario("action_masking_study_corrected"),
        "encoding N=10 M=1": load_scenario("environment_encoding_study_corrected"),
    }
    local = {
        name: compare_rate(s, args.episodes, args.workers, "local") for name, s in cases.items()
    }
    local_sweep = sweep_rate(args.workers, "local")
    start, task_ms = ray_overheads(args.workers)
    with ray_session():  # the instance started above serves every Ray timing
        distributed = {
            name: compare_rate(s, args.episodes, args.workers, "ray") for name, s in cases.items()
        }
        ray_sweep = sweep_rate(args.workers, "ray")
    ray.shutdown()
    print(f"Ray: local instance started in {start:.1f} s; an empty task costs {task_ms:.2f} ms")
    print(f"| compare (greedy, {args.episodes} episodes, {args.workers} workers) | local "
          "episodes/s | ray episodes/s | ray / local |")  # fmt: skip
    print("|---|---:|---:|---:|")
    for name in cases:
        print(f"| {name} | {local[name]:.2f} | {distributed[name]:.2f} | "
              f"{distributed[name] / local[name]:.2f} |")  # fmt: skip
    print(f"| sweep `tiny` (4 trials x 2,000 steps), trials/hour | {local_sweep:.0f} | "
          f"{ray_sweep:.0f} | {ray_sweep / local_sweep:.2f} |")  # fmt: skip
    rate, hours = ch6_slice(args.steps)
    print(
        f"Chapter 6 slice: {rate:.0f} env steps/s per trial (N = 10, T = 200, "
        f"{args.steps} steps); the 1,440-trial grid: {hours:.0f} core-hours "
        f"({hours / args.workers:.0f} h on {args.workers} cores)"
    )


if __name__ == "__main__":
    main()
