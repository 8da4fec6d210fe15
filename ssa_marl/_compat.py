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
    "ssa_marl.envs.vector": {
        "ObservationBuilder": "ssa_marl.envs.observations:ObservationBuilder",
        "StepEvents": "ssa_marl.sim.state:StepEvents",
        "StepInfo": "ssa_marl.envs.infos:StepInfo",
        "StepOutcome": "ssa_marl.envs.rewards:StepOutcome",
        "StepResult": "ssa_marl.envs.engine:StepResult",
        "WorldBatch": "ssa_marl.sim.batch:WorldBatch",
        "WorldState": "ssa_marl.sim.state:WorldState",
        "action_masks": "ssa_marl.envs.masks:allowed_actions_batch",
        "batch_rewards": "ssa_marl.envs.rewards:batch_rewards",
        "episode_events": "ssa_marl.envs.engine:episode_events",
        "initial_batch": "ssa_marl.sim.batch:initial_batch",
        "load_scenario": "ssa_marl.scenario:load_scenario",
        "median": "ssa_marl.sim.state:median",
        "refuse_masked": "ssa_marl.envs.masks:refuse_masked",
        "sensor_infos": "ssa_marl.envs.infos:sensor_infos",
        "stack": "ssa_marl.sim.batch:stack",
        "tasker_info": "ssa_marl.envs.infos:tasker_info",
        "transition_batch": "ssa_marl.sim.batch:transition_batch",
        "validate_assignment": "ssa_marl.sim.actions:validate_assignment",
    },
    "ssa_marl.experiments.benchmark": {
        "Split": "ssa_marl.experiments.tasks:Split",
        "TASKS": "ssa_marl.experiments.tasks:TASKS",
        "task_table": "ssa_marl.experiments.tasks:task_table",
    },
    "ssa_marl.scenario.loader": {
        "CUSTOM_ERROR_TYPE": "ssa_marl.scenario.numeric:CUSTOM_ERROR_TYPE",
        "OVERRIDES": "ssa_marl.scenario.messages:OVERRIDES",
        "TaggedUnion": "ssa_marl.scenario.kinds:TaggedUnion",
        "allowed_keys": "ssa_marl.scenario.walk:allowed_keys",
        "child_schema": "ssa_marl.scenario.walk:child_schema",
        "format_path": "ssa_marl.scenario.messages:format_path",
        "leaf_field": "ssa_marl.scenario.walk:leaf_field",
        "parse_override": "ssa_marl.scenario.overrides:parse_override",
        "read_key_value": "ssa_marl.scenario.reading:read_key_value",
        "read_value": "ssa_marl.scenario.reading:read_value",
        "required_keys": "ssa_marl.scenario.walk:required_keys",
        "schema_at": "ssa_marl.scenario.walk:schema_at",
        "split_override_path": "ssa_marl.scenario.overrides:split_override_path",
        "user_path": "ssa_marl.scenario.walk:user_path",
    },
    "ssa_marl.scenario.schema": {
        "CATALOGUE_FEATURES": "ssa_marl.scenario.names:CATALOGUE_FEATURES",
        "FEATURE_NAMES": "ssa_marl.scenario.names:FEATURE_NAMES",
        "PER_SENSOR_COMPONENTS": "ssa_marl.scenario.names:PER_SENSOR_COMPONENTS",
        "SENSOR_FEATURES": "ssa_marl.scenario.names:SENSOR_FEATURES",
        "REWARD_COMPONENTS": "ssa_marl.scenario.kinds:REWARD_COMPONENTS",
        "REWARD_PARAMETERS": "ssa_marl.scenario.kinds:REWARD_PARAMETERS",
        "RewardComponent": "ssa_marl.scenario.kinds:RewardComponent",
        "TaggedUnion": "ssa_marl.scenario.kinds:TaggedUnion",
        "Problem": "ssa_marl.errors:Problem",
        "ScenarioError": "ssa_marl.errors:ScenarioError",
        "Uniform": "ssa_marl.scenario.specs:Uniform",
        "CONSTRAINTS": "ssa_marl.scenario.kinds:CONSTRAINTS",
        "CUSTOM_ERROR_TYPE": "ssa_marl.scenario.numeric:CUSTOM_ERROR_TYPE",
        "ElementSpec": "ssa_marl.scenario.specs:ElementSpec",
        "MEASURED_COMPONENTS": "ssa_marl.scenario.kinds:MEASURED_COMPONENTS",
        "MEASUREMENTS": "ssa_marl.scenario.kinds:MEASUREMENTS",
        "OpticalConstraints": "ssa_marl.scenario.kinds:OpticalConstraints",
        "REWARD_MEMBERS": "ssa_marl.scenario.kinds:REWARD_MEMBERS",
        "RaDecMeasurement": "ssa_marl.scenario.kinds:RaDecMeasurement",
        "RadarConstraints": "ssa_marl.scenario.kinds:RadarConstraints",
        "RangeAzElMeasurement": "ssa_marl.scenario.kinds:RangeAzElMeasurement",
        "describe": "ssa_marl.scenario.numeric:describe",
    },
    "ssa_marl.sim.world": {
        "action_problem": "ssa_marl.sim.actions:action_problem",
        "median": "ssa_marl.sim.state:median",
        "sticky_custody": "ssa_marl.sim.config:sticky_custody",
    },
    "ssa_marl.training.networks": {
        "Observation": "ssa_marl.scenario:Observation",
        "ObservationBuilder": "ssa_marl.envs.observations:ObservationBuilder",
        "ObservationLayout": "ssa_marl.envs.observations:ObservationLayout",
        "SENSOR_EMBEDDING": "ssa_marl.training.extractors:SENSOR_EMBEDDING",
        "layout_spec": "ssa_marl.training.layouts:layout_spec",
    },
    "ssa_marl.training.policy": {
        "ALGORITHMS": "ssa_marl.training.config:ALGORITHMS",
        "CHECKPOINT_DIR": "ssa_marl.experiments.training_runs:CHECKPOINT_DIR",
        "CONFIG_FILE": "ssa_marl.experiments.training_runs:TRAIN_RECORD_FILE",
        "MODEL_FILE": "ssa_marl.training.loading:MODEL_FILE",
        "PICKLE_NOTE": "ssa_marl.policies.registry:PICKLE_NOTE",
        "WEIGHTS_FILE": "ssa_marl.training.loading:WEIGHTS_FILE",
        "ZOO": "ssa_marl.training.loading:ZOO",
        "algorithm_class": "ssa_marl.training.models:algorithm_class",
        "read_config": "ssa_marl.experiments.training_runs:read_train_record",
        "rebuild_model": "ssa_marl.training.loading:rebuild_model",
        "save_weights": "ssa_marl.training.loading:save_weights",
        "write_weights": "ssa_marl.experiments.training_runs:write_weights",
    },
    "ssa_marl.training.recurrent": {
        "FCFeatures": "ssa_marl.training.recurrent_policy:FCFeatures",
        "MaskableRecurrentRolloutBufferSamples": (
            "ssa_marl.training.recurrent_buffer:MaskableRecurrentRolloutBufferSamples"
        ),
        "mask_dims": "ssa_marl.training.recurrent_buffer:mask_dims",
    },
    "ssa_marl.training.sweep": {
        "DISTRIBUTIONS": "ssa_marl.training.sweep_spec:DISTRIBUTIONS",
        "METRICS": "ssa_marl.training.sweep_spec:METRICS",
        "RENAMED_KEYS": "ssa_marl.training.config:RENAMED_KEYS",
        "REPORT_FILE": "ssa_marl.training.sweep_spec:REPORT_FILE",
        "SECTIONS": "ssa_marl.training.sweep_spec:SECTIONS",
        "TRAIN_FIELDS": "ssa_marl.training.sweep_spec:TRAIN_FIELDS",
        "VALIDATION_DEFAULTS": "ssa_marl.training.sweep_spec:VALIDATION_DEFAULTS",
        "bundled_sweeps": "ssa_marl.training.sweep_spec:bundled_sweeps",
        "bundled_sweeps_folder": "ssa_marl.scenario.files:bundled_sweeps_folder",
        "training_stats": "ssa_marl.training.sweep_runner:training_stats",
        "upgrade_keys": "ssa_marl.training.config:upgrade_keys",
    },
    "ssa_marl.physics.tle": {"epoch_julian_date": "ssa_marl.physics.tle:tle_epoch_jd"},
    "ssa_marl.physics.constraints": {
        "enu_axes": "ssa_marl.physics.constraints:east_north",
        "enu_basis": "ssa_marl.physics.constraints:enu_rotation",
    },
    "ssa_marl.scenario.sampling": {
        "epoch_julian_date": "ssa_marl.scenario.sampling:scenario_epoch_jd"
    },
    "ssa_marl.experiments.rundir": {
        "CONFIG_FILE": "ssa_marl.experiments.rundir:RUN_CONFIG_FILE",
        "IDENTITY_KEYS": "ssa_marl.experiments.rundir:RUN_IDENTITY_KEYS",
        "read_config": "ssa_marl.experiments.rundir:read_run_config",
    },
    "ssa_marl.experiments.training_runs": {
        "CONFIG_FILE": "ssa_marl.experiments.training_runs:TRAIN_RECORD_FILE",
        "read_config": "ssa_marl.experiments.training_runs:read_train_record",
    },
    "ssa_marl.training.config": {
        "IDENTITY_KEYS": "ssa_marl.training.config:TRAIN_IDENTITY_KEYS",
    },
    "ssa_marl.torchrl.train": {
        "IDENTITY_KEYS": "ssa_marl.torchrl.train:BENCHMARL_IDENTITY_KEYS",
    },
    "ssa_marl.training.train": {
        "CURVE_FILE": "ssa_marl.experiments.training_runs:CURVE_FILE",
        "CONFIG_FILE": "ssa_marl.experiments.training_runs:TRAIN_RECORD_FILE",
        "IDENTITY_KEYS": "ssa_marl.training.config:TRAIN_IDENTITY_KEYS",
    },
    "ssa_marl.policies.base": {
        "CatalogueView": "ssa_marl.envs.view:CatalogueView",
    },
    "ssa_marl.envs.masks": {
        "action_mask": "ssa_marl.envs.masks:allowed_actions",
        "action_masks": "ssa_marl.envs.masks:allowed_actions_batch",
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


SHADOWED = {"ssa_marl.experiments.compare": "ssa_marl.experiments.comparison"}
"""Modules of 0.5 renamed in 0.6 because their package binds their name to something else (the
function :func:`ssa_marl.experiments.compare` hid the module of the same name): old module
name -> the module now. ``from OLD import NAME`` still works for one release, with a
``DeprecationWarning`` (:func:`install_shadowed`); they go in 0.7."""


class _ShadowedModule(ModuleType):
    """A module name of 0.5 served, name by name, from its module now (with a warning). It
    stands in ``sys.modules``, so importing it never rebinds the package's attribute of that
    name (the function ``compare`` stays the function)."""

    def __init__(self, old: str, new: str) -> None:
        super().__init__(old)
        self._new = new

    def __getattr__(self, name: str):
        if name.startswith("__"):
            raise AttributeError(name)
        warnings.warn(f"{self.__name__} is deprecated since ssa_marl 0.6 and goes in 0.7: import "
                      f"{self._new}", DeprecationWarning, stacklevel=2)  # fmt: skip
        return getattr(importlib.import_module(self._new), name)


def install_shadowed(package: str) -> None:
    """Put the :data:`SHADOWED` module names under ``package`` into ``sys.modules`` (the
    package's ``__init__`` calls it with its ``__name__``).

    Args:
        package: the package's name (``"ssa_marl.experiments"``).

    Example:
        >>> import sys, warnings
        >>> install_shadowed("ssa_marl.experiments")
        >>> with warnings.catch_warnings(record=True) as seen:
        ...     warnings.simplefilter("always")
        ...     sys.modules["ssa_marl.experiments.compare"].plan.__module__
        'ssa_marl.experiments.comparison'
        >>> str(seen[0].message)
        'ssa_marl.experiments.compare is deprecated since ssa_marl 0.6 and goes in 0.7: import ssa_marl.experiments.comparison'
    """  # noqa: E501
    for old, new in SHADOWED.items():
        if old.rpartition(".")[0] == package:
            sys.modules.setdefault(old, _ShadowedModule(old, new))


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
