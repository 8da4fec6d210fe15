"""Access-window forecasts (dissertation Algorithms 1 and 2: the windows remaining and the
time to the next window of every target), vectorised over targets.

``visible[n, k]`` (Eq. 5.9's Theta, the forecast visibility indicator) says whether target
``n``'s *estimated* position, moved forward with the filter's dynamics to step ``k``, is
visible to any sensor. From it:

* windows remaining ``W[n, k] = sum_{j >= k} visible[n, j]`` (Eq. 5.4, Algorithm 1: the
  reversed cumulative sum, the current step included);
* time to next window ``U[n, k] = dt * (first j >= k with visible[n, j]) - k dt`` (Eq. 5.10,
  Algorithm 2), ``inf`` when no window remains (Algorithm 2 as printed initialises its counter
  once for all targets, so one target's count leaks into the next; here each target starts
  from "no window");
* and, from both at one step, the pass structure: the forecast steps left in the current pass
  and the gap that follows it (:func:`pass_structure`, what ``forecast_greedy`` weighs).
"""

from __future__ import annotations

import weakref
from collections.abc import Callable
from typing import Any

import numpy as np

from ssa_marl.physics.propagators import Propagator, two_body


def forecast_visibility(
    estimates: np.ndarray,
    start_step: int,
    horizon_steps: int,
    dt_s: float,
    visibility_at: Callable[[np.ndarray, float], np.ndarray],
    dynamics: Propagator = two_body,
) -> np.ndarray:
    """Forecast, step by step to the horizon, whether each estimate will be visible.

    Args:
        estimates: ``[N, 6]`` ECI state estimates (km, km/s) at step ``start_step``.
        start_step: the step ``k0`` the estimates are at.
        horizon_steps: ``T``, the last step of the episode.
        dt_s: the time step (s); step ``k`` is at time ``k * dt_s``.
        visibility_at: ``(positions [N, 3] km, time_s) -> [N, M]`` visibility values, > 0
            where visible from a site (the Earth model's ``visibility``).
        dynamics: the propagator that moves the estimates one step,
            ``(states [N, 6], dt_s) -> (states, degenerate flags)`` (the filter's; default
            two-body).

    Returns:
        ``visible [N, T + 1]`` bool: whether estimate ``n`` moved to step ``k`` is visible
        from any site; ``False`` before ``start_step`` (the past is not forecast).

    Example:
        >>> import numpy as np
        >>> def drift(x, dt_s):  # positions move with their velocities
        ...     return x + np.hstack([x[:, 3:] * dt_s, 0 * x[:, 3:]]), np.zeros(len(x), bool)
        >>> x = np.array([[0.0, 0, 0, 1.0, 0, 0]])  # x = 0 km at step 1, moving at 1 km/s
        >>> beyond_2_km = lambda pos, time_s: pos[:, :1] - 2.0  # one "site": sees x > 2 km
        >>> forecast_visibility(x, 1, 5, 1.0, beyond_2_km, drift).astype(int).tolist()
        [[0, 0, 0, 0, 1, 1]]
    """
    count = estimates.shape[0]
    visible = np.zeros((count, horizon_steps + 1), dtype=bool)
    x = estimates
    for k in range(start_step, horizon_steps + 1):
        if k > start_step:
            x = dynamics(x, dt_s)[0]
        visible[:, k] = (visibility_at(x[:, :3], k * dt_s) > 0).any(axis=1)
    return visible


def windows_remaining(visible: np.ndarray) -> np.ndarray:
    """Algorithm 1, the windows remaining: how many forecast visible steps are left.

    Args:
        visible: ``[N, K]`` bool forecast visibility (:func:`forecast_visibility`).

    Returns:
        ``W [N, K]`` int64: the number of visible steps from step ``k`` (included) to the
        horizon.

    Example:
        >>> import numpy as np
        >>> windows_remaining(np.array([[True, False, True, True, False]])).tolist()
        [[3, 2, 2, 1, 0]]
    """
    return np.cumsum(visible[:, ::-1], axis=1, dtype=np.int64)[:, ::-1]


def time_to_next_window_s(visible: np.ndarray, dt_s: float) -> np.ndarray:
    """Algorithm 2, the time to the next window: how long until a target is visible again.

    Args:
        visible: ``[N, K]`` bool forecast visibility (:func:`forecast_visibility`).
        dt_s: the time step (s).

    Returns:
        ``U [N, K]`` float (s): the time from step ``k`` to the first visible step ``>= k``;
        0 when visible at ``k``, ``inf`` when no visible step is left.

    Example:
        >>> import numpy as np
        >>> time_to_next_window_s(np.array([[False, True, False, False]]), 100.0).tolist()
        [[100.0, 0.0, inf, inf]]
    """
    steps = visible.shape[1]
    idx = np.where(visible, np.arange(steps), steps)
    nxt = np.minimum.accumulate(idx[:, ::-1], axis=1)[:, ::-1]
    out = (nxt - np.arange(steps)) * float(dt_s)
    return np.where(nxt >= steps, np.inf, out)


def pass_tables(
    windows: np.ndarray, time_to_s: np.ndarray, horizon_steps: int, dt_s: float
) -> tuple[np.ndarray, np.ndarray]:
    """The pass structure of every target at every step (:func:`pass_structure` for all ``k``
    at once).

    Args:
        windows: ``[N, T + 1]`` windows remaining (:func:`windows_remaining`).
        time_to_s: ``[N, T + 1]`` time to the next window (s; :func:`time_to_next_window_s`).
        horizon_steps: ``T``, the last step of the episode.
        dt_s: the time step (s).

    Returns:
        ``(run, gap_s)``, both ``[N, T + 1]``: column ``k`` is :func:`pass_structure` at step
        ``k``.

    Example:
        >>> import numpy as np
        >>> visible = np.array([[True, True, False, False, True, False]])  # T = 5
        >>> windows, time_to = windows_remaining(visible), time_to_next_window_s(visible, 10.0)
        >>> run, gap_s = pass_tables(windows, time_to, 5, 10.0)
        >>> run.tolist(), gap_s.tolist()
        ([[2, 1, 0, 0, 1, 0]], [[20.0, 20.0, 20.0, 10.0, 10.0, 10.0]])
    """
    count, steps = windows.shape
    k = np.arange(steps)
    # Visible at k when a window is counted at k and not from k + 1 on (W[T + 1] = 0).
    visible = windows > np.concatenate([windows[:, 1:], np.zeros((count, 1), windows.dtype)], 1)
    out = np.where(visible, steps, k)  # the steps out of view (steps: never)
    end_step = np.minimum.accumulate(out[:, ::-1], axis=1)[:, ::-1]  # first one out, >= k
    next_in = np.take_along_axis(time_to_s, np.minimum(end_step, horizon_steps), axis=1)
    until_end = (horizon_steps - end_step + 1) * float(dt_s)
    gap = np.where(np.isfinite(next_in), next_in, until_end)
    return end_step - k, np.where(end_step > horizon_steps, 0.0, gap)


def _frozen_owner(a: np.ndarray) -> np.ndarray | None:
    """The read-only array whose data ``a`` is, whole (``a`` itself, or the base it is a full
    view of), or ``None``: data that may still change."""
    owner = a
    while isinstance(owner.base, np.ndarray):
        owner = owner.base
    same = (owner.shape, owner.strides, owner.__array_interface__["data"][0]) == (
        a.shape, a.strides, a.__array_interface__["data"][0])  # fmt: skip
    return owner if same and not owner.flags.writeable else None


class _PassMemo:
    """The :func:`pass_tables` of the forecast arrays of the worlds alive, so that a step's
    :func:`pass_structure` reads a column instead of scanning the horizon. Only read-only
    arrays are remembered (the world freezes its forecasts, :func:`freeze`; a view of them
    counts as them), so an entry cannot go stale; it goes when its arrays do."""

    def __init__(self) -> None:
        self._tables: dict[tuple[int, int], tuple[Any, Any, int, float, np.ndarray, np.ndarray]]
        self._tables = {}

    def __call__(self, windows, time_to_s, horizon_steps: int, dt_s: float):
        owners = _frozen_owner(windows), _frozen_owner(time_to_s)
        if owners[0] is None or owners[1] is None:
            return pass_tables(windows, time_to_s, horizon_steps, dt_s)
        key = (id(owners[0]), id(owners[1]))
        entry = self._tables.get(key)
        if (entry is None or entry[0]() is not owners[0] or entry[1]() is not owners[1]
                or entry[2:4] != (horizon_steps, dt_s)):  # fmt: skip
            run, gap = pass_tables(windows, time_to_s, horizon_steps, dt_s)
            forget = lambda _ref, key=key: self._tables.pop(key, None)  # noqa: E731
            entry = (weakref.ref(owners[0], forget), weakref.ref(owners[1], forget),
                     horizon_steps, dt_s, run, gap)  # fmt: skip
            self._tables[key] = entry
        return entry[4], entry[5]


_pass_memo = _PassMemo()


def freeze(windows: np.ndarray, time_to_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The forecast arrays made read-only (copied first where one is a view): they are never
    written in place (a new forecast is a new array), and :func:`pass_structure` remembers the
    pass tables of read-only ones.

    Args:
        windows: ``[N, T + 1]`` windows remaining (:func:`windows_remaining`).
        time_to_s: ``[N, T + 1]`` time to the next window (s; :func:`time_to_next_window_s`).

    Returns:
        ``(windows, time_to_s)``, read-only, each owning its data.

    Example:
        >>> import numpy as np
        >>> windows, time_to = freeze(np.arange(4)[::-1], np.zeros(4))
        >>> windows.flags.writeable, windows.base is None, windows.tolist()
        (False, True, [3, 2, 1, 0])
    """
    out = tuple(a if a.base is None else a.copy() for a in (windows, time_to_s))
    for a in out:
        a.flags.writeable = False
    return out[0], out[1]


def pass_structure(
    windows: np.ndarray, time_to_s: np.ndarray, step: int, horizon_steps: int, dt_s: float
) -> tuple[np.ndarray, np.ndarray]:
    """The current pass of every target at ``step``, and the gap after it.

    Args:
        windows: ``[N, T + 1]`` windows remaining (:func:`windows_remaining`).
        time_to_s: ``[N, T + 1]`` time to the next window (s; :func:`time_to_next_window_s`).
        step: the current step ``k``.
        horizon_steps: ``T``, the last step of the episode.
        dt_s: the time step (s).

    Returns:
        ``(run, gap_s)``, both ``[N]``: ``run`` (int) the forecast steps left in the current
        pass, step ``k`` included (0 when the forecast does not see the target now);
        ``gap_s`` the forecast time (s) from the end of that pass (from now, if not in view)
        to the next window: until the end of the episode if none comes, 0 if the pass
        outlasts the episode. Of read-only (:func:`freeze`) arrays, the columns of their
        :func:`pass_tables`, computed once.

    Example:
        >>> import numpy as np
        >>> visible = np.array([[True, True, False, False, True, False]])  # T = 5
        >>> windows, time_to = windows_remaining(visible), time_to_next_window_s(visible, 10.0)
        >>> run, gap_s = pass_structure(windows, time_to, 0, 5, 10.0)
        >>> run.tolist(), gap_s.tolist()  # 2 steps in view, then 20 s until the next window
        ([2], [20.0])
    """
    run, gap = _pass_memo(windows, time_to_s, horizon_steps, dt_s)
    return run[:, step], gap[:, step]
