"""The single environment's step at N = 100, M = 3 (the corrected action masking study), with
the numpy and the numba kernels, in one run, and where its time goes.

Run: ``.venv/bin/python benchmarks/single_step.py [--steps 200] [--rounds 10]`` (the numba
rows need the fast extra). One thread. Times ``env.step`` of ``ssa_marl.parallel_env`` alone
(random allowed actions are chosen outside the timer): ``--rounds`` rounds of ``--steps`` steps
per kernel, the kernels alternating round by round so that both see the same machine; prints
the best and the median round. Then one profile per kernel: the time inside each stage of the
transition (tasking, measurement and update, truth, prediction, refresh) and of the env
(observations, rewards), and the ratio to the dissertation's code (about 1.2 s per step of its
bare env on this machine, ``docs/performance.md``).
"""

from __future__ import annotations

import os

for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")  # one core: no BLAS threads spinning on the other

import argparse  # noqa: E402
import time  # noqa: E402
from collections import defaultdict  # noqa: E402

import numpy as np  # noqa: E402

import ssa_marl  # noqa: E402
import ssa_marl.envs.parallel as env_module  # noqa: E402
import ssa_marl.sim.world as world_module  # noqa: E402
from ssa_marl.estimation.ukf import UKFBank  # noqa: E402
from ssa_marl.physics import kernels  # noqa: E402

SCENARIO = "action_masking_study_corrected"
DISSERTATION_STEP_S = 1.2
STAGES = [
    (world_module, "_tasking", "tasking"),
    (world_module, "_measure_and_update", "measurement + update"),
    (world_module, "information_gain_nats", "information gain"),
    (world_module, "_propagate_truth", "truth propagation"),
    (UKFBank, "predict", "prediction (sigma points)"),
    (world_module, "_refresh", "refresh (visibility, custody)"),
    (world_module, "step_world", "world transition, in all"),
    (env_module.SSAParallelEnv, "_observe", "observations, masks, infos"),
    (env_module, "step_rewards", "rewards"),
]


def available() -> list[str]:
    try:
        import numba  # noqa: F401
    except ImportError:
        return ["numpy"]
    return list(kernels.KERNELS)


class Stepper:
    """One env per kernel, stepped in rounds with random allowed actions."""

    def __init__(self, kernel: str, horizon: int) -> None:
        self.kernel = kernel
        kernels.set_kernel(kernel)
        self.env = ssa_marl.parallel_env(SCENARIO, horizon_steps=horizon)
        self.obs, _ = self.env.reset(seed=0)
        self.rng = np.random.default_rng(0)

    def round(self, steps: int) -> float:
        """Seconds per ``env.step``, the choice of actions not counted."""
        kernels.set_kernel(self.kernel)
        spent = 0.0
        for _ in range(steps):
            actions = {
                a: int(self.rng.choice(np.flatnonzero(self.obs[a]["action_mask"])))
                for a in self.env.agents
            }
            t0 = time.perf_counter()
            self.obs, *_ = self.env.step(actions)
            spent += time.perf_counter() - t0
        return spent / steps


def profile(stepper: Stepper, steps: int) -> dict[str, float]:
    """Seconds per step inside each stage (wrappers timing the stage functions)."""
    spent: dict[str, float] = defaultdict(float)
    originals = []
    for owner, name, label in STAGES:
        fn = getattr(owner, name)
        originals.append((owner, name, fn))

        def timed(*args, _fn=fn, _label=label, **kwargs):
            t0 = time.perf_counter()
            try:
                return _fn(*args, **kwargs)
            finally:
                spent[_label] += time.perf_counter() - t0

        setattr(owner, name, timed)
    try:
        total = stepper.round(steps)
    finally:
        for owner, name, fn in originals:
            setattr(owner, name, fn)
    return {"env.step": total, **{k: v / steps for k, v in spent.items()}}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--rounds", type=int, default=10)
    args = parser.parse_args()
    names = available()
    horizon = args.steps * (args.rounds + 3) + 1
    steppers = [Stepper(k, horizon) for k in names]
    for s in steppers:  # warm-up (and the numba kernels' loading)
        s.round(args.steps)
    times: dict[str, list[float]] = {k: [] for k in names}
    for _ in range(args.rounds):
        for s in steppers:
            times[s.kernel].append(s.round(args.steps))
    print(f"env.step, {SCENARIO} (N = 100, M = 3), {args.rounds} rounds of {args.steps} steps")
    print("| kernel | best (ms) | median (ms) | x dissertation (1.2 s) |")
    print("|---|---:|---:|---:|")
    for k in names:
        best, median = min(times[k]), float(np.median(times[k]))
        print(
            f"| {k} | {best * 1e3:.3f} | {median * 1e3:.3f} | {DISSERTATION_STEP_S / median:,.0f} |"
        )
    if len(names) == 2:
        ratio = np.median(times["numpy"]) / np.median(times["numba"])
        print(f"numba / numpy speed-up (medians): {ratio:.2f}")
    print()
    profiles = {s.kernel: profile(s, args.steps) for s in steppers}
    print("| stage (us per step) | " + " | ".join(names) + " |")
    print("|---|" + "---:|" * len(names))
    for label in ["env.step"] + [label for *_, label in STAGES]:
        cells = " | ".join(f"{profiles[k].get(label, 0.0) * 1e6:.0f}" for k in names)
        print(f"| {label} | {cells} |")
    kernels.set_kernel("numpy")


if __name__ == "__main__":
    main()
