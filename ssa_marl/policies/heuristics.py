"""Benchmark tasking heuristics (dissertation Sec. 3.7 and 5.4: the random and greedy
baselines of its two studies) and additions (a greedy weighted by the access-window forecast,
and the conflict-free assignment of targets to sensors with its greedy special case), with the
null policy as a floor.

All read only estimated quantities: the action mask and
:class:`~ssa_marl.envs.view.CatalogueView`.

Example:
    >>> import ssa_marl
    >>> env = ssa_marl.parallel_env("environment_encoding_study", overrides={"targets.count": 4},
    ...                             catalogue_view=True)
    >>> observations, infos = env.reset(seed=0)
    >>> policy = GreedyPolicy()
    >>> policy.reset(seed=0)
    >>> obs = observations["sensor_0"]
    >>> policy.act(obs["observation"], obs["action_mask"] > 0, infos["sensor_0"])
    1
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.optimize import linear_sum_assignment

from ssa_marl.envs.view import CatalogueView
from ssa_marl.errors import PolicyError
from ssa_marl.policies.base import Policy, argmax_random_tie
from ssa_marl.sim.forecast import pass_structure

NULL_ACTION_SUBSIDY = np.nextafter(0.0, 1.0)
"""epsilon_na of Eq. 3.12 (the greedy value of the null action): the smallest positive float,
so the null action wins only when nothing else can."""


def catalogue_view(info: dict[str, Any], policy: str) -> CatalogueView:
    """The estimated catalogue a heuristic decides on: ``info["view"]``.

    Args:
        info: the info the policy was given.
        policy: the policy's name, for the message.

    Returns:
        The :class:`~ssa_marl.envs.view.CatalogueView`.

    Raises:
        PolicyError: the info has no view (an env created without ``catalogue_view=True``),
            with the fix.

    Example:
        >>> catalogue_view({}, "greedy")
        Traceback (most recent call last):
        ...
        ssa_marl.errors.PolicyError: greedy reads the estimated catalogue, info["view"]: ...
    """
    view = info.get("view")
    if view is None:
        raise PolicyError(
            f'{policy} reads the estimated catalogue, info["view"]: create the env with '
            'catalogue_view=True, or pass {**info, "view": env.catalogue_view()}'
        )
    return view


class NullPolicy(Policy):
    """Always the null action where it is allowed (else the first allowed action): the floor
    any other policy should beat.

    Example:
        >>> import numpy as np
        >>> policy = NullPolicy()
        >>> policy.act(None, np.array([True, True, True]), {})
        0
        >>> policy.act(None, np.array([False, False, True]), {})  # the null action is masked
        2
    """

    name = "null"

    def act(self, observation, mask, info) -> int:
        """The null action (0) if ``mask [N + 1]`` allows it, else the first allowed action;
        ``observation`` and ``info`` are not read."""
        return 0 if mask[0] else int(np.flatnonzero(mask)[0])


class RandomPolicy(Policy):
    """The random baseline (Eq. 3.11 / 5.19): uniform over the allowed actions, the null action
    included if allowed.

    Example:
        >>> import numpy as np
        >>> policy = RandomPolicy()
        >>> policy.reset(seed=0)
        >>> {policy.act(None, np.array([True, False, True, True]), {}) for _ in range(20)}
        {0, 2, 3}
    """

    name = "random"

    def act(self, observation, mask, info) -> int:
        """An allowed action of ``mask [N + 1]``, drawn uniformly with the policy's ``rng``;
        ``observation`` and ``info`` are not read."""
        return int(self.rng.choice(np.flatnonzero(mask)))


def reachable(mask: np.ndarray, info: dict[str, Any]) -> np.ndarray:
    """The allowed actions a sensor can carry out this step: the targets of ``mask [N + 1]``
    it can slew onto and settle within the step (``info["view"].slew_time_s``, column
    ``info["sensor"]``), where it can reach any; else ``mask`` (it then starts a slew).

    Args:
        mask: ``[N + 1]`` bool, the sensor's allowed actions.
        info: its info: ``"view"`` (a :class:`~ssa_marl.envs.view.CatalogueView`) and
            ``"sensor"`` (its index); without either, ``mask`` is returned.

    Returns:
        ``[N + 1]`` bool, a subset of ``mask`` (the null action kept as it is).

    Example:
        >>> import numpy as np
        >>> from types import SimpleNamespace
        >>> view = SimpleNamespace(dt_s=100.0, slew_time_s=np.array([[30.0], [400.0]]))
        >>> reachable(np.array([True, True, True]), {"view": view, "sensor": 0}).tolist()
        [True, True, False]
    """
    view = info.get("view")
    times = getattr(view, "slew_time_s", None)
    if view is None or times is None or "sensor" not in info:
        return mask
    now = np.concatenate([[True], times[:, info["sensor"]] <= view.dt_s]) & mask
    return now if now[1:].any() else mask


def distinct_assignment(allowed: np.ndarray, score: np.ndarray) -> np.ndarray:
    """The assignment of distinct targets to sensors that maximises the summed score
    (``scipy.optimize.linear_sum_assignment``; scores scaled into [1, 2] so that any allowed
    pair beats any forbidden one), 0 where a sensor has no target left.

    Args:
        allowed: ``[M, N]`` bool, which targets each sensor may take.
        score: ``[N]`` the targets' scores, or ``[M, N]`` each sensor's (positive).

    Returns:
        ``[M]`` int64 actions: ``n + 1`` for target ``n``, 0 for none.

    Example:
        >>> import numpy as np
        >>> distinct_assignment(np.array([[True, True], [True, False]]), np.array([5.0, 3.0]))
        array([2, 1])
    """
    actions = np.zeros(allowed.shape[0], dtype=np.int64)
    rows = np.flatnonzero(allowed.any(axis=1))
    if rows.size:
        score = np.broadcast_to(score, allowed.shape)[rows]
        weights = np.where(allowed[rows], 1.0 + score / max(score.max(), 1e-300), 0.0)
        r, c = linear_sum_assignment(weights, maximize=True)
        ok = weights[r, c] > 0
        actions[rows[r[ok]]] = c[ok] + 1
    return actions


def greedy_values(trace_km2: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """The greedy heuristic's action values (Eq. 3.12 / 5.20): an allowed target is worth its
    positional uncertainty, the null action (if allowed) almost nothing.

    Args:
        trace_km2: ``[N]`` the targets' ``tr(P_1:3)`` (km^2).
        mask: ``[N + 1]`` bool, the allowed actions.

    Returns:
        ``[N + 1]`` values: :data:`NULL_ACTION_SUBSIDY` for an allowed null action, the trace
        for an allowed target, ``-inf`` for a masked action.

    Example:
        >>> import numpy as np
        >>> greedy_values(np.array([5.0, 3.0]), np.array([True, False, True])).tolist()
        [5e-324, -inf, 3.0]
    """
    values = np.where(mask[1:], trace_km2, -np.inf)
    return np.concatenate([[NULL_ACTION_SUBSIDY if mask[0] else -np.inf], values])


class GreedyPolicy(Policy):
    """The greedy baseline (Eq. 3.12 / 5.20): the allowed target with the largest positional
    uncertainty ``tr(P_1:3)``; ties at random; the null action only when no target is allowed.
    With slew limits, the allowed targets it can measure this step come first (:func:`reachable`).

    Example:
        >>> import numpy as np
        >>> from types import SimpleNamespace
        >>> info = {"view": SimpleNamespace(trace_pos_km2=np.array([5.0, 3.0, 9.0]))}
        >>> GreedyPolicy().act(None, np.array([True, True, True, False]), info)  # 9.0 is masked
        1
    """

    name = "greedy"

    def act(self, observation, mask, info) -> int:
        """The allowed action of ``mask [N + 1]`` with the largest :func:`greedy_values`, from
        ``info["view"].trace_pos_km2``, among the :func:`reachable` ones; ``observation`` is not
        read."""
        view = catalogue_view(info, self.name)
        return argmax_random_tie(greedy_values(view.trace_pos_km2, reachable(mask, info)), self.rng)


class AssignmentPolicy(Policy):
    """Centralised and conflict-free: each step, the assignment of *distinct* targets to sensors
    that maximises the summed score (``scipy.optimize.linear_sum_assignment`` over sensors x
    targets); a sensor with no target left stays idle (the null action).

    Scores (``score``): ``trace``, the positional uncertainty ``tr(P_1:3)`` greedy ranks by
    (:class:`CoordinatedGreedyPolicy` is this one); ``forecast`` (the default), that uncertainty
    weighted by the access-window forecast as :class:`ForecastGreedyPolicy` weighs it, so a
    target about to leave view for long goes first. Where slew limits apply, the targets a sensor
    can measure this step come first (:func:`reachable`). A sensor whose null action is masked
    (wasted-action mask) but that lost every target it sees to other sensors falls back to its
    greedy choice (a duplicate is then unavoidable). It needs every sensor's decision at once, so
    the decentralised scheme refuses it.

    Args:
        score: ``"forecast"`` or ``"trace"``.

    Example:
        >>> import numpy as np
        >>> from types import SimpleNamespace
        >>> info = {"view": SimpleNamespace(trace_pos_km2=np.array([5.0, 3.0, 1.0]))}
        >>> masks = np.array([[True, True, True, False], [True, True, False, True]])  # [M, N + 1]
        >>> AssignmentPolicy(score="trace").act_joint(None, masks, info).tolist()  # greedy: [1, 1]
        [2, 1]
    """

    name = "assignment"
    centralised_only = True
    SCORES = ("forecast", "trace")

    def __init__(self, score: str = "forecast") -> None:
        super().__init__()
        if score not in self.SCORES:
            raise PolicyError(
                f"{self.name}: score must be one of {', '.join(self.SCORES)}, got {score!r}"
            )
        self.score = score

    def scores(self, view: CatalogueView) -> np.ndarray:
        """``[N]`` every target's score now (masked or not): the trace, or the forecast-weighted
        trace of :meth:`ForecastGreedyPolicy.scores`."""
        if self.score == "trace":
            return view.trace_pos_km2
        return ForecastGreedyPolicy.scores(view)

    def act_joint(self, observations, masks: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        """The joint action of distinct targets with the largest summed score.

        Args:
            observations: not read.
            masks: ``[M, N + 1]`` bool, each sensor's allowed actions.
            info: the tasker's info; its ``"view"`` gives the catalogue.

        Returns:
            ``[M]`` int64 actions (0 where a sensor has no target left).
        """
        view = catalogue_view(info, self.name)
        num_sensors = masks.shape[0]
        masks = np.stack([reachable(masks[m], {**info, "sensor": m}) for m in range(num_sensors)])
        score = self.scores(view)
        actions = distinct_assignment(masks[:, 1:], score)
        for m in np.flatnonzero((actions == 0) & ~masks[:, 0]):
            actions[m] = argmax_random_tie(greedy_values(score, masks[m]), self.rng)
        return actions


class CoordinatedGreedyPolicy(AssignmentPolicy):
    """Centralised only: the assignment of *distinct* targets to sensors that maximises the summed
    tr(P_1:3) (:class:`AssignmentPolicy` with ``score="trace"``); null where a sensor has nothing
    left.

    Example:
        >>> import numpy as np
        >>> from types import SimpleNamespace
        >>> info = {"view": SimpleNamespace(trace_pos_km2=np.array([5.0, 3.0, 1.0]))}
        >>> masks = np.array([[True, True, True, False], [True, True, False, True]])  # [M, N + 1]
        >>> CoordinatedGreedyPolicy().act_joint(None, masks, info).tolist()  # greedy: [1, 1]
        [2, 1]
    """

    name = "coordinated_greedy"

    def __init__(self) -> None:
        super().__init__(score="trace")


class ForecastGreedyPolicy(Policy):
    """Greedy weighted by the access-window forecast (a new heuristic; ``docs/policies.md``).

    Score of an allowed target ``n`` at step ``k``::

        tr(P_1:3^n) * (gap_n + dt) / r_n

    ``r_n``: forecast steps left in its current pass (1 if the forecast misses a pass that the
    estimate sees now); ``gap_n``: forecast time from the end of that pass to the next window (to
    the end of the episode if none, 0 if the pass outlasts the episode). A target about to leave
    view for a long time is urgent; one that stays in view, or comes back soon, can wait.

    Example:
        >>> import ssa_marl
        >>> env = ssa_marl.parallel_env("environment_encoding_study",
        ...                             overrides={"targets.count": 4}, catalogue_view=True)
        >>> observations, infos = env.reset(seed=0)
        >>> policy = ForecastGreedyPolicy()
        >>> policy.reset(seed=0)
        >>> (-policy.scores(infos["sensor_0"]["view"])).argsort().tolist()  # most urgent first
        [0, 1, 2, 3]
        >>> obs = observations["sensor_0"]
        >>> policy.act(obs["observation"], obs["action_mask"] > 0, infos["sensor_0"])
        1
    """

    name = "forecast_greedy"

    def act(self, observation, mask, info) -> int:
        """The allowed target of ``mask [N + 1]`` with the largest :meth:`scores` of
        ``info["view"]`` (ties at random), among the :func:`reachable` ones; the null action only
        when no target is allowed; ``observation`` is not read."""
        view = catalogue_view(info, self.name)
        mask = reachable(mask, info)
        score = self.scores(view)
        values = np.where(mask[1:], score, -np.inf)
        return argmax_random_tie(
            np.concatenate([[NULL_ACTION_SUBSIDY if mask[0] else -np.inf], values]), self.rng
        )

    @staticmethod
    def scores(view: CatalogueView) -> np.ndarray:
        """Every target's score ``tr(P_1:3) * (gap + dt) / max(run, 1)``.

        Args:
            view: the :class:`~ssa_marl.envs.view.CatalogueView` now.

        Returns:
            ``[N]`` scores (km^2 s), masked or not.
        """
        run, gap = pass_structure(
            view.windows_remaining, view.time_to_window_s, view.step, view.horizon_steps, view.dt_s
        )
        return view.trace_pos_km2 * (gap + view.dt_s) / np.maximum(run, 1)
