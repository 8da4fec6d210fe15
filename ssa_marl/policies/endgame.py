"""A planner for the final mean trace P̄(T): :class:`EndgamePolicy` plans every target's last
measurement before the horizon on a linear model of its covariance
(:mod:`ssa_marl.estimation.linearised`), from the estimates only
(:func:`~ssa_marl.policies.planners.estimated_model`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import linear_sum_assignment
from scipy.special import ndtr

from ssa_marl.envs.view import CatalogueView
from ssa_marl.errors import PolicyError
from ssa_marl.estimation.linearised import (
    full_state_posterior,
    horizon_maps,
    measurement_jacobians,
    measurement_posterior,
    predict_covariances,
    trace_at_horizon,
    transition_matrices,
)
from ssa_marl.policies.base import Policy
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
    4. gives the sensors left free the targets their fix now helps most: ``fill="value"``, the
       reduction of the final trace that a fix now adds to the target's planned last fix (a
       better orbit before it), or ``fill="forecast"``,
       :class:`~ssa_marl.policies.heuristics.AssignmentPolicy`'s forecast-weighted trace. The
       default, ``"auto"``, is what measured best: ``value`` where every site measures the full
       state (the masking study), ``forecast`` elsewhere (the public catalogue's radars and
       telescopes; ``docs/policies.md``).

    ``slots="independent"`` drops step 3's constraint of one target per slot (the ablation of
    ``docs/policies.md``): each target plans its own best slot, and of the targets planned for
    one sensor now, the one its fix helps most is taken.

    A full-state fix leaves ``P - P (P + R)^-1 P``; a radar's or a telescope's (``range_az_el``,
    ``ra_dec``) is linearised at the forecast geometry of its site and step,
    ``P - P H^T (H P H^T + R)^-1 H P``
    (:func:`~ssa_marl.estimation.linearised.measurement_posterior`), so a slot's value depends
    on its sensor: angles alone leave the range unknown. Slews and sensor constraints are
    respected through the masks and the visibility forecast. It optimises the trace at the
    horizon, not its time average (``coordination-v1``'s metric).

    Args:
        confidence: scales the visibility margins in the sighting probabilities (larger trusts
            the forecast more).
        fill: ``"auto"``, ``"value"`` or ``"forecast"``, what the free sensors are given.
        slots: ``"assignment"`` (one target per slot) or ``"independent"`` (the ablation).

    Raises:
        PolicyError: a bad argument.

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
    FILLS = ("auto", "value", "forecast")
    SLOTS = ("assignment", "independent")

    def __init__(
        self, confidence: float = 1.0, fill: str = "auto", slots: str = "assignment"
    ) -> None:
        super().__init__()
        if not (isinstance(confidence, int | float) and confidence > 0):
            raise PolicyError(f"endgame: confidence must be a number > 0, got {confidence!r}")
        if fill not in self.FILLS:
            raise PolicyError(f"endgame: fill must be one of {', '.join(self.FILLS)}, got {fill!r}")
        if slots not in self.SLOTS:
            raise PolicyError(
                f"endgame: slots must be one of {', '.join(self.SLOTS)}, got {slots!r}"
            )
        self.confidence, self.fill, self.slots = float(confidence), fill, slots
        self._episode: _EndgameEpisode | None = None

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
        if self._episode is None or self._episode.start > model.step:
            self._episode = _EndgameEpisode(model)
        return self._episode.plan(
            model, masks[:, 1:].T, self.confidence, self.slots == "independent"
        )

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
            actions[free] = self._fill(plan, view, allowed, observations, info)[free]
        return actions

    def _fill(
        self,
        plan: EndgamePlan,
        view: CatalogueView,
        allowed: np.ndarray,
        observations: Any,
        info: dict[str, Any],
    ) -> np.ndarray:
        """``[M]`` the free sensors' actions (``n + 1``; 0: none) from ``allowed [M, N]``, the
        targets each may take (none for a sensor the plan took; the plan's targets of this step
        taken out): the distinct targets of largest :attr:`fill` score."""
        fill = self.fill
        if fill == "auto":
            fill = "forecast" if plan.sensors_differ else "value"
        score = plan.investment() if fill == "value" else ForecastGreedyPolicy.scores(view)
        return distinct_assignment(allowed, np.maximum(score, 1e-300))


FORECAST_TOLERANCE_KM = 1.0
"""How far an estimate may move from where the sighting forecast has it before its row is
forecast again (a measurement moves it; the filter's prediction hardly does)."""


class _EndgameEpisode:
    """One episode's tables for :class:`EndgamePolicy`, from the first step it plans: the STMs
    along the estimated orbits, the maps to the horizon, the sighting forecast and, where a site
    does not measure the full state, its measurement Jacobians along the forecast. The forecast
    states are the first estimates moved ahead; when an estimate moves (a measurement), its row
    is shifted by the STMs (the deviation is km on orbits of thousands) and its sightings are
    computed again (its Jacobians are kept: km change a site's view of an orbit little)."""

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
        self.H: np.ndarray | None = None  # [N, K0, M, p, 6] linearised sites' Jacobians
        self.R: np.ndarray | None = None  # [M, p, p] their noises
        if not cfg.full_state_only:
            self._linearise(times)

    def _linearise(self, times: np.ndarray) -> None:
        """Every site's measurement Jacobians along the forecast states, padded to the largest
        measurement (rows of zeros with unit noise measure nothing)."""
        cfg, models = self.config, self.config.measurement_models
        p = max(6 if m.linear else m.dim for m in models)
        count, steps = self.states.shape[:2]
        self.H = np.zeros((count, steps, len(models), p, 6))
        self.R = np.broadcast_to(np.eye(p), (len(models), p, p)).copy()
        for m, site_model in enumerate(models):
            noise = cfg.R if site_model.linear else site_model.R
            self.R[m, : len(noise), : len(noise)] = noise
            if site_model.linear:
                self.H[:, :, m, :6] = np.eye(6)
        for j, time_s in enumerate(times):
            frames = cfg.site_frames(time_s)
            for m, site_model in enumerate(models):
                if not site_model.linear:
                    self.H[:, j, m, : site_model.dim] = measurement_jacobians(
                        site_model, self.states[:, j], frames[m]
                    )

    def posterior(
        self, P: np.ndarray, target: np.ndarray, step: np.ndarray, sensor: np.ndarray
    ) -> np.ndarray:
        """``[..., 6, 6]`` the covariances ``P`` after a fix of ``target`` by ``sensor`` at
        ``step`` (of the tables; index arrays broadcast together)."""
        if self.H is None or self.R is None:
            shape = np.broadcast_shapes(np.shape(target), np.shape(step), np.shape(sensor))
            return np.broadcast_to(full_state_posterior(P, self.config.R), (*shape, 6, 6))
        return measurement_posterior(P, self.H[target, step, sensor], self.R[sensor])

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

    def plan(
        self, model: WorldState, allowed: np.ndarray, confidence: float, independent: bool
    ) -> EndgamePlan:
        """The assignment of targets to (step, sensor) slots from now (``allowed [N, M]``:
        what the sensors may take now; ``independent``: each target its own best slot)."""
        cfg, now = self.config, model.step - self.start
        F = self.F[now:]
        steps, count = F.shape[:2]
        priors = predict_covariances(F, model.bank.P, cfg.Q)  # [K + 1, N, 6, 6]
        margin = self.sightings(model).copy()  # [N, K, M]
        margin[:, 0] = np.where(allowed, np.maximum(margin[:, 0], 0.0), -1.0)
        usable = margin > 0
        usable[:, 0] = allowed  # now: what the masks allow, at even odds on the edge
        sigma_km = np.sqrt(trace_pos(priors[:steps])).T  # [N, K]
        odds = np.where(
            usable, ndtr(confidence * np.maximum(margin, 0.0) / sigma_km[..., None]), 0.0
        )
        final = trace_pos(priors[steps])  # [N] with no further fix
        fixed = np.full(odds.shape, np.nan)  # [N, K, M] the final trace each slot's fix leaves
        if self.H is None:  # a full-state fix leaves the same whichever sensor makes it
            target, step = np.nonzero(odds.any(axis=2))
            post = full_state_posterior(priors[step, target], cfg.R)
            fixed[target, step] = trace_at_horizon(
                self.A[now + step, target], self.c[now + step, target], post
            )[:, None]
        else:
            target, step, sensor = np.nonzero(odds)
            post = self.posterior(priors[step, target], target, now + step, sensor)
            fixed[target, step, sensor] = trace_at_horizon(
                self.A[now + step, target], self.c[now + step, target], post
            )
        # [N, K, M] expected reductions of the final trace
        expected = np.where(odds > 0, np.maximum(final[:, None, None] - fixed, 0.0) * odds, 0.0)
        weights = expected.reshape(count, -1)
        slots = np.flatnonzero(weights.any(axis=0))
        planned = np.full(count, -1)
        sensor = np.full(count, -1)
        at_planned = np.zeros(count)
        if slots.size:
            if independent:
                rows, cols = np.arange(count), weights.argmax(axis=1)
            else:
                rows, cols = linear_sum_assignment(weights[:, slots], maximize=True)
                cols = slots[cols]
            keep = weights[rows, cols] > 0
            rows, cols = rows[keep], cols[keep]
            planned[rows], sensor[rows] = np.divmod(cols, odds.shape[2])
            at_planned[rows] = fixed[rows, planned[rows], sensor[rows]]
        return EndgamePlan(planned, sensor, at_planned, final, margin, odds, priors[0], F,
                           self.A[now:], self.c[now:], cfg.Q,
                           lambda P, n, j, m: self.posterior(P, n, now + j, m),
                           self.H is not None)  # fmt: skip


Posterior = Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray], np.ndarray]
"""``(P [..., 6, 6], target, step from now, sensor) -> [..., 6, 6]`` a fix's posterior."""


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
    posterior: Posterior  # a fix's posterior covariance, by target, step and sensor
    sensors_differ: bool  # whether it depends on the sensor (not in a full-state network)

    def actions_now(self, sensors: int) -> np.ndarray:
        """``[M]`` the targets planned for now (``n + 1``; 0 where none); of several planned
        for one sensor (``slots="independent"``), the one whose fix lowers its final trace
        most."""
        actions = np.zeros(sensors, dtype=np.int64)
        now = np.flatnonzero(self.planned == 0)
        now = now[np.argsort(self.at_planned[now] - self.final[now], kind="stable")]
        _, first = np.unique(self.sensor[now], return_index=True)  # each sensor's best
        actions[self.sensor[now[first]]] = now[first] + 1
        return actions

    def investment(self) -> np.ndarray:
        """``[M, N]`` how much a fix now by each sensor lowers each target's final trace: on
        top of the target's planned last fix where it has one later, else on its own."""
        count, sensors = self.prior.shape[0], self.odds.shape[2]
        targets = np.arange(count)
        later = np.flatnonzero(self.planned > 0)
        steps = self.planned[later]
        score = np.empty((sensors if self.sensors_differ else 1, count))
        for m in range(score.shape[0]):
            post = self.posterior(self.prior, targets, np.array(0), np.array(m))
            score[m] = self.final - trace_at_horizon(self.A[0], self.c[0], post)
            if later.size:
                grown = predict_covariances(self.F[: steps.max(), later], post[later], self.Q)
                twice = trace_at_horizon(
                    self.A[steps, later],
                    self.c[steps, later],
                    self.posterior(
                        grown[steps, np.arange(later.size)], later, steps, self.sensor[later]
                    ),
                )
                score[m, later] = self.at_planned[later] - twice
        return np.broadcast_to(score, (sensors, count))
