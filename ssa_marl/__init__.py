"""ssa_marl: multi-agent RL environments for space-situational-awareness sensor tasking.

>>> import ssa_marl
>>> env = ssa_marl.parallel_env("action_masking_study", **{"targets.count": 20})
>>> observations, infos = env.reset(seed=0)
>>> env.agents
['sensor_0', 'sensor_1', 'sensor_2']
>>> observations["sensor_0"]["action_mask"].shape
(21,)

The environment names are imported lazily, so ``import ssa_marl.physics`` (or
``ssa_marl.estimation``) loads no RL library. After ``import ssa_marl``,
``gymnasium.make("ssa_marl/CentralisedTasker-v0", scenario=..., overrides={...})`` builds the
centralised tasker.
"""

from __future__ import annotations

import importlib
from typing import Any

from ssa_marl import _registration
from ssa_marl.scenario import Scenario, ScenarioError, load_scenario

__version__ = "0.4.0"

_LAZY = {
    "SSAParallelEnv": "ssa_marl.environment",
    "env": "ssa_marl.environment",
    "parallel_env": "ssa_marl.environment",
    "CentralisedTasker": "ssa_marl.tasker",
    "centralised_tasker": "ssa_marl.tasker",
    "vector_env": "ssa_marl.training.vec_env",  # the train extra (Stable-Baselines3)
}
__all__ = ["Scenario", "ScenarioError", "__version__", "load_scenario", *_LAZY]


_registration.install()


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'ssa_marl' has no attribute {name!r}")
