"""Stored episodes of the dissertation scenarios, so that refactors keep them bit-identical.

``tests/data/golden_episodes.npz`` holds, per case of :data:`CASES`, the per-step time series
and metrics of ``run_episode`` and the per-step sum and sum of squares of every agent's
observation vector. Regenerate it only for a deliberate change of results:

    .venv/bin/python tests/golden.py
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


def record(case: str) -> dict[str, np.ndarray]:
    """The arrays stored for ``case``, keyed ``<case>/<name>``."""
    name, overrides, policy, scheme, seed = CASES[case]
    scenario = load_scenario(name, overrides)
    observations: list[np.ndarray] = []

    def on_step(env, _actions) -> None:
        agents = env.agent_observations().astype(float)  # [M, D]
        state = env.state().astype(float)
        sums = [*agents.sum(axis=1), *(agents**2).sum(axis=1), state.sum(), (state**2).sum()]
        observations.append(sums)

    metrics, series = run_episode(scenario, policy, scheme, seed, on_step=on_step)
    out = {f"{case}/{k}": np.asarray(v, dtype=float) for k, v in series.items()}
    out[f"{case}/observations"] = np.asarray(observations)
    keys = sorted(k for k, v in metrics.items() if v is not None)
    out[f"{case}/metric_names"] = np.array(keys)
    out[f"{case}/metrics"] = np.array([float(metrics[k]) for k in keys])
    return out


if __name__ == "__main__":
    arrays = {}
    for case in CASES:
        arrays.update(record(case))
    np.savez_compressed(PATH, **arrays)
    print(f"{PATH}: {len(arrays)} arrays")
