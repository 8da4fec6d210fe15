"""ssa_marl: multi-agent RL environments for space-situational-awareness sensor tasking.

The front door: everything the README teaches is here.

* Environments: :func:`parallel_env` (PettingZoo, one agent per sensor), :func:`env` (its AEC
  version), :class:`CentralisedTasker` (one ``MultiDiscrete`` action for every sensor),
  :func:`vector_env` (Stable-Baselines3 copies in one batched world; the ``train`` extra).
* Scenarios: :func:`load_scenario`, :class:`Scenario`, :func:`scenario_names` (the bundled
  ones).
* Policies: :func:`make_policy` (``"greedy"``, ``"sb3:DIR"``, ``"module:Class"``, ...).
* The world underneath: :func:`initial_world`, :func:`transition`.
* The compiled kernels: :func:`set_kernel`.
* The errors: :class:`SSAMarlError` and one subclass per kind (:mod:`ssa_marl.errors`).

>>> import ssa_marl
>>> env = ssa_marl.parallel_env("action_masking_study", overrides={"targets.count": 20})
>>> observations, infos = env.reset(seed=0)
>>> env.agents
['sensor_0', 'sensor_1', 'sensor_2']
>>> observations["sensor_0"]["action_mask"].shape
(21,)

The environments are imported when first used, so ``import ssa_marl.physics`` (or
``ssa_marl.estimation``) loads no RL library. After ``import ssa_marl``,
``gymnasium.make("ssa_marl/CentralisedTasker-v1", scenario=..., overrides={...})`` builds the
centralised tasker. Everything else is reached through its folder (``ssa_marl.sim``,
``ssa_marl.envs``, ``ssa_marl.policies``, ``ssa_marl.experiments``, ``ssa_marl.training``, ...;
``ARCHITECTURE.md``).
"""

from __future__ import annotations

import importlib
import warnings
from typing import TYPE_CHECKING, Any

from ssa_marl import _compat
from ssa_marl.envs import registration as _registration
from ssa_marl.errors import (
    ActionError,
    EpisodeError,
    ExperimentError,
    PolicyError,
    RunDirError,
    ScenarioError,
    SSAMarlError,
    TrainingError,
)
from ssa_marl.physics.kernels import set_kernel
from ssa_marl.scenario import Scenario, load_scenario, scenario_names

if TYPE_CHECKING:  # what _LAZY serves, as type checkers and IDEs see it (imported on first use)
    from ssa_marl.envs.parallel import SSAParallelEnv, env, parallel_env
    from ssa_marl.envs.tasker import CentralisedTasker
    from ssa_marl.policies.registry import make_policy
    from ssa_marl.sim.world import initial_world, transition
    from ssa_marl.training.vec_env import vector_env

__version__ = "0.5.0"
"""The version of ssa_marl (the one place it is written; ``pyproject.toml`` reads it)."""

_LAZY = {
    "SSAParallelEnv": "ssa_marl.envs.parallel",
    "env": "ssa_marl.envs.parallel",
    "parallel_env": "ssa_marl.envs.parallel",
    "CentralisedTasker": "ssa_marl.envs.tasker",
    "vector_env": "ssa_marl.training.vec_env",  # the train extra (Stable-Baselines3)
    "make_policy": "ssa_marl.policies.registry",
    "initial_world": "ssa_marl.sim.world",
    "transition": "ssa_marl.sim.world",
}
__all__ = [
    "ActionError",
    "EpisodeError",
    "ExperimentError",
    "PolicyError",
    "RunDirError",
    "SSAMarlError",
    "Scenario",
    "ScenarioError",
    "TrainingError",
    "__version__",
    "load_scenario",
    "scenario_names",
    "set_kernel",
    *_LAZY,
]

_compat.install()
_registration.install()


def _lazy(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    if name == "centralised_tasker":  # 0.4's front door; ssa_marl.envs has it
        warnings.warn(
            "ssa_marl.centralised_tasker is deprecated since ssa_marl 0.5 and goes in 0.6: "
            "use ssa_marl.envs.centralised_tasker",
            DeprecationWarning,
            stacklevel=2,
        )
        return importlib.import_module("ssa_marl.envs.tasker").centralised_tasker
    raise AttributeError(f"module 'ssa_marl' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *_LAZY})


if not TYPE_CHECKING:  # at run time only: a type checker sees the real names above, no Any
    __getattr__ = _lazy
