"""Action masks (dissertation Sec. 3.4 and 5.3.3: which actions each sensor may take now), as
pure functions of the world state.

Masks are ``[(N + 1), M]`` boolean arrays internally: row 0 is the null action, row ``n + 1``
target ``n``, one column per sensor; ``True`` = allowed. The layers, combined by logical AND
(the Hadamard product of Eq. 5.15):

* ``visibility`` (Eq. 3.8 / 5.16): targets whose *estimated* position is visible (``v > 0``);
* ``wasted_action`` (Eq. 5.17): the null action is masked while any target is visible to that
  sensor;
* ``custody`` (Eq. 5.18): targets out of custody are masked.

Whatever the layers, a sensor with no allowed action keeps the null action.

Example:
    >>> import numpy as np
    >>> from ssa_marl.scenario import load_scenario
    >>> from ssa_marl.sim.world import initial_world
    >>> scenario = load_scenario("environment_encoding_study", {"targets.count": 4})
    >>> state = initial_world(scenario, np.random.default_rng(0))
    >>> allowed_actions(state, scenario.masks).T.astype(int).tolist()  # all 4 visible: null masked
    [[0, 1, 1, 1, 1]]
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from ssa_marl._compat import moved_names
from ssa_marl.errors import ActionError
from ssa_marl.scenario import Masks
from ssa_marl.sim.state import WorldState
from ssa_marl.types import agent_name

if not TYPE_CHECKING:  # the names of 0.5 that live elsewhere now (deprecated; not typed)
    __getattr__ = moved_names(__name__)


def allowed_actions(state: WorldState, masks: Masks) -> np.ndarray:
    """The allowed actions of every sensor in a single world.

    Args:
        state: the world now.
        masks: the scenario's ``masks`` section (which layers are on).

    Returns:
        ``[N + 1, M]`` bool, ``True`` = allowed: row 0 the null action, row ``n + 1`` target
        ``n``, one column per sensor.

    Example:
        >>> import numpy as np
        >>> from ssa_marl.scenario import load_scenario
        >>> from ssa_marl.sim.world import initial_world
        >>> scenario = load_scenario("action_masking_study", {"targets.count": 4})
        >>> state = initial_world(scenario, np.random.default_rng(0))
        >>> mask = allowed_actions(state, scenario.masks)  # no target is visible yet
        >>> mask.shape, mask[0].tolist(), bool(mask[1:].any())
        ((5, 3), [True, True, True], False)
    """
    return allowed_actions_batch(state, masks, 1)[0]


def allowed_actions_batch(state: WorldState, masks: Masks, episodes: int) -> np.ndarray:
    """The allowed actions of every sensor in each of ``E`` stacked worlds.

    Args:
        state: ``E`` worlds stacked in one state (a
            :class:`~ssa_marl.sim.batch.WorldBatch`'s; a single world for ``E = 1``).
        masks: the scenario's ``masks`` section (which layers are on).
        episodes: ``E``.

    Returns:
        ``[E, N + 1, M]`` bool, ``True`` = allowed: row 0 the null action, row ``n + 1`` the
        episode's target ``n``, one column per sensor.

    Example:
        >>> import numpy as np
        >>> from ssa_marl.scenario import load_scenario
        >>> from ssa_marl.sim.batch import initial_batch
        >>> scenario = load_scenario("environment_encoding_study", {"targets.count": 4})
        >>> batch = initial_batch(scenario, [np.random.default_rng(s) for s in (0, 1)])
        >>> allowed_actions_batch(batch.state, scenario.masks, batch.episodes).shape
        (2, 5, 1)
    """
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


def refuse_masked(
    requested: np.ndarray,
    masks: np.ndarray,
    section: Masks,
    world_of: Callable[[int], WorldState],
    lead: str | None = None,
    live: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The one handling of masked actions, for the parallel env and every batched copy.

    Args:
        requested: ``[E, M]`` validated actions (``E = 1`` for one env).
        masks: ``[E, N + 1, M]`` the masks of the states they are taken in.
        section: the scenario's ``masks`` section (``enforce``, ``on_invalid_action``).
        world_of: copy ``i``'s world, for the reason of an error.
        lead: what the error calls a copy (``"copy"``), ``None`` for one env.
        live: ``[E]`` copies whose requests count (the others' are never invalid).

    Returns:
        ``(executed, invalid)``, both ``[E, M]``: with ``enforce: true`` a masked request is
        not executed (the null action instead), with ``enforce: false`` it is; ``invalid``
        marks the masked requests either way.

    Raises:
        ActionError: ``on_invalid_action: raise`` and a masked request; names the agent (and
            copy), the action and why it is masked.

    Example:
        >>> import numpy as np
        >>> from ssa_marl.scenario import load_scenario
        >>> from ssa_marl.sim.world import initial_world
        >>> scenario = load_scenario("action_masking_study", {"targets.count": 4})
        >>> state = initial_world(scenario, np.random.default_rng(0))  # no target visible
        >>> masks = allowed_actions(state, scenario.masks)[None]
        >>> executed, invalid = refuse_masked(np.array([[1, 0, 2]]), masks, scenario.masks,
        ...                                   lambda i: state)
        >>> executed.tolist(), invalid.tolist()
        ([[0, 0, 0]], [[True, False, True]])
        >>> strict = load_scenario(scenario, {"masks.on_invalid_action": "raise"}).masks
        >>> refuse_masked(np.array([[1, 0, 2]]), masks, strict, lambda i: state)
        Traceback (most recent call last):
        ...
        ssa_marl.errors.ActionError: sensor_0: action 1 is masked: target 0 is estimated not ...
    """
    copies = np.arange(requested.shape[0])[:, None]
    invalid = ~masks[copies, requested, np.arange(requested.shape[1])]
    if live is not None:
        invalid &= live[:, None]
    executed = requested.copy()
    if section.enforce and invalid.any():
        if section.on_invalid_action == "raise":
            i, m = (int(k) for k in np.argwhere(invalid)[0])
            action = int(requested[i, m])
            where = agent_name(m) if lead is None else f"{lead} {i}: {agent_name(m)}"
            raise ActionError(
                f"{where}: action {action} is masked: "
                f"{masked_reason(world_of(i), section, action, m)} (masks.enforce is true; use "
                "on_invalid_action: null to replace masked actions by the null action)"
            )
        executed[invalid] = 0
    return executed, invalid


def masked_reason(state: WorldState, masks: Masks, action: int, sensor: int) -> str:
    """Why an action is masked for a sensor, in words (for error messages).

    Args:
        state: the world the action was requested in.
        masks: the scenario's ``masks`` section.
        action: the masked action (0 the null action, ``n + 1`` target ``n``).
        sensor: the sensor's index ``m``.

    Returns:
        The reasons, joined by ``"; "`` (each names its mask layer), or ``"it is masked"``.

    Example:
        >>> import numpy as np
        >>> from ssa_marl.scenario import load_scenario
        >>> from ssa_marl.sim.world import initial_world
        >>> scenario = load_scenario("action_masking_study", {"targets.count": 4})
        >>> state = initial_world(scenario, np.random.default_rng(0))
        >>> masked_reason(state, scenario.masks, 3, 1)
        'target 2 is estimated not visible (visibility mask)'
    """
    if action == 0:
        return "the null action is masked while a target is available (wasted_action mask)"
    n = action - 1
    reasons = []
    if masks.visibility and state.est_visibility[n, sensor] <= 0:
        reasons.append(f"target {n} is estimated not visible (visibility mask)")
    if masks.custody and not state.custody[n]:
        reasons.append(f"target {n} is out of custody (custody mask)")
    return "; ".join(reasons) or "it is masked"
