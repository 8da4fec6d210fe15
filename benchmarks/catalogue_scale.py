"""The public catalogue at scale: reset, step and memory of ``public_catalogue_study`` (17 sites,
every constraint on) at N = 100, 1,000 and the whole catalogue (6,172), numpy and numba.

Run: ``.venv/bin/python benchmarks/catalogue_scale.py [--steps K] [--sizes 100,1000,6172]``. Each
configuration runs in a fresh process (its peak memory is that process's maximum resident set):
the first reset (the catalogue's SGP4 check and the scenario's validation included), a second
reset, and ``K`` steps of random allowed tasking (the mean step). Prints the table of
``docs/performance.md``.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time


def one(n: int, kernel: str, steps: int) -> dict:
    import numpy as np

    import ssa_marl
    from ssa_marl.physics.kernels import set_kernel

    set_kernel(kernel)
    t0 = time.perf_counter()
    env = ssa_marl.parallel_env("public_catalogue_study", overrides={"targets.count": n})
    observations, _ = env.reset(seed=0)
    first = time.perf_counter() - t0
    t0 = time.perf_counter()
    observations, _ = env.reset(seed=1)
    again = time.perf_counter() - t0
    rng = np.random.default_rng(0)
    t0 = time.perf_counter()
    for _ in range(steps):
        actions = {
            a: int(rng.choice(np.flatnonzero(o["action_mask"]))) for a, o in observations.items()
        }
        observations, *_ = env.step(actions)
    step = (time.perf_counter() - t0) / steps
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20  # KiB -> GiB
    return {
        "n": n,
        "kernel": kernel,
        "first_reset_s": first,
        "reset_s": again,
        "step_ms": 1000 * step,
        "peak_gib": peak,
        "episode_s": again + 288 * step,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=10)
    parser.add_argument("--sizes", default="100,1000,6172")
    parser.add_argument("--one", nargs=2, metavar=("N", "KERNEL"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one:
        print(json.dumps(one(int(args.one[0]), args.one[1], args.steps)))
        return
    print("| N | kernel | first reset (s) | reset (s) | step (ms) | 288-step episode (s) "
          "| peak memory (GiB) |")  # fmt: skip
    print("| ---: | --- | ---: | ---: | ---: | ---: | ---: |")
    for n in (int(s) for s in args.sizes.split(",")):
        for kernel in ("numpy", "numba"):
            out = subprocess.run([sys.executable, __file__, "--one", str(n), kernel,
                                  "--steps", str(args.steps)], capture_output=True, text=True,
                                 check=True)  # fmt: skip
            r = json.loads(out.stdout.strip().splitlines()[-1])
            print(
                f"| {n:,} | {kernel} | {r['first_reset_s']:.1f} | {r['reset_s']:.1f} | "
                f"{r['step_ms']:.0f} | {r['episode_s']:.0f} | {r['peak_gib']:.2f} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
