"""The import paths of ssa_marl 0.4 (a flat package beside a top-level ``policies``), kept
working for one release with a ``DeprecationWarning``; they go in 0.6.

``import ssa_marl.world`` (or ``from policies import make_policy``, a policy spec
``policies.heuristics:GreedyPolicy``, an object pickled under an old path) gives the module at
its new place, the very same module object, so classes keep their identity. :data:`MOVED` is
the whole map; a name under a moved package follows it (``ssa_marl.report.figures`` ->
``ssa_marl.experiments.report.figures``).
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import sys
import warnings
from types import ModuleType

MOVED = {
    "ssa_marl.world": "ssa_marl.sim.world",
    "ssa_marl.world_config": "ssa_marl.sim.config",
    "ssa_marl.batch": "ssa_marl.sim.batch",
    "ssa_marl.forecast": "ssa_marl.sim.forecast",
    "ssa_marl.consistency": "ssa_marl.estimation.consistency",
    "ssa_marl.environment": "ssa_marl.envs.parallel",
    "ssa_marl.tasker": "ssa_marl.envs.tasker",
    "ssa_marl.vector": "ssa_marl.envs.vector",
    "ssa_marl.view": "ssa_marl.envs.view",
    "ssa_marl.features": "ssa_marl.envs.observations",
    "ssa_marl.masks": "ssa_marl.envs.masks",
    "ssa_marl.rewards": "ssa_marl.envs.rewards",
    "ssa_marl.render": "ssa_marl.envs.render",
    "ssa_marl._registration": "ssa_marl.envs.registration",
    "ssa_marl.metrics": "ssa_marl.experiments.metrics",
    "ssa_marl.rundir": "ssa_marl.experiments.rundir",
    "ssa_marl.distributed": "ssa_marl.experiments.backends",
    "ssa_marl.report": "ssa_marl.experiments.report",
    "policies": "ssa_marl.policies",
    "policies.sb3": "ssa_marl.training.policy",
    "policies.rllib": "ssa_marl.rllib.policy",
}
"""Old module name -> its module now."""


def new_name(old: str) -> str | None:
    """Where the module ``old`` (a 0.4 name) is now; ``None`` if it did not move."""
    if old in MOVED:
        return MOVED[old]
    parent = old.rpartition(".")[0]
    while parent:
        if parent in MOVED:
            return f"{MOVED[parent]}.{old[len(parent) + 1 :]}"
        parent = parent.rpartition(".")[0]
    return None


def _warn(old: str, new: str) -> None:
    warnings.warn(
        f"{old} is deprecated since ssa_marl 0.5 and goes in 0.6: import {new}",
        DeprecationWarning,
        stacklevel=3,
    )


class _MovedModules(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Finds a 0.4 name and loads it as the module at its new place (module docstring)."""

    def __init__(self) -> None:
        self._specs: dict[str, importlib.machinery.ModuleSpec] = {}

    def find_spec(self, fullname, path=None, target=None):
        new = new_name(fullname)
        if new is None:
            return None
        return importlib.machinery.ModuleSpec(fullname, self)

    def create_module(self, spec):
        new = new_name(spec.name)
        _warn(spec.name, new)
        module = importlib.import_module(new)
        self._specs[spec.name] = module.__spec__
        return module

    def exec_module(self, module: ModuleType) -> None:
        # The import system has set the module's __spec__ to the old name's: its own again.
        module.__spec__ = self._specs.pop(module.__spec__.name)


def install() -> None:
    """Serve the old names from now on (idempotent; ``import ssa_marl`` calls it)."""
    if not any(isinstance(f, _MovedModules) for f in sys.meta_path):
        sys.meta_path.insert(0, _MovedModules())


def redirect_policies(name: str) -> None:
    """Called by ``ssa_marl/policies/__init__.py`` with its ``__name__``: under the 0.4 name
    ``policies`` (a checkout's top-level ``policies`` folder is a link to it), the module becomes
    ``ssa_marl.policies`` itself."""
    if name == "ssa_marl.policies":
        return
    install()
    _warn(name, "ssa_marl.policies")
    sys.modules[name] = importlib.import_module("ssa_marl.policies")
