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

from collections.abc import Callable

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
        outlasts the episode.

    Example:
        >>> import numpy as np
        >>> visible = np.array([[True, True, False, False, True, False]])  # T = 5
        >>> windows, time_to = windows_remaining(visible), time_to_next_window_s(visible, 10.0)
        >>> run, gap_s = pass_structure(windows, time_to, 0, 5, 10.0)
        >>> run.tolist(), gap_s.tolist()  # 2 steps in view, then 20 s until the next window
        ([2], [20.0])
    """
    visible = np.diff(windows[:, ::-1], axis=1, prepend=0)[:, ::-1] > 0  # [N, T+1]
    ahead = visible[:, step:]
    steps = ahead.shape[1]
    run = np.where(~ahead, np.arange(steps), steps).min(axis=1)  # first step out of view
    end_step = step + run  # first step after the pass (> horizon: it outlasts the episode)
    next_in = time_to_s[np.arange(windows.shape[0]), np.minimum(end_step, horizon_steps)]
    until_end = (horizon_steps - end_step + 1) * dt_s
    gap = np.where(np.isfinite(next_in), next_in, until_end)
    return run, np.where(end_step > horizon_steps, 0.0, gap)
