"""The bundled scenarios as BenchMARL tasks (the ``benchmarl`` extra), on the native batched env.

:class:`SSATask` has one member per bundled scenario; its configuration (a YAML file in
``ssa_marl/torchrl/conf/task/ssa_marl/``, or a mapping) names the scenario and the overrides of
its keys. A researcher runs BenchMARL's own ``Experiment`` with any of its discrete-action
algorithms on it:

.. code-block:: python

    from benchmarl.algorithms import MappoConfig
    from benchmarl.experiment import Experiment, ExperimentConfig
    from benchmarl.models import MlpConfig
    from ssa_marl.torchrl.tasks import SSATask

    task = SSATask.ACTION_MASKING_STUDY_CORRECTED.get_task(
        {"scenario": "action_masking_study_corrected", "overrides": {"targets.count": 20}}
    )
    Experiment(task=task, algorithm_config=MappoConfig.get_from_yaml(),
               model_config=MlpConfig.get_from_yaml(), seed=0,
               config=ExperimentConfig.get_from_yaml()).run()

The environments BenchMARL builds are :class:`~ssa_marl.torchrl.env.SSAEnv` s with BenchMARL's
``num_envs`` copies each (no ``SerialEnv`` of Python envs); the sensors are one group
(``"sensor"``), their action masks reach every algorithm that reads them, the global state feeds
the centralised critics (MAPPO, MASAC, QMIX). Discrete actions only.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from pathlib import Path
from typing import Any

import torch
import yaml
from benchmarl.environments.common import Task, TaskClass
from tensordict import TensorDictBase
from torchrl.data import Composite
from torchrl.envs import EnvBase

from ssa_marl.errors import ScenarioError, exception_line
from ssa_marl.torchrl.env import GROUP, SSAEnv

CONFIGS = Path(__file__).parent / "conf" / "task" / "ssa_marl"
"""The task YAML files, one per member of :class:`SSATask` (BenchMARL's ``conf/task/ENV``
layout, so a Hydra search path can take this folder's ``conf``)."""


def _check_config(config: Any) -> dict[str, Any]:
    if not isinstance(config, dict) or set(config) - {"scenario", "overrides"}:
        raise ScenarioError(
            f"a ssa_marl BenchMARL task config is {{scenario: NAME, overrides: {{KEY: VALUE}}}}, "
            f"got {config!r}"
        )
    if "scenario" not in config:
        raise ScenarioError("a ssa_marl BenchMARL task config needs 'scenario'")
    return {"scenario": config["scenario"], "overrides": dict(config.get("overrides") or {})}


class SSATaskClass(TaskClass):
    """A bundled scenario as a BenchMARL task (built from :class:`SSATask`; the constructor is
    BenchMARL's ``TaskClass(name, config)``).

    Attributes:
        name: the task's name (its :class:`SSATask` member).
        config: ``{"scenario": NAME_OR_PATH, "overrides": {KEY: VALUE}}``.

    Example:
        >>> task = SSATask.ACTION_MASKING_STUDY_CORRECTED.get_from_yaml()
        >>> task.config
        {'scenario': 'action_masking_study_corrected', 'overrides': {}}
        >>> env = task.get_env_fun(num_envs=2, continuous_actions=False, seed=0, device="cpu")()
        >>> task.group_map(env), task.max_steps(env)
        ({'sensor': ['sensor_0', 'sensor_1', 'sensor_2']}, 288)
        >>> [list(spec.keys(True, True)) for spec in (task.observation_spec(env),
        ...  task.action_mask_spec(env), task.state_spec(env))]
        [[('sensor', 'observation')], [('sensor', 'action_mask')], ['state']]
    """

    def get_env_fun(
        self, num_envs: int, continuous_actions: bool, seed: int | None, device: Any
    ) -> Callable[[], EnvBase]:
        """The factory of the task's environment (BenchMARL's hook).

        Args:
            num_envs: copies in the batch (``SSAEnv``'s ``num_envs``).
            continuous_actions: must be ``False`` (sensor tasking is discrete).
            seed: copy ``i`` starts from ``seed + i``.
            device: the tensordicts' device.

        Returns:
            A function of no arguments that builds the :class:`~ssa_marl.torchrl.env.SSAEnv`.

        Raises:
            ValueError: ``continuous_actions`` is ``True``.
        """
        if continuous_actions:
            raise ValueError("ssa_marl tasks have discrete actions only")
        config = _check_config(copy.deepcopy(self.config))
        return lambda: SSAEnv(config["scenario"], num_envs=num_envs, device=device,
                              overrides=config["overrides"] or None, seed=seed)  # fmt: skip

    def supports_continuous_actions(self) -> bool:
        """``False``."""
        return False

    def supports_discrete_actions(self) -> bool:
        """``True``."""
        return True

    def max_steps(self, env: EnvBase) -> int:
        """The scenario's horizon in steps (episodes never run longer)."""
        return int(env.max_steps)

    def has_render(self, env: EnvBase) -> bool:
        """``False``: BenchMARL's video rendering is not offered."""
        return False

    def group_map(self, env: EnvBase) -> dict[str, list[str]]:
        """``{"sensor": ["sensor_0", ...]}``."""
        return dict(env.group_map)

    def _spec(self, env: EnvBase, *keep: tuple[str, ...]) -> Composite:
        spec = env.full_observation_spec_unbatched.clone()
        for key in [(GROUP, "observation"), (GROUP, "action_mask"), (GROUP, "info"), ("state",),
                    ("info",)]:  # fmt: skip
            if key not in keep:
                del spec[key]
        if not spec[GROUP].keys():
            del spec[GROUP]
        return spec

    def observation_spec(self, env: EnvBase) -> Composite:
        """``("sensor", "observation")``."""
        return self._spec(env, (GROUP, "observation"))

    def info_spec(self, env: EnvBase) -> Composite | None:
        """``("sensor", "info")`` (invalid, failed and duplicate taskings) and ``"info"`` (the
        catalogue statistics)."""
        return self._spec(env, (GROUP, "info"), ("info",))

    def state_spec(self, env: EnvBase) -> Composite | None:
        """``"state"``, the global state."""
        return self._spec(env, ("state",))

    def action_spec(self, env: EnvBase) -> Composite:
        """``("sensor", "action")``: categorical, ``N + 1`` values."""
        return env.full_action_spec_unbatched

    def action_mask_spec(self, env: EnvBase) -> Composite | None:
        """``("sensor", "action_mask")``."""
        return self._spec(env, (GROUP, "action_mask"))

    @staticmethod
    def env_name() -> str:
        """``"ssa_marl"``."""
        return "ssa_marl"

    @staticmethod
    def log_info(batch: TensorDictBase) -> dict[str, float]:
        """The catalogue statistics at the end of the collected episodes (the dissertation's
        metrics: the mean and median trace of the position covariances, km², and custody).

        Args:
            batch: a batch BenchMARL collected.

        Returns:
            ``{"collection/final/KEY": mean over the episodes that ended}`` (empty when none
            did).
        """
        done = batch.get(("next", "done")).squeeze(-1)
        if not bool(done.any()):
            return {}
        info = batch.get(("next", "info"))
        names = list(info.keys())  # (iterating a TensorDict gives its rows, not its keys)
        return {f"collection/final/{key}": float(info.get(key)[done].to(torch.float).mean())
                for key in names}  # fmt: skip


class SSATask(Task):
    """The bundled scenarios as BenchMARL tasks: ``SSATask.NAME.get_from_yaml()`` reads
    ``conf/task/ssa_marl/name.yaml``; ``SSATask.NAME.get_task({"scenario": ..., "overrides":
    {...}})`` takes a configuration directly."""

    ACTION_MASKING_STUDY = None
    ACTION_MASKING_STUDY_CORRECTED = None
    COORDINATION_STUDY = None
    ENVIRONMENT_ENCODING_STUDY = None
    ENVIRONMENT_ENCODING_STUDY_CORRECTED = None
    MIXED_SENSOR_NETWORK = None
    PUBLIC_CATALOGUE_STUDY = None
    TLE_CATALOGUE_STUDY = None

    @staticmethod
    def associated_class() -> type[SSATaskClass]:
        """:class:`SSATaskClass`."""
        return SSATaskClass

    def get_from_yaml(self, path: str | None = None) -> TaskClass:
        """The task configured by a YAML file.

        Args:
            path: a task YAML file, or ``None`` for the bundled one of this member.

        Returns:
            The :class:`SSATaskClass`.

        Raises:
            ScenarioError: the file cannot be read, is not YAML, or is not ``{scenario: ...,
                overrides: {...}}``.
        """
        file = Path(path) if path is not None else CONFIGS / f"{self.name.lower()}.yaml"
        try:
            config = yaml.safe_load(file.read_bytes().decode("utf-8"))
        except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
            raise ScenarioError(
                f"BenchMARL task {file}: cannot be read ({exception_line(exc)})"
            ) from None
        return self.get_task(config=_check_config(config))
