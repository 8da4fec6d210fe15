"""Lookahead planners: policies that look ahead on the tasker's own model of the world (the
estimates, never the truth): :class:`RolloutPolicy` simulates it, :class:`EndgamePolicy` plans
every target's last measurement before the horizon on a linear model of its covariance.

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

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import linear_sum_assignment
from scipy.special import ndtr

from ssa_marl.envs.masks import action_masks
from ssa_marl.estimation.linearised import (
    full_state_posterior,
    horizon_maps,
    predict_covariances,
    trace_at_horizon,
    transition_matrices,
)
from ssa_marl.policies.base import CatalogueView, Policy, PolicyError
from ssa_marl.policies.heuristics import (
    ForecastGreedyPolicy,
    catalogue_view,
    distinct_assignment,
    reachable,
)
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
            raise PolicyError(f"rollout: objective must be one of {', '.join(OBJECTIVES)}, "
                              f"got {objective!r}")  # fmt: skip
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
                    batch.state, action_masks(batch.state, self.masks, episodes), self.base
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


class EndgamePolicy(Policy):
    """Plans each target's last measurement before the horizon (centralised only): a planner
    for the final mean trace P̄(T).

    After a full-state fix the covariance regrows from the posterior, so the trace a target ends
    with is set by its last fix and by how well the fixes before it determined its orbit. Each
    step the planner, from the estimates only:

    1. predicts every target's covariance at every step to the horizon and the trace a fix at
       each of those steps would leave at the horizon, by a linear covariance analysis along the
       estimated orbits (:mod:`ssa_marl.estimation.linearised`);
    2. forecasts which sensor sees which target at each of those steps (the estimates moved
       ahead with the filter's dynamics), each sighting weighted by the probability that it
       holds: ``Phi(confidence * v * range / sigma)``, with ``v`` the visibility margin (rad)
       and ``sigma`` the target's predicted position uncertainty;
    3. assigns targets to (sensor, step) slots, at most one slot per target and one target per
       slot, maximising the expected reduction of the summed final trace
       (``scipy.optimize.linear_sum_assignment``), and carries out this step's slots;
    4. gives the sensors left free the targets their fix now helps most: by default
       (``fill="value"``) the reduction of the final trace that a fix now adds to the target's
       planned last fix (a better orbit before it), or (``fill="forecast"``)
       :class:`~ssa_marl.policies.heuristics.AssignmentPolicy`'s forecast-weighted trace.

    Full-state sensors only (the fix's posterior is ``P - P (P + R)^-1 P``); slews and sensor
    constraints are respected through the masks and the visibility forecast. It optimises the
    trace at the horizon, not its time average (``coordination-v1``'s metric).

    Args:
        confidence: scales the visibility margins in the sighting probabilities (larger trusts
            the forecast more).
        fill: ``"value"`` or ``"forecast"``, what the free sensors are given.

    Raises:
        PolicyError: a bad argument, or (:meth:`check`) a scenario with a site that does not
            measure the full state.

    Example:
        >>> import ssa_marl
        >>> tasker = ssa_marl.envs.centralised_tasker(
        ...     "action_masking_study_corrected", catalogue_view=True,
        ...     overrides={"targets.count": 6, "horizon_steps": 20})
        >>> observation, info = tasker.reset(seed=0)
        >>> policy = EndgamePolicy()
        >>> policy.reset(seed=0)
        >>> policy.act_joint(observation, info["action_mask"].reshape(3, -1) > 0, info).shape
        (3,)
    """

    name = "endgame"
    centralised_only = True
    FILLS = ("value", "forecast")

    def __init__(self, confidence: float = 1.0, fill: str = "value") -> None:
        super().__init__()
        if not (isinstance(confidence, int | float) and confidence > 0):
            raise PolicyError(f"endgame: confidence must be a number > 0, got {confidence!r}")
        if fill not in self.FILLS:
            raise PolicyError(f"endgame: fill must be one of {', '.join(self.FILLS)}, got "
                              f"{fill!r}")  # fmt: skip
        self.confidence, self.fill = float(confidence), fill
        self._episode: _EndgameEpisode | None = None

    def check(self, scenario, scheme: str) -> None:
        """Refuse a scenario with a site that does not measure the full state.

        Args:
            scenario: the :class:`~ssa_marl.scenario.Scenario` to be run.
            scheme: ``"centralised"``.

        Raises:
            PolicyError: a site with a radar or optical model, naming it.
        """
        for site in scenario.sensors.sites:
            model = getattr(site, "measurement", None)
            if model is not None and getattr(model, "model", "full_state") != "full_state":
                raise PolicyError(f"endgame plans full-state fixes; site {site.name!r} measures "
                                  f"{model.model}")  # fmt: skip

    def reset(self, seed: int | np.random.SeedSequence | None = None) -> None:
        """Start an episode: a new :attr:`rng`, and the plan's tables forgotten."""
        super().reset(seed)
        self._episode = None

    def plan(self, model: WorldState, masks: np.ndarray) -> EndgamePlan:
        """The plan from the estimated world now (the episode's tables are built at its first
        step planned and kept until :meth:`reset`).

        Args:
            model: the estimated world (``CatalogueView.model``).
            masks: ``[M, N + 1]`` bool, what each sensor may take now.

        Returns:
            The :class:`EndgamePlan`.
        """
        if not model.config.full_state_only:
            raise PolicyError("endgame plans full-state fixes; this world has a radar or optical "
                              "site")  # fmt: skip
        if self._episode is None or self._episode.start > model.step:
            self._episode = _EndgameEpisode(model)
        return self._episode.plan(model, masks[:, 1:].T, self.confidence)

    def act_joint(self, observations: Any, masks: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        """This step's slots of the plan, then the free sensors' fills.

        Args:
            observations: not read.
            masks: ``[M, N + 1]`` bool, each sensor's allowed actions.
            info: the tasker's info; its ``"view"`` gives the estimated world (``view.model``).

        Returns:
            ``[M]`` int64 actions: distinct targets, 0 where a sensor has none left.

        Raises:
            PolicyError: the view has no estimated world.
        """
        view, model = estimated_model(info, self.name)
        sensors = masks.shape[0]
        masks = np.stack([reachable(masks[m], {**info, "sensor": m}) for m in range(sensors)])
        plan = self.plan(model, masks)
        actions = plan.actions_now(sensors)
        free = actions == 0
        if free.any():
            allowed = masks[:, 1:].copy()
            allowed[~free] = False
            allowed[:, actions[~free] - 1] = False
            score = (plan.investment() if self.fill == "value"
                     else ForecastGreedyPolicy.scores(view))  # fmt: skip
            actions[free] = distinct_assignment(allowed, np.maximum(score, 1e-300))[free]
        return actions


FORECAST_TOLERANCE_KM = 1.0
"""How far an estimate may move from where the sighting forecast has it before its row is
forecast again (a measurement moves it; the filter's prediction hardly does)."""


class _EndgameEpisode:
    """One episode's tables for :class:`EndgamePolicy`, from the first step it plans: the STMs
    along the estimated orbits, the maps to the horizon, and the sighting forecast. The forecast
    states are the first estimates moved ahead; when an estimate moves (a measurement), its row
    is shifted by the STMs (the deviation is km on orbits of thousands) and its sightings are
    computed again."""

    def __init__(self, model: WorldState) -> None:
        cfg = self.config = model.config
        self.start = model.step
        steps = cfg.horizon_steps - model.step
        self.F = transition_matrices(cfg.filter_dynamics, model.bank.x, cfg.dt_s, steps)
        self.A, self.c = horizon_maps(self.F, cfg.Q)
        count = model.num_targets
        self.G = np.empty((steps, count, 6, 6))  # [K0, N, 6, 6] STMs from the first step
        self.G[0] = np.eye(6)
        for k in range(1, steps):
            self.G[k] = self.F[k - 1] @ self.G[k - 1]
        self.states = np.empty((count, steps, 6))  # [N, K0, 6] the forecast states
        x = model.bank.x
        for k in range(steps):
            self.states[:, k] = x = x if k == 0 else cfg.filter_dynamics(x, cfg.dt_s)[0]
        times = (self.start + np.arange(steps)) * cfg.dt_s
        self.sites = np.stack([cfg.site_eci_km(time_s) for time_s in times])  # [K0, M, 3]
        self.margin_km = np.zeros((count, steps, cfg.num_sensors))  # [N, K0, M] margin x range
        self._sight(np.arange(count), 0)

    def _sight(self, rows: np.ndarray, now: int) -> None:
        """Compute the sightings of ``rows`` from step ``now`` (of the tables) on."""
        cfg = self.config
        for j in range(now, self.states.shape[1]):
            pos = self.states[rows, j, :3]
            self.margin_km[rows, j] = cfg.visibility(pos, (self.start + j) * cfg.dt_s) * (
                np.linalg.norm(pos[:, None] - self.sites[j][None], axis=-1)
            )

    def sightings(self, model: WorldState) -> np.ndarray:
        """``[N, K, M]`` visibility margins times ranges (km, > 0 visible) from now to the
        horizon."""
        now = model.step - self.start
        deviation = model.bank.x - self.states[:, now]
        rows = np.flatnonzero(np.linalg.norm(deviation[:, :3], axis=1) > FORECAST_TOLERANCE_KM)
        if rows.size:
            back = np.linalg.solve(self.G[now, rows], deviation[rows][..., None])  # [R, 6, 1]
            self.states[rows, now:] += np.swapaxes((self.G[now:, rows] @ back)[..., 0], 0, 1)
            self._sight(rows, now)
        return self.margin_km[:, now:]

    def plan(self, model: WorldState, allowed: np.ndarray, confidence: float) -> EndgamePlan:
        """The assignment of targets to (step, sensor) slots from now (``allowed [N, M]``:
        what the sensors may take now)."""
        cfg, now = self.config, model.step - self.start
        F = self.F[now:]
        steps, count = F.shape[:2]
        priors = predict_covariances(F, model.bank.P, cfg.Q)  # [K + 1, N, 6, 6]
        margin = self.sightings(model).copy()  # [N, K, M]
        margin[:, 0] = np.where(allowed, np.maximum(margin[:, 0], 0.0), -1.0)
        sigma_km = np.sqrt(trace_pos(priors[:steps])).T  # [N, K]
        odds = np.where(margin >= 0, ndtr(confidence * margin / sigma_km[:, :, None]), 0.0)
        odds[:, 1:] *= margin[:, 1:] > 0
        target, step = np.nonzero(odds.any(axis=2))
        final = trace_pos(priors[steps])  # [N] with no further fix
        fixed = trace_at_horizon(self.A[now + step, target], self.c[now + step, target],
                                 full_state_posterior(priors[step, target], cfg.R))  # fmt: skip
        expected = np.zeros(odds.shape)  # [N, K, M] expected reductions of the final trace
        gain = np.maximum(final[target] - fixed, 0.0)  # per visible (target, step)
        expected[target, step] = gain[:, None] * odds[target, step]
        weights = expected.reshape(count, -1)
        slots = np.flatnonzero(weights.any(axis=0))
        planned = np.full(count, -1)
        sensor = np.full(count, -1)
        at_planned = np.zeros(count)
        if slots.size:
            rows, cols = linear_sum_assignment(weights[:, slots], maximize=True)
            keep = weights[rows, slots[cols]] > 0
            rows, cols = rows[keep], slots[cols[keep]]
            planned[rows], sensor[rows] = np.divmod(cols, odds.shape[2])
            lookup = np.full(odds.shape[:2], np.nan)
            lookup[target, step] = fixed
            at_planned[rows] = lookup[rows, planned[rows]]
        return EndgamePlan(planned, sensor, at_planned, final, margin, odds, priors[0], F,
                           self.A[now:], self.c[now:], cfg.Q, cfg.R)  # fmt: skip


@dataclass(frozen=True)
class EndgamePlan:
    """A plan of :class:`EndgamePolicy` (:meth:`EndgamePolicy.plan`): each target's planned last
    fix, and the linear covariance model it was planned on. ``K`` steps from now to the
    horizon."""

    planned: np.ndarray  # [N] steps from now to the planned last fix (-1: none)
    sensor: np.ndarray  # [N] its sensor (-1: none)
    at_planned: np.ndarray  # [N] the final trace the planned fix leaves (km^2)
    final: np.ndarray  # [N] the final trace with no further fix (km^2)
    sightings_km: np.ndarray  # [N, K, M] forecast visibility margin x range (> 0 visible)
    odds: np.ndarray  # [N, K, M] the probability that each sighting holds (0: none forecast)
    prior: np.ndarray  # [N, 6, 6] the covariances now
    F: np.ndarray  # [K, N, 6, 6] one-step STMs from now
    A: np.ndarray  # [K + 1, N, 3, 6] position rows of the STMs to the horizon
    c: np.ndarray  # [K + 1, N] process noise's positional trace to the horizon
    Q: np.ndarray  # [6, 6]
    R: np.ndarray  # [6, 6]

    def actions_now(self, sensors: int) -> np.ndarray:
        """``[M]`` the targets planned for now (``n + 1``; 0 where none)."""
        actions = np.zeros(sensors, dtype=np.int64)
        now = np.flatnonzero(self.planned == 0)
        actions[self.sensor[now]] = now + 1
        return actions

    def investment(self) -> np.ndarray:
        """``[N]`` how much a fix now lowers each target's final trace: on top of its planned
        last fix where it has one later, else on its own."""
        post = full_state_posterior(self.prior, self.R)
        score = self.final - trace_at_horizon(self.A[0], self.c[0], post)
        later = np.flatnonzero(self.planned > 0)
        if later.size:
            steps = self.planned[later]
            grown = predict_covariances(self.F[: steps.max(), later], post[later], self.Q)
            twice = trace_at_horizon(self.A[steps, later], self.c[steps, later],
                                     full_state_posterior(grown[steps, np.arange(later.size)],
                                                          self.R))  # fmt: skip
            score[later] = self.at_planned[later] - twice
        return score
