"""The environments' infos: what every agent's info holds, built in one place for the parallel
env, the centralised tasker and every batched copy.

After a reset and after every step each agent's info has ``action_mask``, ``site``,
``sensor``, ``step``, ``time_s``, the catalogue statistics :data:`EPISODE_KEYS` and (unless
``catalogue_view=False``) ``view``, the :class:`~ssa_marl.envs.view.CatalogueView`; a step adds
:class:`StepInfo`'s fields and ``TimeLimit.truncated``. The tasker's info
(:func:`tasker_info`) holds the flat mask, every agent's info, the ``[M, D]`` agent
observations and the values of :data:`SHARED_INFO_KEYS`.

Example:
    >>> import ssa_marl
    >>> env = ssa_marl.parallel_env(overrides={"targets.count": 5})
    >>> observations, infos = env.reset(seed=0)
    >>> sorted(infos["sensor_1"])
    ['action_mask', 'custody_fraction', 'mean_trace_pos_km2', 'median_trace_pos_km2', 'sensor',
     'site', 'step', 'time_s', 'view']
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np

from ssa_marl.types import agent_name

EPISODE_KEYS = ("mean_trace_pos_km2", "median_trace_pos_km2", "custody_fraction")
"""The catalogue statistics in every info (and recorded with every finished episode)."""
SHARED_INFO_KEYS = ("view", *EPISODE_KEYS)
"""What the tasker's info repeats from the agents' infos."""


class StepInfo(NamedTuple):
    """What a step adds to every agent's info: per-sensor ``[M]`` arrays (each agent's info
    gets its own entry, as a Python scalar) and values shared by every agent."""

    action: np.ndarray  # [M] executed actions
    invalid_action: np.ndarray  # [M] bool, the requested action was masked
    failed_observation: np.ndarray  # [M] bool, the tasked target was truly not visible
    duplicate_tasking: np.ndarray  # [M] bool, a lower-numbered sensor tasked the same target
    reward_components: dict[str, float]  # raw network value of each reward component
    team_reward: float  # the network reward


def sensor_infos(
    site_names: Sequence[str], masks: np.ndarray, shared: dict[str, Any], step: StepInfo | None
) -> dict[str, dict[str, Any]]:
    """The agents' infos of the parallel env, and of every copy of a batch.

    Args:
        site_names: ``[M]`` the sensors' site names, in sensor order.
        masks: ``[M, N + 1]`` int8 action masks, one row per sensor.
        shared: the values every agent sees (step, time, catalogue statistics, view).
        step: what the last step did, or ``None`` after a reset.

    Returns:
        ``{"sensor_m": info}``: each info holds ``action_mask`` (its row of ``masks``),
        ``site``, ``sensor`` (``m``), the ``shared`` values and, after a step, the fields of
        :class:`StepInfo` (its own entry of the per-sensor arrays).

    Example:
        >>> import numpy as np
        >>> masks = np.ones((2, 3), np.int8)
        >>> infos = sensor_infos(["s0", "s1"], masks, {"step": 0}, None)
        >>> list(infos), infos["sensor_1"]["site"], infos["sensor_1"]["sensor"]
        (['sensor_0', 'sensor_1'], 's1', 1)
        >>> flags = np.array([True, False])
        >>> step = StepInfo(np.array([2, 0]), ~flags, flags, ~flags, {"custody_fraction": 1.0}, 1.0)
        >>> info = sensor_infos(["s0", "s1"], masks, {"step": 1}, step)["sensor_0"]
        >>> info["action"], info["failed_observation"], info["team_reward"]
        (2, True, 1.0)
    """
    if step is not None:  # Python scalars, converted once
        actions, invalid, failed, duplicate = (np.asarray(v).tolist() for v in step[:4])
    infos = {}
    for m, site in enumerate(site_names):
        info = {"action_mask": masks[m], "site": site, "sensor": m, **shared}
        if step is not None:
            info.update(
                action=actions[m],
                invalid_action=invalid[m],
                failed_observation=failed[m],
                duplicate_tasking=duplicate[m],
                reward_components=step.reward_components,
                team_reward=step.team_reward,
            )
        infos[agent_name(m)] = info
    return infos


def tasker_info(
    flat_mask: np.ndarray, agent_infos: dict[str, dict[str, Any]], agent_observations: np.ndarray
) -> dict[str, Any]:
    """The centralised tasker's info, from the agents' infos of the same step.

    Args:
        flat_mask: ``[M * (N + 1)]`` the flat action mask (sensor 0's ``N + 1`` entries
            first).
        agent_infos: every agent's info (:func:`sensor_infos`).
        agent_observations: ``[M, D]`` every agent's observation vector.

    Returns:
        ``{"action_mask", "agents", "agent_observations", ...}`` and the values of
        :data:`SHARED_INFO_KEYS` found in the first agent's info.

    Example:
        >>> import numpy as np
        >>> infos = sensor_infos(["s0"], np.ones((1, 3), np.int8), {"custody_fraction": 1.0}, None)
        >>> info = tasker_info(np.ones(3, bool), infos, np.zeros((1, 4), np.float32))
        >>> sorted(info), info["custody_fraction"]
        (['action_mask', 'agent_observations', 'agents', 'custody_fraction'], 1.0)
    """
    first = agent_infos[agent_name(0)]
    return {
        "action_mask": flat_mask,
        "agents": agent_infos,
        "agent_observations": agent_observations,
        **{key: first[key] for key in SHARED_INFO_KEYS if key in first},
    }
