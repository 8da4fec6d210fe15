"""Where a network finds the per-target values of an observation vector, at any catalogue size.

:func:`layout_spec` is what a target-scoring network stores with the model (the ``layout``
keyword of :class:`~ssa_marl.training.networks.TargetScoringPolicy`); ``_Layouts`` turns it back
into the observation layouts (:class:`~ssa_marl.envs.observations.ObservationLayout`) of the
catalogue size that a vector's length implies, for the networks of
:mod:`ssa_marl.training.extractors`.
"""

from __future__ import annotations

import torch

from ssa_marl.envs.observations import ObservationBuilder, ObservationLayout
from ssa_marl.scenario import Observation

CRITICS = ("local", "state", "pooled_state")
"""What the value function sees: the agent's own observation; the global state after it, every
sensor's view encoded; or that state pooled over the sensors before it is encoded."""


def appends_state(critic: str) -> bool:
    """Whether the critic ``critic`` (of :data:`CRITICS`) reads the global state, which then
    follows each agent's vector in what the policy is given (every critic but ``"local"``).

    Args:
        critic: a ``--critic`` value.

    Returns:
        ``True`` for ``"state"`` and ``"pooled_state"``.

    Example:
        >>> [appends_state(critic) for critic in CRITICS]
        [False, True, True]
    """
    return critic != "local"


def layout_spec(
    observation: Observation, num_sensors: int, view: str, agent_id: bool, critic: str = "local"
) -> dict:
    """What a network needs to find the observation layout at any catalogue size (stored with
    the model, as the ``layout`` keyword of :class:`TargetScoringPolicy`).

    Args:
        observation: the scenario's observation settings (``scenario.observation``).
        num_sensors: ``M``, the sensors of the scenario.
        view: ``"agent"`` (one agent's vector: the decentralised scheme) or ``"state"`` (the
            global state: the centralised scheme, one view per sensor).
        agent_id: the agent's vector ends with the one-hot sensor id.
        critic: ``"local"``, or (agent view only: each vector is the agent's, then the global
            state) ``"state"``, a critic that encodes every sensor's view of the state, or
            ``"pooled_state"``, one that encodes each target's catalogue features with the mean
            and the maximum over the sensors of its sensor columns (``M`` times cheaper).

    Returns:
        A JSON-friendly mapping: ``observation`` (the settings), ``num_sensors``, ``view``,
        ``agent_id`` and ``critic``.

    Raises:
        ValueError: a bad ``view`` or ``critic``, or a state critic with the state view.

    Example:
        >>> from ssa_marl.scenario import load_scenario
        >>> scenario = load_scenario("action_masking_study_corrected")
        >>> spec = layout_spec(scenario.observation, scenario.num_sensors, "agent", False)
        >>> spec["view"], spec["num_sensors"], spec["critic"]
        ('agent', 3, 'local')
    """
    if view not in ("agent", "state"):
        raise ValueError(f"view must be 'agent' or 'state', got {view!r}")
    if critic not in CRITICS or (appends_state(critic) and view != "agent"):
        raise ValueError(
            f"critic must be 'local', or 'state' or 'pooled_state' with the agent view; "
            f"got {critic!r}"
        )
    return {
        "observation": observation.model_dump(mode="json"),
        "num_sensors": int(num_sensors),
        "view": view,
        "agent_id": bool(agent_id),
        "critic": critic,
    }


class _Layouts:
    """The layouts of ``spec`` for the catalogue size implied by a vector length (cached):
    the actor's view and, with a state critic, the state appended after it (or, pooled, the
    vector :meth:`critic_input` makes of it)."""

    def __init__(self, spec: dict) -> None:
        self.spec = spec
        self.config = Observation.model_validate(spec["observation"])
        critic = spec.get("critic", "local")
        self.state_critic, self.pooled = appends_state(critic), critic == "pooled_state"
        self._cache: dict[tuple[int, bool], tuple] = {}
        self._state_parts: dict[int, tuple[int, int]] = {}  # N: (catalogue, column) lengths
        self.actor_line = self._line(lambda n: self._actor(n).size)
        self.full_line = self._line(lambda n: self._full_size(n))

    @staticmethod
    def _line(size_of) -> tuple[int, int]:
        """``(per target, fixed)``: vector lengths are affine in the catalogue size."""
        small, large = size_of(1), size_of(2)
        return large - small, 2 * small - large

    def _builder(self, n: int) -> ObservationBuilder:
        return ObservationBuilder(self.config, n, self.spec["num_sensors"])

    def _actor(self, n: int) -> ObservationLayout:
        if self.spec["view"] == "state":
            return self._builder(n).state_layout()
        return self._builder(n).agent_layout(self.spec["agent_id"])

    def _full_size(self, n: int) -> int:
        size = self._actor(n).size
        return size + self._builder(n).state_size if self.state_critic else size

    def __call__(self, size: int, actor_only: bool = False) -> tuple:
        """``(N, actor size, actor target index, actor context index, critic target index,
        critic context index)`` for a vector of length ``size`` (the actor's part alone with
        ``actor_only``)."""
        key = (size, actor_only or not self.state_critic)
        if key not in self._cache:
            per_target, fixed = self.actor_line if key[1] else self.full_line
            n, rest = divmod(size - fixed, per_target)
            if rest or n < 1:
                raise ValueError(
                    f"an observation of length {size} is no catalogue size of this layout "
                    f"({per_target} values per target + {fixed})"
                )
            actor = self._actor(n)
            critic_target, critic_context = actor.target_index, actor.context_index
            if self.pooled:  # positions in critic_input's vector
                pooled = self._pooled_builder(n).agent_layout()
                critic_target, critic_context = pooled.target_index, pooled.context_index
            elif self.state_critic:
                state = self._builder(n).state_layout()
                critic_target = state.target_index + actor.size
                critic_context = state.context_index + actor.size
            self._cache[key] = (
                n,
                actor.size,
                *(torch.as_tensor(a) for a in (actor.target_index, actor.context_index)),
                *(torch.as_tensor(a) for a in (critic_target, critic_context)),
            )
        return self._cache[key]

    def _pooled_builder(self, n: int) -> ObservationBuilder:
        """The builder whose agent vector is the pooled state: the catalogue features, then
        two sensor columns (the mean over the sensors, the maximum) seen as one view."""
        config = self.config.model_copy(update={"share_other_sensors": True})
        return ObservationBuilder(config, n, 2)

    def critic_input(self, obs: torch.Tensor) -> torch.Tensor:
        """What the critic's indices of :meth:`__call__` point into: ``obs`` itself, or with a
        pooled state critic ``[B, catalogue + 2 * column]``, the state's catalogue part, then
        the mean and the maximum of its ``M`` sensor columns."""
        if not self.pooled:
            return obs
        n, actor_size = self(obs.shape[-1])[:2]
        if n not in self._state_parts:
            builder = self._builder(n)
            self._state_parts[n] = builder.catalogue_size, builder.column_size
        catalogue, column = self._state_parts[n]
        state = obs[:, actor_size:]
        columns = state[:, catalogue:].reshape(obs.shape[0], self.spec["num_sensors"], column)
        return torch.cat([state[:, :catalogue], columns.mean(dim=1), columns.amax(dim=1)], dim=-1)
