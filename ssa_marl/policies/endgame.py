"""A planner for the final mean trace P̄(T): :class:`EndgamePolicy` plans every target's last
measurement before the horizon on a linear model of its covariance
(:mod:`ssa_marl.estimation.linearised`), from the estimates only
(:func:`~ssa_marl.policies.planners.estimated_model`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import linear_sum_assignment
from scipy.special import ndtr

from ssa_marl.estimation.linearised import (
    full_state_posterior,
    horizon_maps,
    predict_covariances,
    trace_at_horizon,
    transition_matrices,
)
from ssa_marl.policies.base import Policy, PolicyError
from ssa_marl.policies.heuristics import ForecastGreedyPolicy, distinct_assignment, reachable
from ssa_marl.policies.planners import estimated_model
from ssa_marl.sim.state import WorldState, trace_pos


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
        usable = margin > 0
        usable[:, 0] = allowed  # now: what the masks allow, at even odds on the edge
        sigma_km = np.sqrt(trace_pos(priors[:steps])).T  # [N, K]
        odds = np.where(usable, ndtr(confidence * np.maximum(margin, 0.0) / sigma_km[..., None]),
                        0.0)  # fmt: skip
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
