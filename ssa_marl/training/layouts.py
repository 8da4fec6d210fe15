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
        critic: ``"local"``, or ``"state"`` (agent view only: each vector is the agent's, then
            the global state, for the critic).

    Returns:
        A JSON-friendly mapping: ``observation`` (the settings), ``num_sensors``, ``view``,
        ``agent_id`` and ``critic``.

    Raises:
        ValueError: a bad ``view`` or ``critic``, or ``critic="state"`` with the state view.

    Example:
        >>> from ssa_marl.scenario import load_scenario
        >>> scenario = load_scenario("action_masking_study_corrected")
        >>> spec = layout_spec(scenario.observation, scenario.num_sensors, "agent", False)
        >>> spec["view"], spec["num_sensors"], spec["critic"]
        ('agent', 3, 'local')
    """
    if view not in ("agent", "state"):
        raise ValueError(f"view must be 'agent' or 'state', got {view!r}")
    if critic not in ("local", "state") or (critic == "state" and view != "agent"):
        raise ValueError(f"critic must be 'local', or 'state' with the agent view; got {critic!r}")
    return {
        "observation": observation.model_dump(mode="json"),
        "num_sensors": int(num_sensors),
        "view": view,
        "agent_id": bool(agent_id),
        "critic": critic,
    }


class _Layouts:
    """The layouts of ``spec`` for the catalogue size implied by a vector length (cached):
    the actor's view and, with a state critic, the state appended after it."""

    def __init__(self, spec: dict) -> None:
        self.spec = spec
        self.config = Observation.model_validate(spec["observation"])
        self.state_critic = spec.get("critic", "local") == "state"
        self._cache: dict[tuple[int, bool], tuple] = {}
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
            if self.state_critic:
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
