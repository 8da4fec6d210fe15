"""Benchmark tasking heuristics (dissertation Sec. 3.7, 5.4) and two additions.

All read only estimated quantities: the action mask and
:class:`~ssa_marl.envs.view.CatalogueView`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.optimize import linear_sum_assignment

from ssa_marl.policies.base import CatalogueView, Policy, argmax_random_tie
from ssa_marl.sim.forecast import pass_structure

NULL_ACTION_SUBSIDY = np.nextafter(0.0, 1.0)
"""epsilon_na of Eq. 3.12: the smallest positive float, so null wins only when nothing else can."""


class NullPolicy(Policy):
    """Always the null action where it is allowed (else the first allowed action): the floor."""

    name = "null"

    def act(self, observation, mask, info) -> int:
        return 0 if mask[0] else int(np.flatnonzero(mask)[0])


class RandomPolicy(Policy):
    """Eq. 3.11 / 5.19: uniform over the allowed actions, the null action included if allowed."""

    name = "random"

    def act(self, observation, mask, info) -> int:
        return int(self.rng.choice(np.flatnonzero(mask)))


def greedy_values(trace_km2: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Eq. 3.12 / 5.20 action values ``[N + 1]``: null epsilon_na, allowed targets tr(P_1:3)."""
    values = np.where(mask[1:], trace_km2, -np.inf)
    return np.concatenate([[NULL_ACTION_SUBSIDY if mask[0] else -np.inf], values])


class GreedyPolicy(Policy):
    """Eq. 3.12 / 5.20: the allowed target with the largest tr(P_1:3); ties at random; null only
    when no target is allowed."""

    name = "greedy"

    def act(self, observation, mask, info) -> int:
        view: CatalogueView = info["view"]
        return argmax_random_tie(greedy_values(view.trace_pos_km2, mask), self.rng)


class CoordinatedGreedyPolicy(Policy):
    """Centralised only: the assignment of *distinct* targets to sensors that maximises the summed
    tr(P_1:3) (``scipy.optimize.linear_sum_assignment``); null where a sensor has nothing left.

    A sensor whose null action is masked (wasted-action mask) but that lost every target it sees to
    other sensors falls back to its greedy choice (a duplicate is then unavoidable).
    """

    name = "coordinated_greedy"
    centralised_only = True

    def act_joint(self, observations, masks: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        view: CatalogueView = info["view"]
        num_sensors = masks.shape[0]
        allowed = masks[:, 1:]  # [M, N]
        trace = view.trace_pos_km2
        actions = np.zeros(num_sensors, dtype=np.int64)
        rows = np.flatnonzero(allowed.any(axis=1))
        if rows.size:
            # Scale into [1, 2] so that any allowed pair beats any forbidden one (weight 0).
            weights = np.where(allowed[rows], 1.0 + trace / max(trace.max(), 1e-300), 0.0)
            r, c = linear_sum_assignment(weights, maximize=True)
            ok = weights[r, c] > 0
            actions[rows[r[ok]]] = c[ok] + 1
        for m in np.flatnonzero((actions == 0) & ~masks[:, 0]):
            actions[m] = argmax_random_tie(greedy_values(trace, masks[m]), self.rng)
        return actions


class ForecastGreedyPolicy(Policy):
    """Greedy weighted by the access-window forecast (a new heuristic; ``docs/policies.md``).

    Score of an allowed target ``n`` at step ``k``::

        tr(P_1:3^n) * (gap_n + dt) / r_n

    ``r_n``: forecast steps left in its current pass (1 if the forecast misses a pass that the
    estimate sees now); ``gap_n``: forecast time from the end of that pass to the next window (to
    the end of the episode if none, 0 if the pass outlasts the episode). A target about to leave
    view for a long time is urgent; one that stays in view, or comes back soon, can wait.
    """

    name = "forecast_greedy"

    def act(self, observation, mask, info) -> int:
        view: CatalogueView = info["view"]
        score = self.scores(view)
        values = np.where(mask[1:], score, -np.inf)
        return argmax_random_tie(
            np.concatenate([[NULL_ACTION_SUBSIDY if mask[0] else -np.inf], values]), self.rng
        )

    @staticmethod
    def scores(view: CatalogueView) -> np.ndarray:
        run, gap = pass_structure(
            view.windows_remaining, view.time_to_window_s, view.step, view.horizon_steps, view.dt_s
        )
        return view.trace_pos_km2 * (gap + view.dt_s) / np.maximum(run, 1)
