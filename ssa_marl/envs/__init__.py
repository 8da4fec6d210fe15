"""The environments over the world: the PettingZoo parallel env (one agent per sensor), the
centralised tasker (one ``MultiDiscrete`` action), the batched engine and Gymnasium vector env,
and what they are made of: observations, masks, rewards, infos, the catalogue view, rendering
and the Gymnasium registration.

The names below are imported when first used (``ssa_marl.envs.registration`` must load
without gymnasium). The folder is ``envs``, not ``env``: a submodule ``ssa_marl.env`` would
shadow the ``ssa_marl.env()`` factory of the AEC env.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "DEFAULT_SCENARIO": "ssa_marl.envs.parallel",
    "SSAParallelEnv": "ssa_marl.envs.parallel",
    "env": "ssa_marl.envs.parallel",
    "parallel_env": "ssa_marl.envs.parallel",
    "CentralisedTasker": "ssa_marl.envs.tasker",
    "centralised_tasker": "ssa_marl.envs.tasker",
    "BatchedTaskers": "ssa_marl.envs.vector",
    "TaskerVectorEnv": "ssa_marl.envs.vector",
    "tasker_vector_env": "ssa_marl.envs.vector",
    "CatalogueView": "ssa_marl.envs.view",
}
__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'ssa_marl.envs' has no attribute {name!r}")
