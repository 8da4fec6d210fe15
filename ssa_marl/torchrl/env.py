"""The batched world as a native TorchRL environment: ``E`` copies of the parallel env stepped
together, with no Python env per copy (what VMAS is to BenchMARL).

:class:`SSAEnv` is a ``torchrl.envs.EnvBase`` with ``batch_size [E]`` over
:class:`~ssa_marl.envs.vector.BatchedTaskers`. Its tensordicts follow TorchRL's multi-agent
conventions (those of its VMAS and PettingZoo wrappers), with one group, ``"sensor"``, of the
``M`` sensor agents:

========================================  ==================  ===================================
key                                       shape, dtype        what
========================================  ==================  ===================================
``("sensor", "observation")``             ``[E, M, D]`` f32   each agent's observation vector
``("sensor", "action_mask")``             ``[E, M, N+1]`` b   what each agent may do now
``("sensor", "action")``                  ``[E, M]`` i64      0 the null action, ``n+1`` target n
``("sensor", "reward")``                  ``[E, M, 1]`` f32   each sensor's reward
``("sensor", "info", key)``               ``[E, M]`` bool     ``invalid_action``,
                                                              ``failed_observation``,
                                                              ``duplicate_tasking``,
                                                              ``slewing``
``"state"``                               ``[E, S]`` f32      the global state (``env.state()``)
``("info", key)``                         ``[E]`` f32         the catalogue statistics
                                                              (:data:`~ssa_marl.envs.infos.EPISODE_KEYS`)
``"done"``, ``"terminated"``,             ``[E, 1]`` bool     the episode's end, shared by
``"truncated"``                                               the sensors
========================================  ==================  ===================================

The action spec carries the current masks, so ``env.rand_action()`` (and a rollout without a
policy) takes allowed actions only. A copy whose episode ended stops until TorchRL resets it
(``"_reset"``, as ``rollout`` and the collectors do); the others go on. Copy ``i`` is the
parallel env seeded ``seed + i`` on the first reset and reset without a seed afterwards, step
for step (tested entry by entry).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from ssa_marl.envs.arguments import DEFAULT_SCENARIO
from ssa_marl.envs.engine import BatchedTaskers, StepResult
from ssa_marl.envs.infos import EPISODE_KEYS
from ssa_marl.scenario import Scenario
from ssa_marl.types import agent_name

GROUP = "sensor"
"""The name of the one agent group (BenchMARL's and TorchRL's ``group_map`` key)."""
SENSOR_INFO_KEYS = (
    "invalid_action",
    "failed_observation",
    "duplicate_tasking",
    "slewing",
)
"""The per-sensor entries of ``("sensor", "info")``."""


class SSAEnv(EnvBase):
    """``E`` copies of a scenario's parallel env as one TorchRL environment (``batch_size [E]``).

    Args:
        scenario: a bundled name, a YAML path, a mapping or a
            :class:`~ssa_marl.scenario.Scenario` (default: the corrected action masking study).
        num_envs: ``E``, the number of copies stepped together.
        device: the torch device of the tensordicts (the world runs in numpy on the CPU).
        overrides: dotted scenario keys and values, e.g. ``{"targets.count": 20}``.
        seed: copy ``i`` starts from seed ``seed + i`` at the first reset (and after
            :meth:`set_seed`); later resets continue each copy's generator.

    Raises:
        ValueError: ``num_envs`` is not an integer >= 1.
        ScenarioError: the scenario or an override is invalid.

    Attributes:
        engine: the :class:`~ssa_marl.envs.vector.BatchedTaskers` underneath.
        group_map: ``{"sensor": ["sensor_0", ...]}``.
        max_steps: the scenario's horizon in steps.

    Example:
        >>> from torchrl.envs.utils import check_env_specs
        >>> env = SSAEnv(num_envs=4, overrides={"targets.count": 5})
        >>> check_env_specs(env)
        >>> td = env.rollout(3)
        >>> td["sensor", "action"].shape, td["next", "sensor", "reward"].shape
        (torch.Size([4, 3, 3]), torch.Size([4, 3, 3, 1]))
        >>> int(env.engine.invalid_actions.sum())
        0
    """

    batch_locked = True

    def __init__(
        self,
        scenario: str | Scenario | Mapping = DEFAULT_SCENARIO,
        num_envs: int = 1,
        device: torch.device | str = "cpu",
        overrides: Mapping[str, Any] | None = None,
        seed: int | None = 0,
    ) -> None:
        engine = BatchedTaskers(scenario, num_envs, overrides, autoreset=False)
        super().__init__(device=device, batch_size=torch.Size([num_envs]))
        self.engine = engine
        self.scenario = engine.scenario
        n, m = engine.num_targets, engine.num_sensors
        self.group_map = {GROUP: [agent_name(k) for k in range(m)]}
        self.max_steps = int(self.scenario.horizon_steps)
        self._seed = seed
        self._make_specs(num_envs, n, m)

    def _make_specs(self, e: int, n: int, m: int) -> None:
        clip = float(self.scenario.observation.clip)
        builder = self.engine.builder

        def box(*shape: int) -> Bounded:
            return Bounded(-clip, clip, shape=shape, dtype=torch.float32, device=self.device)

        def flags(*shape: int) -> Categorical:
            return Categorical(2, shape=shape, dtype=torch.bool, device=self.device)

        def values(*shape: int) -> Unbounded:
            return Unbounded(shape=shape, dtype=torch.float32, device=self.device)

        sensor_info = Composite({key: flags(e, m) for key in SENSOR_INFO_KEYS}, shape=(e, m))
        self.observation_spec = Composite(
            {
                GROUP: Composite(
                    observation=box(e, m, builder.agent_size),
                    action_mask=flags(e, m, n + 1),
                    info=sensor_info,
                    shape=(e, m),
                ),
                "state": box(e, builder.state_size),
                "info": Composite({key: values(e) for key in EPISODE_KEYS}, shape=(e,)),
            },
            shape=(e,),
        )
        action = Categorical(n + 1, shape=(e, m), dtype=torch.int64, device=self.device)
        self.action_spec = Composite({GROUP: Composite(action=action, shape=(e, m))}, shape=(e,))
        self.reward_spec = Composite(
            {GROUP: Composite(reward=values(e, m, 1), shape=(e, m))}, shape=(e,)
        )
        self.done_spec = Composite(
            done=flags(e, 1), terminated=flags(e, 1), truncated=flags(e, 1), shape=(e,)
        )

    # -- TorchRL's hooks ----------------------------------------------------------------

    def _set_seed(self, seed: int | None) -> None:
        self._seed = seed

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs: Any) -> TensorDictBase:
        e = self.engine.num_envs
        partial = tensordict is not None and "_reset" in tensordict
        if partial:
            assert tensordict is not None
            copies = np.flatnonzero(tensordict.get("_reset").reshape(e).cpu().numpy())
        else:
            copies = np.arange(e)
        seeds: list[int | None] | None = None
        if self._seed is not None and not partial:  # a full reset after construction/set_seed
            seeds = [self._seed + int(i) for i in copies]
            self._seed = None
        self.engine.reset(seeds, copies)
        none = np.zeros((e, 1), bool)
        return self._tensordict(
            np.zeros((e, self.engine.num_sensors, len(SENSOR_INFO_KEYS)), bool), none, none
        )

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        actions = tensordict.get((GROUP, "action")).cpu().numpy()
        result = self.engine.step(actions)
        td = self._tensordict(
            self._sensor_flags(result), result.terminated[:, None], result.truncated[:, None]
        )
        rewards = torch.tensor(result.agent_rewards[..., None], dtype=torch.float32)
        td.get(GROUP).set("reward", rewards.to(self.device))
        return td

    # -- tensordicts ----------------------------------------------------------------------

    def _sensor_flags(self, result: StepResult) -> np.ndarray:
        """``[E, M, 4]`` the :data:`SENSOR_INFO_KEYS` of the last step."""
        flags = np.zeros((*result.invalid.shape, len(SENSOR_INFO_KEYS)), bool)
        flags[..., 0] = result.invalid
        for events, copies in self.engine.last_events:
            flags[copies, :, 1] = events.failed
            flags[copies, :, 2] = events.duplicate
            flags[copies, :, 3] = events.slewing
        return flags

    def _tensordict(
        self, sensor_flags: np.ndarray, terminated: np.ndarray, truncated: np.ndarray
    ) -> TensorDict:
        engine, device = self.engine, self.device
        e, m = engine.num_envs, engine.num_sensors

        def tensor(array: np.ndarray, dtype: torch.dtype) -> torch.Tensor:
            return torch.tensor(array, dtype=dtype, device=device)  # a copy: the engine's
            # arrays are overwritten in place by the next step

        masks = tensor(engine.masks.transpose(0, 2, 1), torch.bool)  # [E, M, N + 1]
        self.full_action_spec[GROUP, "action"].update_mask(masks.clone())
        flags = {
            key: tensor(sensor_flags[..., k], torch.bool) for k, key in enumerate(SENSOR_INFO_KEYS)
        }
        info = TensorDict(
            flags,
            batch_size=(e, m),
            device=device,
        )
        group = TensorDict(
            {
                "observation": tensor(engine.agent_observations, torch.float32),
                "action_mask": masks,
                "info": info,
            },
            batch_size=(e, m),
            device=device,
        )
        values = {key: tensor(engine.statistics[:, k], torch.float32)
                  for k, key in enumerate(EPISODE_KEYS)}  # fmt: skip
        statistics = TensorDict(
            values,
            batch_size=(e,),
            device=device,
        )
        return TensorDict(
            {
                GROUP: group,
                "state": tensor(engine.states, torch.float32),
                "info": statistics,
                "done": tensor(terminated | truncated, torch.bool),
                "terminated": tensor(terminated, torch.bool),
                "truncated": tensor(truncated, torch.bool),
            },
            batch_size=(e,),
            device=device,
        )
