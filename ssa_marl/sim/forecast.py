"""Access-window forecasts (dissertation Algorithms 1 and 2), vectorised over targets.

``visible[n, k]`` (Eq. 5.9's Theta) says whether target ``n``'s *estimated* position at step
``k`` is visible to any sensor. From it:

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
    """``visible [N, T+1]``: estimates ``[N, 6]`` at ``start_step`` moved to each later step
    with ``dynamics`` (the filter's), visible where ``visibility_at(positions [N, 3], time_s)
    [N, M]`` (the Earth model's) is positive for any sensor. Columns before ``start_step`` are
    ``False`` (the past is not forecast).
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
    """Algorithm 1: ``[N, K]`` int, number of visible steps from each step to the horizon."""
    return np.cumsum(visible[:, ::-1], axis=1, dtype=np.int64)[:, ::-1]


def time_to_next_window_s(visible: np.ndarray, dt_s: float) -> np.ndarray:
    """Algorithm 2: ``[N, K]`` s until the next visible step (0: visible now, inf: none left)."""
    steps = visible.shape[1]
    idx = np.where(visible, np.arange(steps), steps)
    nxt = np.minimum.accumulate(idx[:, ::-1], axis=1)[:, ::-1]
    out = (nxt - np.arange(steps)) * float(dt_s)
    return np.where(nxt >= steps, np.inf, out)


def pass_structure(
    windows: np.ndarray, time_to_s: np.ndarray, step: int, horizon_steps: int, dt_s: float
) -> tuple[np.ndarray, np.ndarray]:
    """The current pass of every target at ``step``, from the tables ``[N, T+1]``:

    * ``run [N]`` int: forecast steps left in the current pass, this one included (0 when the
      forecast does not see the target now);
    * ``gap_s [N]``: forecast time from the end of that pass (from now, if not in view) to the
      next window; until the end of the episode if none; 0 if the pass outlasts the episode.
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
