"""Per-step cost of the world transition, against filterpy UKF objects in a Python loop.

Run: ``.venv/bin/python benchmarks/step_cost.py [--repeats 3]``. Prints one table (a column per
kernel: numpy, and numba with the fast extra); the figures in ``docs/performance.md`` come from
it. Each configuration runs a warm-up, then times
``--steps`` transitions with the max-trace rule of ``ssa-marl simulate`` (best of
``--repeats``). Memory is the size of the state arrays (``WorldState`` + UKF bank).
"""

from __future__ import annotations

import argparse
import importlib.util
import time

import numpy as np
from common import sites
from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter

from ssa_marl.cli import max_trace_visible_assignment
from ssa_marl.physics import kernels, propagate
from ssa_marl.scenario import load_scenario
from ssa_marl.sim.world import initial_world, transition


def scenario(targets: int, sensors: int, horizon_steps: int):
    overrides = {"targets.count": targets, "horizon_steps": horizon_steps}
    if sensors != 3:
        overrides["sensors.sites"] = sites(sensors)
    return load_scenario("action_masking_study", overrides)


def state_bytes(state) -> int:
    arrays = [v for v in vars(state).values() if isinstance(v, np.ndarray)]
    arrays += [v for v in vars(state.bank).values() if isinstance(v, np.ndarray)]
    return sum(a.nbytes for a in arrays)


def time_transition(targets: int, sensors: int, steps: int, repeats: int) -> tuple[float, int]:
    rng = np.random.default_rng(0)
    state = initial_world(scenario(targets, sensors, 3 + steps * repeats), rng)
    for _ in range(3):
        state, _ = transition(state, max_trace_visible_assignment(state), rng)
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(steps):
            state, _ = transition(state, max_trace_visible_assignment(state), rng)
        best = min(best, (time.perf_counter() - t0) / steps)
    return best, state_bytes(state)


def time_filterpy_loop(targets: int, steps: int, repeats: int) -> float:
    """Reference: one filterpy UnscentedKalmanFilter per target, stepped in a Python loop."""
    rng = np.random.default_rng(0)
    sc = scenario(targets, 3, 1)
    state = initial_world(sc, rng)
    f = sc.filter
    filters = []
    for i in range(targets):
        points = MerweScaledSigmaPoints(
            6, f.sigma_points.alpha, f.sigma_points.beta, f.sigma_points.kappa
        )
        ukf = UnscentedKalmanFilter(
            6, 6, sc.time_step_s, hx=lambda x: x, fx=propagate, points=points
        )
        ukf.x, ukf.P = state.bank.x[i].copy(), state.bank.P[i].copy()
        ukf.Q = np.diag(f.process_noise_diag)
        ukf.R = np.diag(f.measurement_noise_diag) + 1e-3 * np.eye(6)  # R = 0 breaks filterpy
        filters.append(ukf)
    truth = state.truth
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(steps):
            for i in rng.choice(targets, 3, replace=False):  # three sensors measure
                filters[i].update(truth[i])
            for ukf in filters:
                ukf.predict()
            truth = propagate(truth, sc.time_step_s)
        best = min(best, (time.perf_counter() - t0) / steps)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=30)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    names = ["numpy"] + (["numba"] if importlib.util.find_spec("numba") else [])

    print(f"{'N':>6} {'M':>3} " + " ".join(f"{k + ' ms/step':>15}" for k in names) + "  state MB")
    ours = {}
    for targets in (100, 1000, 10_000):
        for sensors in (3, 10):
            steps = max(3, args.steps * 100 // targets) if targets > 1000 else args.steps
            cells = []
            for name in names:
                kernels.set_kernel(name)
                seconds, size = time_transition(targets, sensors, steps, args.repeats)
                ours[targets, sensors, name] = seconds
                cells.append(f"{seconds * 1e3:15.3f}")
            print(f"{targets:6d} {sensors:3d} " + " ".join(cells) + f"  {size / 1e6:8.2f}")
    kernels.set_kernel("numpy")
    ref = time_filterpy_loop(100, max(3, args.steps // 5), args.repeats)
    print(f"filterpy UnscentedKalmanFilter loop, N=100, M=3: {ref * 1e3:.1f} ms/step")
    for name in names:
        ratio = ref / ours[100, 3, name]
        print(f"ratio filterpy loop / ssa_marl transition ({name}) at N=100, M=3: {ratio:.0f}x")


if __name__ == "__main__":
    main()
