"""Gymnasium registration of the ssa_marl environments, without importing gymnasium.

``import ssa_marl`` must not import gymnasium (``ssa_marl.physics`` and ``ssa_marl.estimation``
load no RL library), yet ``gymnasium.make("ssa_marl/CentralisedTasker-v1")`` must work after
it. So the ids are registered at once if gymnasium is already imported, and otherwise as soon
as gymnasium's own import has finished (a one-shot import hook).
"""

from __future__ import annotations

import importlib.abc
import importlib.util
import sys

ENTRY_POINTS = {
    "ssa_marl/CentralisedTasker-v1": "ssa_marl.envs.tasker:centralised_tasker",
    "ssa_marl/CentralisedTasker-v0": "ssa_marl.envs.tasker:centralised_tasker",
}
"""Registered ids and the functions that build them. An id's version is bumped whenever what an
agent sees or gets changes (``ARCHITECTURE.md``): ``-v1`` (0.6) for the breaking changes that
``-v0`` lived through (0.2: a masked action is refused, not raised; the corrected default
scenario. 0.5: numbers-only infos of the same keys after reset and step); ``-v0`` stays for
one release, the same env, which Gymnasium builds with its own ``DeprecationWarning`` (an id
of which a later version is registered is "out of date")."""
VECTOR_ENTRY_POINTS = {
    "ssa_marl/CentralisedTasker-v1": "ssa_marl.envs.vector:tasker_vector_env",
    "ssa_marl/CentralisedTasker-v0": "ssa_marl.envs.vector:tasker_vector_env",
}
"""Their batched versions (``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")``)."""


def register() -> None:
    """Register every id of :data:`ENTRY_POINTS` with gymnasium, with its vector entry point
    of :data:`VECTOR_ENTRY_POINTS` (idempotent: an id already registered is left alone).
    Imports gymnasium.

    Example:
        >>> import gymnasium
        >>> register()
        >>> spec = gymnasium.spec("ssa_marl/CentralisedTasker-v1")
        >>> spec.entry_point, spec.vector_entry_point
        ('ssa_marl.envs.tasker:centralised_tasker', 'ssa_marl.envs.vector:tasker_vector_env')
    """
    import gymnasium

    for env_id, entry_point in ENTRY_POINTS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(
                id=env_id,
                entry_point=entry_point,
                vector_entry_point=VECTOR_ENTRY_POINTS.get(env_id),
            )


class _RegisterAfterImport(importlib.abc.MetaPathFinder):
    """Finds ``gymnasium`` with the other finders and registers once it has executed."""

    def find_spec(self, fullname, path, target=None):
        if fullname != "gymnasium":
            return None
        sys.meta_path.remove(self)  # one shot, and no recursion into this finder
        spec = importlib.util.find_spec(fullname)
        if spec is None or spec.loader is None:
            return spec
        exec_module = spec.loader.exec_module

        def exec_then_register(module):
            exec_module(module)
            register()

        spec.loader.exec_module = exec_then_register
        return spec


def install() -> None:
    """Register the ids now if gymnasium is loaded, else right after it is first imported (a
    one-shot import hook on ``sys.meta_path``), so that this never imports gymnasium itself.
    Idempotent; ``import ssa_marl`` calls it.

    Example:
        >>> install()
        >>> import gymnasium
        >>> "ssa_marl/CentralisedTasker-v1" in gymnasium.registry
        True
    """
    if "gymnasium" in sys.modules:
        register()
    elif not any(isinstance(f, _RegisterAfterImport) for f in sys.meta_path):
        sys.meta_path.insert(0, _RegisterAfterImport())
