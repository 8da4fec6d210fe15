"""The centralised tasker as a Gymnasium vector env over the batched engine.

:class:`TaskerVectorEnv` is a ``gymnasium.vector.VectorEnv`` of ``num_envs`` copies of the
centralised tasker (``gymnasium.make_vec("ssa_marl/CentralisedTasker-v1", num_envs=E,
vectorization_mode="vector_entry_point")``: :func:`tasker_vector_env`), stepped together by
:class:`~ssa_marl.envs.engine.BatchedTaskers`: copy ``i`` reproduces the tasker of the same
seed step for step. The Stable-Baselines3 ``VecEnv`` of both schemes over the same engine is
in :mod:`ssa_marl.training.batched` (``ssa_marl.vector_env``).

The engine (:class:`~ssa_marl.envs.engine.BatchedTaskers`,
:class:`~ssa_marl.envs.engine.StepResult`, :func:`~ssa_marl.envs.engine.episode_events`) lives
in :mod:`ssa_marl.envs.engine`; every name this module held is re-exported here, so that
``from ssa_marl.envs.vector import BatchedTaskers`` keeps working.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any, ClassVar

import gymnasium
import numpy as np

from ssa_marl._compat import moved_names
from ssa_marl.envs.arguments import DEFAULT_SCENARIO, merged_overrides
from ssa_marl.envs.engine import BatchedTaskers
from ssa_marl.envs.infos import EPISODE_KEYS
from ssa_marl.envs.spaces import joint_action_space, observation_box
from ssa_marl.scenario import Scenario

if not TYPE_CHECKING:  # the names of 0.5 that live elsewhere now (deprecated; not typed)
    __getattr__ = moved_names(__name__)


class TaskerVectorEnv(gymnasium.vector.VectorEnv):
    """The centralised tasker as a Gymnasium ``VectorEnv`` over :class:`BatchedTaskers`.

    Observations ``[E, S]`` (the global states), actions ``MultiDiscrete`` ``[E, M]``, rewards
    the network rewards. A copy whose episode ends is reset in the same step (``autoreset_mode``
    ``SAME_STEP``): the returned observation starts its next episode and ``infos["final_obs"]``
    / ``infos["final_info"]`` hold the last one. ``infos["action_mask"]`` ``[E, M * (N + 1)]``
    are the flat masks (also :meth:`action_masks`).

    Args:
        scenario: a bundled name, a YAML path, a mapping or a
            :class:`~ssa_marl.scenario.Scenario` (default: the corrected action masking study).
        num_envs: ``E``, the number of copies.
        overrides: dotted scenario keys and values, e.g. ``{"targets.count": 40}``.

    Raises:
        ValueError: ``num_envs`` is not an integer >= 1.
        ScenarioError: the scenario or an override is invalid.

    Example:
        >>> import numpy as np
        >>> envs = TaskerVectorEnv(num_envs=2, overrides={"targets.count": 5})
        >>> observations, infos = envs.reset(seed=0)
        >>> observations.shape, infos["action_mask"].shape, envs.single_action_space
        ((2, 45), (2, 18), MultiDiscrete([6 6 6]))
        >>> observations, rewards, terminated, truncated, infos = envs.step(np.zeros((2, 3), int))
        >>> rewards.shape, terminated.tolist(), truncated.tolist()
        ((2,), [False, False], [False, False])
    """

    # gymnasium annotates VectorEnv.metadata as an instance attribute; it is a class attribute.
    metadata: ClassVar[dict[str, Any]] = {  # type: ignore[misc]
        "autoreset_mode": gymnasium.vector.AutoresetMode.SAME_STEP
    }

    def __init__(
        self,
        scenario: str | Scenario | Mapping = DEFAULT_SCENARIO,
        num_envs: int = 1,
        overrides: Mapping[str, Any] | None = None,
        **more_overrides: Any,
    ) -> None:
        merged = merged_overrides(overrides, more_overrides, type(self).__name__)
        self.engine = BatchedTaskers(scenario, num_envs, merged)
        self.num_envs = num_envs
        n, m = self.engine.num_targets, self.engine.num_sensors
        clip = self.engine.scenario.observation.clip
        self.single_observation_space = observation_box(clip, self.engine.builder.state_size)
        self.single_action_space = joint_action_space(n, m)
        self.observation_space = gymnasium.vector.utils.batch_space(
            self.single_observation_space, num_envs
        )
        self.action_space = gymnasium.vector.utils.batch_space(self.single_action_space, num_envs)

    def action_masks(self) -> np.ndarray:
        """Every copy's allowed actions now, flat (sb3-contrib's ``MaskablePPO`` layout).

        Returns:
            ``[E, M * (N + 1)]`` bool: per copy, sensor 0's ``N + 1`` actions first.
        """
        return self.engine.flat_masks()

    def _infos(self) -> dict[str, Any]:
        infos = {"action_mask": self.engine.flat_masks()}
        for k, key in enumerate(EPISODE_KEYS):
            infos[key] = self.engine.statistics[:, k].copy()
        return infos

    def reset(self, *, seed: int | Sequence[int] | None = None, options: dict | None = None):
        """Start a new episode in every copy (Gymnasium's vector reset).

        Args:
            seed: ``None`` (every copy continues its generator), an int (copy ``i`` seeded
                with ``seed + i``) or one seed per copy.
            options: ignored.

        Returns:
            ``(observations, infos)``: ``[E, S]`` float32 global states and the infos
            ``{"action_mask": [E, M * (N + 1)], "mean_trace_pos_km2": [E], ...}``.
        """
        if seed is None:
            seeds = None
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
        self.engine.reset(seeds)
        return self.engine.states.copy(), self._infos()

    def step(self, actions):
        """Advance every copy by one step (Gymnasium's vector step, ``SAME_STEP`` autoreset).

        Args:
            actions: ``[E, M]`` each copy's joint action (0 the null action, ``n + 1`` target
                ``n``).

        Returns:
            ``(observations, rewards, terminated, truncated, infos)``: ``[E, S]`` float32
            observations (of the next episode for a copy that ended), ``[E]`` network rewards,
            ``[E]`` bool terminations and truncations, and the infos; when a copy ended they
            hold ``final_obs`` ``[E, S]`` and ``final_info`` (its catalogue statistics), with
            the masks ``_final_obs`` / ``_final_info`` ``[E]`` saying which copies.

        Raises:
            ActionError: not one integer in ``0..N`` per copy and sensor, or (with
                ``on_invalid_action: raise``) a masked action.
        """
        result = self.engine.step(np.asarray(actions))
        done = result.terminated | result.truncated
        infos = self._infos()
        if done.any():
            infos["final_obs"] = np.where(done[:, None], result.final_states, 0.0).astype(
                np.float32
            )
            infos["_final_obs"] = done
            infos["final_info"] = {
                key: result.statistics[:, k] for k, key in enumerate(EPISODE_KEYS)
            }
            infos["_final_info"] = done
        return (self.engine.states.copy(), result.team_rewards.copy(), result.terminated,
                result.truncated, infos)  # fmt: skip


def tasker_vector_env(
    scenario: str | Scenario | Mapping = DEFAULT_SCENARIO,
    num_envs: int = 1,
    overrides: Mapping[str, Any] | None = None,
    **kwargs: Any,
) -> TaskerVectorEnv:
    """A :class:`TaskerVectorEnv`: the ``vector_entry_point`` of
    ``ssa_marl/CentralisedTasker-v1`` (``gymnasium.make_vec(...,
    vectorization_mode="vector_entry_point")``).

    Args:
        scenario: a bundled name, a YAML path, a mapping or a
            :class:`~ssa_marl.scenario.Scenario`.
        num_envs: ``E``, the number of copies.
        overrides: dotted scenario keys and values, e.g. ``{"targets.count": 40}``.
        kwargs: ``render_mode`` (which ``gymnasium.make_vec`` passes) is dropped, as the batch
            does not render; the others are deprecated keyword overrides.

    Returns:
        The :class:`TaskerVectorEnv`.

    Example:
        >>> import gymnasium
        >>> import ssa_marl
        >>> envs = gymnasium.make_vec("ssa_marl/CentralisedTasker-v1", num_envs=2,
        ...                           vectorization_mode="vector_entry_point",
        ...                           overrides={"targets.count": 5})
        >>> type(envs).__name__, envs.num_envs, envs.single_action_space
        ('TaskerVectorEnv', 2, MultiDiscrete([6 6 6]))
    """
    kwargs.pop("render_mode", None)  # gymnasium.make_vec passes it; the batch does not render
    return TaskerVectorEnv(scenario, num_envs, overrides, **kwargs)
