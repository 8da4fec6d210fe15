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
import os
import sys
import warnings
from types import FrameType, ModuleType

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


RENAMED: dict[str, dict[str, str]] = {
    "ssa_marl.physics.kepler": {
        "kepler_numpy": "ssa_marl.physics.vectorised:kepler",
        "stumpff": "ssa_marl.physics.vectorised:stumpff",
        "KERNELS": "ssa_marl.physics.kernels:KERNELS",
        "set_kernel": "ssa_marl.physics.kernels:set_kernel",
    },
    "ssa_marl.physics.propagators": {
        "j2_rk4_numpy": "ssa_marl.physics.vectorised:j2_rk4",
    },
    "ssa_marl.physics.visibility": {
        "sphere_visibility": "ssa_marl.physics.vectorised:sphere_visibility",
    },
    "ssa_marl.physics.earth": {
        "elevation_margin": "ssa_marl.physics.vectorised:elevation_margin",
    },
    "ssa_marl.estimation.ukf": {
        "sigma_points_numpy": "ssa_marl.estimation.vectorised:sigma_points",
        "unscented_moments_numpy": "ssa_marl.estimation.vectorised:unscented_moments",
        "linear_posterior": "ssa_marl.estimation.vectorised:linear_update",
        "information_gain_numpy": "ssa_marl.estimation.vectorised:information_gain",
        "CholeskyRoot": "ssa_marl.estimation.roots:CholeskyRoot",
        "DissertationRoot": "ssa_marl.estimation.roots:DissertationRoot",
    },
    "ssa_marl.estimation.roots": {
        "square_roots_numpy": "ssa_marl.estimation.vectorised:square_roots",
        "eigen_square_root": "ssa_marl.estimation.vectorised:eigen_square_root",
        "symmetrise": "ssa_marl.estimation.linalg:symmetrise",
    },
}
"""The names of 0.5 that moved or were renamed in 0.6 (one home per name): module -> {name then:
``"module:name"`` now}. Each still works from its old module for one release, with a
``DeprecationWarning`` (:func:`moved_names`); they go in 0.7."""


def moved_names(module: str):
    """The module ``__getattr__`` (PEP 562) that serves ``module``'s names of 0.5 from their
    homes now (:data:`RENAMED`), with a ``DeprecationWarning``; an old module sets
    ``__getattr__ = moved_names(__name__)``.

    Args:
        module: the old module's name.

    Returns:
        The ``__getattr__`` function.

    Example:
        >>> import warnings
        >>> getter = moved_names("ssa_marl.physics.kepler")
        >>> with warnings.catch_warnings(record=True) as seen:
        ...     warnings.simplefilter("always")
        ...     getter("stumpff").__module__
        'ssa_marl.physics.vectorised'
        >>> str(seen[0].message)
        'ssa_marl.physics.kepler.stumpff is deprecated since ssa_marl 0.6 and goes in 0.7: use ssa_marl.physics.vectorised.stumpff'
    """  # noqa: E501
    table = RENAMED.get(module, {})

    def __getattr__(name: str):
        if name not in table:
            raise AttributeError(f"module {module!r} has no attribute {name!r}")
        home, _, attr = table[name].partition(":")
        warnings.warn(f"{module}.{name} is deprecated since ssa_marl 0.6 and goes in 0.7: use "
                      f"{home}.{attr}", DeprecationWarning, stacklevel=2)  # fmt: skip
        return getattr(importlib.import_module(home), attr)

    return __getattr__


def new_name(old: str) -> str | None:
    """Where a module of ssa_marl 0.4 is now.

    Args:
        old: a dotted module name as 0.4 spelled it (``"ssa_marl.world"``,
            ``"ssa_marl.report.figures"``, ``"policies.heuristics"``).

    Returns:
        The module's name now, from :data:`MOVED` (a name under a moved package follows its
        package), or ``None`` if the module did not move.

    Example:
        >>> new_name("ssa_marl.world"), new_name("ssa_marl.report.figures")
        ('ssa_marl.sim.world', 'ssa_marl.experiments.report.figures')
        >>> new_name("ssa_marl.physics") is None
        True
    """
    if old in MOVED:
        return MOVED[old]
    parent = old.rpartition(".")[0]
    while parent:
        if parent in MOVED:
            return f"{MOVED[parent]}.{old[len(parent) + 1 :]}"
        parent = parent.rpartition(".")[0]
    return None


def _warn(old: str, new: str) -> None:
    """Warn on behalf of the code that imported ``old``: the first frame outside this package's
    import files (``warnings`` itself passes over the import machinery's frames), so that
    Python's default filters show the warning to a script that imports an old name."""
    frame: FrameType | None = sys._getframe(1)
    level = 2  # stacklevel 2: the caller of this function
    while frame is not None and (
        frame.f_code.co_filename.startswith("<frozen importlib")
        or frame.f_code.co_filename == __file__
        or frame.f_code.co_filename.endswith(f"{os.sep}policies{os.sep}__init__.py")
    ):
        if not frame.f_code.co_filename.startswith("<frozen importlib"):
            level += 1  # the import machinery's frames do not count
        frame = frame.f_back
    warnings.warn(
        f"{old} is deprecated since ssa_marl 0.5 and goes in 0.6: import {new}",
        DeprecationWarning,
        stacklevel=level,
    )


class _MovedModules(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """An import hook for the 0.4 names: it finds a name of :data:`MOVED` (or under a moved
    package), warns, and loads the module at its new place, the very same module object."""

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
        old_spec = module.__spec__
        assert old_spec is not None  # set by the import system before it calls exec_module
        module.__spec__ = self._specs.pop(old_spec.name)


def install() -> None:
    """Serve the 0.4 module names from now on: put the import hook first on ``sys.meta_path``
    (idempotent; ``import ssa_marl`` calls it)."""
    if not any(isinstance(f, _MovedModules) for f in sys.meta_path):
        sys.meta_path.insert(0, _MovedModules())


def redirect_policies(name: str) -> None:
    """Make the 0.4 top-level package ``policies`` the module ``ssa_marl.policies`` itself.

    ``ssa_marl/policies/__init__.py`` calls it first thing with its ``__name__``. A checkout's
    top-level ``policies`` folder is a link to ``ssa_marl/policies``, so ``import policies``
    executes that file under the name ``policies``: then this warns (``DeprecationWarning``),
    installs the import hook for the submodules and replaces ``sys.modules["policies"]`` by
    ``ssa_marl.policies``. Under its own name it does nothing.

    Args:
        name: the ``__name__`` the package is being imported under (``"ssa_marl.policies"``
            or ``"policies"``).
    """
    if name == "ssa_marl.policies":
        return
    install()
    _warn(name, "ssa_marl.policies")
    sys.modules[name] = importlib.import_module("ssa_marl.policies")
