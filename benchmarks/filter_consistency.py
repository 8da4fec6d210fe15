"""Filter consistency as a measured property: ANEES (6 dof) over Monte Carlo episodes of greedy.

Run: ``.venv/bin/python benchmarks/filter_consistency.py [--episodes 5]``. For each
configuration (scenario + overrides) it plays decentralised ``greedy`` and averages every
target's NEES against the truth at every step (``ssa_marl.estimation.consistency``). Reported:
the ANEES over all steps, its median over steps, and the fraction of steps whose ANEES over
targets and episodes lies inside the 95 % chi-square bounds of a consistent filter (bounds for
N x episodes independent samples per step; steps are not independent of each other, so there is
no bound on the overall mean). NEES needs a positive-definite P: samples where it is not (right
after an ``R = 0`` fix) are left out and counted. The table in ``docs/performance.md`` is its
output (the seconds per configuration go to stderr); ``tests/test_docs_figures.py`` re-runs its
rows and holds the docs to them."""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

import ssa_marl
from ssa_marl.estimation.consistency import anees_bounds, nees
from ssa_marl.policies import make_policy
from ssa_marl.scenario import load_scenario

MASKING = "action_masking_study_corrected"
CONFIGURATIONS = {
    "action_masking_study (dissertation P0, Q, R = 0)": ("action_masking_study", {}),
    "corrected": (MASKING, {}),
    "corrected, truth with process noise": (MASKING, {"truth.process_noise": True}),
    "corrected, J2 truth, two-body filter": (MASKING, {"truth.propagator": "j2"}),
    "corrected, J2 truth and filter": (
        MASKING,
        {"truth.propagator": "j2", "filter.dynamics": "j2"},
    ),
    "corrected, J2 truth and filter, process noise": (
        MASKING,
        {"truth.propagator": "j2", "filter.dynamics": "j2", "truth.process_noise": True},
    ),
    "mixed_sensor_network (radar, optical)": ("mixed_sensor_network", {}),
    "mixed_sensor_network, process noise": ("mixed_sensor_network", {"truth.process_noise": True}),
    "tle_catalogue_study (SGP4 truth, J2 filter, WGS84)": ("tle_catalogue_study", {}),
}


def step_anees(scenario_name: str, overrides: dict, episodes: int) -> tuple[np.ndarray, float]:
    """``[episodes, T]`` ANEES over targets after every step (over the targets whose P is
    positive definite), and the fraction of (target, step) samples where it is not."""
    scenario = load_scenario(scenario_name, overrides)
    rows, undefined = [], []
    for seed in range(episodes):
        env = ssa_marl.parallel_env(scenario, catalogue_view=True)
        observations, infos = env.reset(seed=seed)
        policies = {agent: make_policy("greedy") for agent in env.agents}
        row = []
        while env.agents:
            actions = {
                a: p.act(observations[a]["observation"], observations[a]["action_mask"], infos[a])
                for a, p in policies.items()
            }
            observations, _, _, _, infos = env.step(actions)
            values = nees(env.world.estimates, env.world.covariances, env.world.truth)
            row.append(np.nanmean(values) if np.isfinite(values).any() else np.nan)
            undefined.append(np.isnan(values).mean())
        rows.append(row)
    return np.array(rows), float(np.mean(undefined))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=5)
    parser.add_argument("--only", action="append", choices=list(CONFIGURATIONS), metavar="LABEL",
                        help="one configuration (repeatable; default: all)")  # fmt: skip
    args = parser.parse_args()
    print("| configuration | ANEES | median over steps | steps inside 95 % bounds | P not PD |")
    print("| --- | ---: | ---: | ---: | ---: |")
    for label, (name, overrides) in CONFIGURATIONS.items():
        if args.only and label not in args.only:
            continue
        t0 = time.perf_counter()
        values, undefined = step_anees(name, overrides, args.episodes)
        count = load_scenario(name, overrides).targets.count
        low, high = anees_bounds(count * args.episodes)
        per_step = np.nanmean(values, axis=0)
        inside = np.mean((per_step > low) & (per_step < high))
        print(
            f"| {label} | {np.nanmean(values):.4g} | {np.nanmedian(per_step):.4g} | "
            f"{100 * inside:.0f} % | {100 * undefined:.1f} % |",
            flush=True,
        )
        print(f"{label}: {time.perf_counter() - t0:.0f} s", file=sys.stderr)


if __name__ == "__main__":
    main()
