"""Lookahead planners: policies that look ahead on the tasker's own model of the world (the
estimates, never the truth, :func:`estimated_model`): :class:`RolloutPolicy` here simulates it;
:class:`~ssa_marl.policies.endgame.EndgamePolicy` plans every target's last measurement before
the horizon on a linear model of its covariance.

:class:`RolloutPolicy` is Bertsekas' rollout with one sensor at a time: for each sensor in turn
it tries its best few candidate targets (the earlier sensors' choices fixed, the later ones
taking the base policy's), simulates ``horizon`` steps of the estimated world
(:func:`~ssa_marl.sim.world.estimated_world`: the estimated catalogue and the filter, with the
estimates standing in for the truth, never the truth itself) with the base policy after the
first, and keeps the candidate with the lowest mean trace summed over the simulated steps. The
candidates of a sensor are simulated together in one batched world
(:mod:`ssa_marl.sim.batch`), with common random numbers.

Example:
    >>> import ssa_marl
    >>> tasker = ssa_marl.envs.centralised_tasker("coordination_study", catalogue_view=True,
    ...                                           overrides={"targets.count": 6})
    >>> observation, info = tasker.reset(seed=0)
    >>> policy = RolloutPolicy(horizon=2, candidates=2)
    >>> policy.reset(seed=0)
    >>> masks = info["action_mask"].reshape(9, -1).astype(bool)
    >>> policy.act_joint(observation, masks, info).shape
    (9,)
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ssa_marl.envs.masks import allowed_actions_batch
from ssa_marl.envs.view import CatalogueView
from ssa_marl.errors import PolicyError
from ssa_marl.policies.base import Policy
from ssa_marl.policies.heuristics import catalogue_view, distinct_assignment
from ssa_marl.scenario import Masks
from ssa_marl.sim.batch import stack, transition_batch
from ssa_marl.sim.state import WorldState, trace_pos

BASES = ("greedy", "coordinated_greedy")
"""The base policies a rollout can simulate (vectorised over its candidates)."""

OBJECTIVES = ("trace", "custody")
"""What a rollout scores its candidates' simulated steps by."""


def estimated_model(info: dict[str, Any], policy: str) -> tuple[CatalogueView, WorldState]:
    """The view a planner decides on and the estimated world it looks ahead on (``view.model``).

    Args:
        info: the tasker's info (``info["view"]``).
        policy: the planner's name, for the messages.

    Returns:
        ``(view, model)``.

    Raises:
        PolicyError: the info has no view, or the view no estimated world.

    Example:
        >>> import numpy as np
        >>> from ssa_marl.scenario import load_scenario
        >>> from ssa_marl.sim.world import initial_world
        >>> scenario = load_scenario("action_masking_study_corrected", {"targets.count": 3})
        >>> world = initial_world(scenario, np.random.default_rng(0))
        >>> view, model = estimated_model({"view": CatalogueView.from_world(world)}, "endgame")
        >>> bool((model.truth == world.estimates).all())  # the estimates stand in for the truth
        True
    """
    view = catalogue_view(info, policy)
    if view.model is None:
        raise PolicyError(f"{policy} looks ahead on the estimated world, view.model: build the "
                          "view with CatalogueView.from_world")  # fmt: skip
    return view, view.model


def base_actions(state: WorldState, masks: np.ndarray, base: str) -> np.ndarray:
    """The base policy's joint actions in each of ``E`` stacked worlds, deterministically (ties
    to the lowest index).

    Args:
        state: ``E`` stacked worlds (a single world for ``E = 1``).
        masks: ``[E, N + 1, M]`` their action masks.
        base: ``"greedy"`` (each sensor its allowed target of largest ``tr(P_1:3)``) or
            ``"coordinated_greedy"`` (distinct targets maximising the summed trace).

    Returns:
        ``[E, M]`` int64 actions (0 the null action).

    Example:
        >>> import numpy as np
        >>> from types import SimpleNamespace
        >>> state = SimpleNamespace(bank=SimpleNamespace(P=np.diag([1.0, 1, 1, 0, 0, 0])
        ...                                             * np.array([2.0, 5.0])[:, None, None]))
        >>> masks = np.ones((1, 3, 2), bool)  # both sensors may take both targets
        >>> base_actions(state, masks, "greedy").tolist(), base_actions(
        ...     state, masks, "coordinated_greedy").tolist()
        ([[2, 2]], [[2, 1]])
    """
    episodes, rows = masks.shape[:2]
    trace = trace_pos(state.bank.P).reshape(episodes, rows - 1)
    value = np.where(masks[:, 1:], trace[:, :, None], -np.inf)  # [E, N, M]
    if base == "greedy":
        best = np.argmax(value, axis=1)  # [E, M]
        return np.where(np.isfinite(value.max(axis=1)), best + 1, 0)
    return np.stack([distinct_assignment(masks[e, 1:].T, trace[e]) for e in range(episodes)])


class RolloutPolicy(Policy):
    """Bertsekas' rollout, one sensor at a time, on the estimated world (centralised only).

    Args:
        horizon: ``H``, the steps simulated for each candidate (the first with the candidate,
            the rest with the base policy).
        candidates: the targets tried per sensor: its base choice and its best allowed targets
            by ``tr(P_1:3)``, those the earlier sensors took last.
        base: the base policy (:data:`BASES`).
        objective: what a candidate's simulated steps are scored by: ``"trace"``, the mean
            trace summed over them (lower is better); ``"custody"``, the targets out of custody
            at the end of the simulation (fewer is better; the summed mean trace breaks ties),
            for scenarios that track custody: a sum of traces does not see a threshold, and a
            target about to cross it may have a small trace now.

    Raises:
        PolicyError: a bad argument, or ``objective="custody"`` on a scenario that tracks no
            custody (:meth:`check`).

    Example:
        >>> policy = RolloutPolicy(horizon=4, candidates=2, base="coordinated_greedy")
        >>> policy.name, policy.centralised_only, policy.horizon
        ('rollout', True, 4)
        >>> RolloutPolicy(base="random")
        Traceback (most recent call last):
        ...
        ssa_marl.errors.PolicyError: rollout: base must be one of greedy, coordinated_greedy, ...
    """

    name = "rollout"
    centralised_only = True

    def __init__(
        self, horizon: int = 3, candidates: int = 3, base: str = "greedy", objective: str = "trace"
    ) -> None:
        super().__init__()
        if not (isinstance(horizon, int) and horizon >= 1):
            raise PolicyError(f"rollout: horizon must be an integer >= 1, got {horizon!r}")
        if not (isinstance(candidates, int) and candidates >= 1):
            raise PolicyError(f"rollout: candidates must be an integer >= 1, got {candidates!r}")
        if base not in BASES:
            raise PolicyError(f"rollout: base must be one of {', '.join(BASES)}, got {base!r}")
        if objective not in OBJECTIVES:
            raise PolicyError(
                f"rollout: objective must be one of {', '.join(OBJECTIVES)}, got {objective!r}"
            )
        self.horizon, self.candidates, self.base = horizon, candidates, base
        self.objective = objective
        self.masks = Masks()

    def check(self, scenario, scheme: str) -> None:
        """Keep the scenario's mask rule, which the simulated steps follow.

        Args:
            scenario: the :class:`~ssa_marl.scenario.Scenario` to be run.
            scheme: ``"centralised"`` (the decentralised scheme is refused before this).

        Raises:
            PolicyError: ``objective="custody"`` and the scenario has no
                ``custody_threshold_km2``.
        """
        if self.objective == "custody" and scenario.custody_threshold_km2 is None:
            raise PolicyError(f"rollout: objective=custody needs a scenario that tracks custody; "
                              f"{scenario.name!r} has no custody_threshold_km2")  # fmt: skip
        self.masks = scenario.masks

    def _cost(self, model: WorldState, first: np.ndarray) -> np.ndarray:
        """``[E]`` the mean trace summed over ``H`` simulated steps from ``model``, the first
        step with the joint actions ``first [E, M]``, the rest with the base policy; with the
        custody objective, ``[2, E]``: the targets out of custody at the end, then that sum."""
        episodes = first.shape[0]
        batch = stack([model] * episodes)
        rngs = [np.random.default_rng(0) for _ in range(episodes)]  # common random numbers
        cost = np.zeros(episodes)
        actions = first
        for k in range(self.horizon):
            if batch.done:
                break
            if k:
                actions = base_actions(
                    batch.state, allowed_actions_batch(batch.state, self.masks, episodes), self.base
                )
            batch, _ = transition_batch(batch, actions, rngs)
            cost += trace_pos(batch.state.bank.P).reshape(episodes, -1).mean(axis=1)
        if self.objective == "custody":
            lost = (~batch.state.custody).reshape(episodes, -1).sum(axis=1)
            return np.stack([lost.astype(float), cost])
        return cost

    def _best(self, cost: np.ndarray) -> int:
        """The index of the lowest cost (lexicographic for the custody objective; the
        first of equals)."""
        return int(np.lexsort(cost[::-1])[0]) if cost.ndim == 2 else int(np.argmin(cost))

    def act_joint(self, observations: Any, masks: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        """The rollout's joint action.

        Args:
            observations: not read.
            masks: ``[M, N + 1]`` bool, each sensor's allowed actions.
            info: the tasker's info; its ``"view"`` gives the estimated world
                (``view.model``).

        Returns:
            ``[M]`` int64 actions.

        Raises:
            PolicyError: the view has no estimated world.
        """
        view, model = estimated_model(info, self.name)
        chosen = base_actions(model, masks.T[None], self.base)[0]
        trace = view.trace_pos_km2
        for m in range(masks.shape[0]):
            allowed = np.flatnonzero(masks[m, 1:]) + 1
            taken = np.isin(allowed, chosen[:m])  # the earlier sensors' targets go last
            ranked = allowed[np.lexsort((-trace[allowed - 1], taken))]
            options = list(dict.fromkeys([int(chosen[m]), *ranked[: self.candidates].tolist()]))
            if len(options) == 1:
                continue
            first = np.repeat(chosen[None], len(options), axis=0)
            first[:, m] = options
            chosen = first[self._best(self._cost(model, first))]
        return chosen
