"""Stored episodes of the dissertation scenarios, so that refactors keep their results.

``tests/sim/data/golden_episodes.npz`` holds, per case of :data:`CASES`:

* what must be equal on every machine (:data:`EXACT`): each step's executed actions, invalid
  requests, failed and duplicate taskings ``[T, M]``, the measured targets and the action
  masks after the step (bit-packed), and the integer metrics (counts);
* what may differ in its last bits between CPUs: the per-step time series of ``run_episode``,
  its real-valued metrics and the per-step sum and sum of squares of every agent's
  observation vector and of the global state (``tests/sim/test_golden.py`` states the tolerance).

The real-valued arrays were stored before the refactors of the seams; the exact ones were added
later from the same code (they record the decisions that the stored values were made with).
Regenerate the file only for a deliberate change of results:

    .venv/bin/python -m tests.sim.golden
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ssa_marl.experiments import run_episode
from ssa_marl.scenario import load_scenario

PATH = Path(__file__).parent / "data" / "golden_episodes.npz"
SMALL = {"targets.count": 20, "horizon_steps": 60}
CASES = {  # name: (scenario, overrides, policy, scheme, seed)
    "masking_greedy": ("action_masking_study", SMALL, "greedy", "decentralised", 3),
    "masking_random_dissertation": (
        "action_masking_study",
        {**SMALL, "filter.square_root": "dissertation"},
        "random",
        "decentralised",
        4,
    ),
    "masking_coordinated": ("action_masking_study", SMALL, "coordinated_greedy", "centralised", 5),
    "encoding_greedy": (
        "environment_encoding_study",
        {"horizon_steps": 120},
        "greedy",
        "decentralised",
        6,
    ),
    "encoding_random_dissertation": (
        "environment_encoding_study",
        {"horizon_steps": 120, "filter.square_root": "dissertation"},
        "random",
        "decentralised",
        7,
    ),
}
EXACT = ("actions", "invalid", "failed", "duplicate", "measured", "masks", "count_values")
"""Arrays (per case) that every machine must reproduce exactly: decisions, events, counts."""


def record(case: str) -> dict[str, np.ndarray]:
    """The arrays stored for ``case``, keyed ``<case>/<name>``."""
    name, overrides, policy, scheme, seed = CASES[case]
    scenario = load_scenario(name, overrides)
    observations: list[list[float]] = []
    steps: dict[str, list[np.ndarray]] = {k: [] for k in EXACT[:-1]}

    def on_step(env, actions) -> None:
        agents = env.agent_observations().astype(float)  # [M, D]
        state = env.state().astype(float)
        sums = [*agents.sum(axis=1), *(agents**2).sum(axis=1), state.sum(), (state**2).sum()]
        observations.append(sums)
        events = env.last_events
        steps["actions"].append(events.assignment)
        steps["invalid"].append(env.last_invalid)
        steps["failed"].append(events.failed)
        steps["duplicate"].append(events.duplicate)
        steps["measured"].append(np.packbits(events.measured))
        steps["masks"].append(np.packbits(env.mask))

    metrics, series = run_episode(scenario, policy, scheme, seed, on_step=on_step)
    out = {f"{case}/{k}": np.asarray(v, dtype=float) for k, v in series.items()}
    out[f"{case}/observations"] = np.asarray(observations)
    out.update({f"{case}/{k}": np.stack(v) for k, v in steps.items()})
    reals = sorted(k for k, v in metrics.items() if isinstance(v, float))
    counts = sorted(k for k, v in metrics.items() if isinstance(v, int))
    out[f"{case}/metric_names"] = np.array(reals)
    out[f"{case}/metrics"] = np.array([metrics[k] for k in reals])
    out[f"{case}/count_names"] = np.array(counts)
    out[f"{case}/count_values"] = np.array([metrics[k] for k in counts], dtype=np.int64)
    return out


if __name__ == "__main__":
    arrays = {}
    for case in CASES:
        arrays.update(record(case))
    np.savez_compressed(PATH, **arrays)
    print(f"{PATH}: {len(arrays)} arrays")
