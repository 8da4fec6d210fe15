"""Action masks (dissertation Sec. 3.4 and 5.3.3): pure functions of the world state.

Masks are ``[(N + 1), M]`` boolean arrays internally: row 0 is the null action, row ``n + 1``
target ``n``, one column per sensor; ``True`` = allowed. The layers, combined by logical AND
(the Hadamard product of Eq. 5.15):

* ``visibility`` (Eq. 3.8 / 5.16): targets whose *estimated* position is visible (``v > 0``);
* ``wasted_action`` (Eq. 5.17): the null action is masked while any target is visible to that
  sensor;
* ``custody`` (Eq. 5.18): targets out of custody are masked.

Whatever the layers, a sensor with no allowed action keeps the null action.
"""

from __future__ import annotations

import numpy as np

from ssa_marl.scenario import Masks
from ssa_marl.sim.world import WorldState


def action_mask(state: WorldState, masks: Masks) -> np.ndarray:
    """``[(N + 1), M]`` bool mask of the allowed actions in ``state``."""
    return action_masks(state, masks, 1)[0]


def action_masks(state: WorldState, masks: Masks, episodes: int) -> np.ndarray:
    """``[E, (N + 1), M]`` masks of the ``episodes`` worlds stacked in ``state`` (a
    :class:`~ssa_marl.sim.batch.WorldBatch`'s state; ``1`` for a single world)."""
    num_sensors = state.config.num_sensors
    visible = (state.est_visibility > 0).reshape(episodes, -1, num_sensors)  # [E, N, M]
    mask = np.ones((episodes, visible.shape[1] + 1, num_sensors), dtype=bool)
    if masks.visibility:
        mask[:, 1:] &= visible
    if masks.custody:
        mask[:, 1:] &= state.custody.reshape(episodes, -1)[:, :, None]
    if masks.wasted_action:
        mask[:, 0] &= ~visible.any(axis=1)
    mask[:, 0] |= ~mask[:, 1:].any(axis=1)  # the null action when nothing else is allowed
    return mask


def masked_reason(state: WorldState, masks: Masks, action: int, sensor: int) -> str:
    """Why ``action`` is masked for ``sensor`` (for error messages)."""
    if action == 0:
        return "the null action is masked while a target is available (wasted_action mask)"
    n = action - 1
    reasons = []
    if masks.visibility and state.est_visibility[n, sensor] <= 0:
        reasons.append(f"target {n} is estimated not visible (visibility mask)")
    if masks.custody and not state.custody[n]:
        reasons.append(f"target {n} is out of custody (custody mask)")
    return "; ".join(reasons) or "it is masked"
