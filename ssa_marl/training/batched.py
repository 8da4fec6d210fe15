"""The Stable-Baselines3 ``VecEnv`` over batched worlds: ``make_vec_env(..., batched=True)`` and
``ssa_marl.vector_env``.

:class:`BatchedCopies` is a drop-in for the ``DummyVecEnv`` of :class:`~ssa_marl.training.
vec_env.CopyEnv` copies (each in SB3's ``Monitor``) that :func:`~ssa_marl.training.vec_env.
make_vec_env` builds, stepped by :class:`~ssa_marl.envs.vector.BatchedTaskers`: the same spaces,
observations, rewards, masks, seeds (copy ``i`` gets ``seed + i``), auto-reset with
``terminal_observation``, ``TimeLimit.truncated`` and Monitor's ``info["episode"]`` (return,
length, wall time and the final catalogue statistics), bit for bit (tested). The decentralised
scheme fans it out with the same :class:`~ssa_marl.training.vec_env.SharedPolicyVecEnv`.
``get_attr`` answers ``invalid_actions`` (per copy), ``scenario``, ``render_mode`` and what
``set_attr`` stored; ``env_method`` answers ``action_masks``.

>>> from ssa_marl.training import make_vec_env
>>> vec = make_vec_env("action_masking_study_corrected", scheme="centralised", num_envs=8,
...                    overrides={"targets.count": 4, "horizon_steps": 5}, batched=True)
>>> type(vec).__name__, vec.reset().shape
('BatchedCopies', (8, 36))
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from typing import Any

import gymnasium
import numpy as np
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import VecEnv

from ssa_marl.envs.engine import BatchedTaskers
from ssa_marl.envs.infos import EPISODE_KEYS
from ssa_marl.scenario import Scenario
from ssa_marl.training.agents import shared_policy_observations, shared_policy_space

BUILT_IN_ATTRIBUTES = ("invalid_actions", "scenario", "render_mode")
"""What ``get_attr`` answers of every copy (read-only): the masked actions requested, the
scenario and the render mode (``None``)."""


class BatchedCopies(VecEnv):
    """``num_envs`` copies of one scenario's world stepped together in one batched world, one
    VecEnv entry per copy, with the spaces, observations, rewards, masks, seeds, auto-reset and
    infos of a ``DummyVecEnv`` of :class:`~ssa_marl.training.vec_env.CopyEnv` copies in SB3's
    ``Monitor``, bit for bit. The action of an entry is the joint ``[M]`` action, the reward
    the network reward.

    Args:
        scenario: a bundled name, a YAML path, a mapping or a
            :class:`~ssa_marl.scenario.Scenario`.
        num_envs: copies of the world.
        observation: as :class:`~ssa_marl.training.vec_env.CopyEnv`'s: ``"state"`` (the global
            state ``[G]``) or ``"agents"`` (the agents' vectors ``[M, D]``).
        agent_id: ``"agents"``: each row followed by the one-hot sensor id ``[M]``.
        with_state: ``"agents"``: each row followed by the global state ``[G]``.

    Raises:
        ValueError: ``observation`` is neither ``"state"`` nor ``"agents"``.
        ScenarioError: the scenario is invalid.

    Example:
        >>> import numpy as np
        >>> import ssa_marl
        >>> scenario = ssa_marl.load_scenario("action_masking_study_corrected",
        ...                                   overrides={"targets.count": 4, "horizon_steps": 5})
        >>> copies = BatchedCopies(scenario, 2)  # M = 3 sensors, N = 4 targets
        >>> copies.seed(0)
        [0, 1]
        >>> copies.reset().shape, copies.action_masks().shape, copies.action_space
        ((2, 36), (2, 15), MultiDiscrete([5 5 5]))
        >>> for _ in range(5):  # to the horizon: both copies end and reset
        ...     observations, rewards, dones, infos = copies.step(np.zeros((2, 3), int))
        >>> dones.tolist(), infos[0]["episode"]["l"], infos[0]["terminal_observation"].shape
        ([True, True], 5, (36,))
    """

    def __init__(
        self,
        scenario: str | Scenario | Mapping,
        num_envs: int,
        observation: str = "state",
        agent_id: bool = False,
        with_state: bool = False,
    ) -> None:
        if observation not in ("state", "agents"):
            raise ValueError(f"observation must be 'state' or 'agents', got {observation!r}")
        self.engine = BatchedTaskers(scenario, num_envs)
        engine = self.engine
        n, m = engine.num_targets, engine.num_sensors
        clip = np.float32(engine.scenario.observation.clip)
        self.agents_observation = observation == "agents"
        self.agent_id, self.with_state = agent_id, with_state
        if self.agents_observation:
            builder = engine.builder
            space = shared_policy_space(builder.agent_size, builder.state_size, m, agent_id,
                                        with_state, engine.scenario.observation.clip)  # fmt: skip
        else:
            space = gymnasium.spaces.Box(-clip, clip, (engine.builder.state_size,), np.float32)
        self._attributes: list[dict[str, Any]] = [{} for _ in range(num_envs)]
        super().__init__(num_envs, space, gymnasium.spaces.MultiDiscrete([n + 1] * m))
        self._actions = np.zeros((num_envs, m), np.int64)
        self._episode_rewards: list[list[float]] = [[] for _ in range(num_envs)]
        self._episode_start = [time.time()] * num_envs

    def _observations(self, states: np.ndarray, agents: np.ndarray) -> np.ndarray:
        if not self.agents_observation:
            return states
        return shared_policy_observations(agents, states, self.agent_id, self.with_state)

    def _statistics(self, values: np.ndarray) -> dict[str, float]:
        return {key: float(values[k]) for k, key in enumerate(EPISODE_KEYS)}

    def _reset_info(self, i: int) -> dict[str, Any]:
        """Copy ``i``'s info at the start of its episode (as the copies' ``reset``)."""
        return {"agent_rewards": np.zeros(self.engine.num_sensors),
                **self._statistics(self.engine.statistics[i])}  # fmt: skip

    def reset(self) -> np.ndarray:
        """Reset every copy, with the seeds of :meth:`seed` (then forgotten).

        Returns:
            The first observations ``[n, ...]`` (``[n, G]`` or ``[n, M, width]``);
            ``reset_infos`` has each copy's info.
        """
        self.engine.reset(self._seeds)
        self._reset_seeds()
        self._reset_options()
        self.reset_infos = [self._reset_info(i) for i in range(self.num_envs)]
        self._episode_rewards = [[] for _ in range(self.num_envs)]
        self._episode_start = [time.time()] * self.num_envs
        return self._observations(self.engine.states, self.engine.agent_observations).copy()

    def step_async(self, actions: np.ndarray) -> None:
        """Keep the joint actions ``[n, M]`` (or ``[n * M]``) for :meth:`step_wait`."""
        self._actions = np.asarray(actions).reshape(self.num_envs, self.engine.num_sensors)

    def step_wait(self):
        """Step every copy with the kept actions; a copy whose episode ended is reset.

        Returns:
            ``(observations, network rewards [n], dones [n], infos)``: each info has
            ``agent_rewards`` ``[M]``, the catalogue statistics and ``TimeLimit.truncated``,
            and at an episode's end ``terminal_observation`` and ``episode`` (return, length,
            wall time and the final statistics, as Monitor's).
        """
        result = self.engine.step(self._actions.astype(np.int64))
        done = result.terminated | result.truncated
        final = self._observations(result.final_states, result.final_agent_observations)
        infos = []
        for i in range(self.num_envs):
            info = {"agent_rewards": result.agent_rewards[i],
                    **self._statistics(result.statistics[i])}  # fmt: skip
            rewards = self._episode_rewards[i]
            rewards.append(float(result.team_rewards[i]))
            if done[i]:
                info["episode"] = {
                    "r": round(sum(rewards), 6),
                    "l": len(rewards),
                    "t": round(time.time() - self._episode_start[i], 6),
                    **self._statistics(result.statistics[i]),
                }
                info["TimeLimit.truncated"] = bool(result.truncated[i])
                info["terminal_observation"] = final[i].copy()
                self.reset_infos[i] = self._reset_info(i)
                self._episode_rewards[i] = []
                self._episode_start[i] = time.time()
            else:
                info["TimeLimit.truncated"] = False
            infos.append(info)
        obs = self._observations(self.engine.states, self.engine.agent_observations).copy()
        return obs, result.team_rewards.astype(np.float32), done, infos

    # -- masks, attributes ----------------------------------------------------------------

    def action_masks(self) -> np.ndarray:
        """The copies' flat boolean masks ``[n, M * (N + 1)]`` (sensor 0's actions first)."""
        return self.engine.flat_masks()

    def _attribute(self, name: str, i: int) -> Any:
        if name in self._attributes[i]:
            return self._attributes[i][name]
        if name == "invalid_actions":
            return int(self.engine.invalid_actions[i])
        if name == "scenario":
            return self.engine.scenario
        if name == "render_mode":
            return None
        raise AttributeError(f"batched copies have no attribute {name!r}")

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs):
        """``env_method("action_masks")``: the flat mask of each copy of ``indices``; other
        methods raise ``AttributeError`` (the copies are no environments of their own)."""
        if method_name != "action_masks" or method_args or method_kwargs:
            raise AttributeError(
                f"batched copies answer env_method('action_masks') only, not {method_name!r}"
            )
        masks = self.engine.flat_masks()
        return [masks[i] for i in self._get_indices(indices)]

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        """One value per copy of ``indices``: a built-in attribute
        (:data:`BUILT_IN_ATTRIBUTES`) or one :meth:`set_attr` stored; ``AttributeError``
        otherwise."""
        return [self._attribute(attr_name, i) for i in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        """Keep ``value`` as an attribute of the copies ``indices`` (for callers' own
        bookkeeping; the batched world reads none of them). The built-in attributes are
        read-only (``AttributeError``)."""
        if attr_name in BUILT_IN_ATTRIBUTES:
            raise AttributeError(f"{attr_name!r} of batched copies is read-only")
        for i in self._get_indices(indices):
            self._attributes[i][attr_name] = value

    def has_attr(self, attr_name: str) -> bool:
        """Whether :meth:`get_attr` answers ``attr_name`` (or it is ``action_masks``)."""
        return attr_name in (*BUILT_IN_ATTRIBUTES, "action_masks") or any(
            attr_name in a for a in self._attributes
        )

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        """Whether each copy counts as wrapped in ``wrapper_class``: true for SB3's ``Monitor``
        (and its bases), whose statistics the copies give."""
        wrapped = isinstance(wrapper_class, type) and issubclass(Monitor, wrapper_class)
        return [wrapped for _ in self._get_indices(indices)]

    def get_images(self):
        """No renderings: ``None`` per copy."""
        return [None for _ in range(self.num_envs)]

    def close(self) -> None:
        """Nothing to release (no processes, no windows)."""
