"""The environments' infos: what every agent's info holds, built in one place for the parallel
env, the centralised tasker and every batched copy.

After a reset and after every step each agent's info has ``action_mask``, ``site``,
``sensor``, ``step``, ``time_s``, the catalogue statistics :data:`EPISODE_KEYS` and (unless
``catalogue_view=False``) ``view``, the :class:`~ssa_marl.envs.view.CatalogueView`; a step adds
:class:`StepInfo`'s fields and ``TimeLimit.truncated``. The tasker's info
(:func:`tasker_info`) holds the flat mask, every agent's info, the ``[M, D]`` agent
observations and the values of :data:`SHARED_INFO_KEYS`.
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
    """What a step adds to every agent's info: per-sensor ``[M]`` arrays and shared values."""

    action: np.ndarray  # [M] executed actions
    invalid_action: np.ndarray  # [M] bool
    failed_observation: np.ndarray  # [M] bool
    duplicate_tasking: np.ndarray  # [M] bool
    reward_components: dict[str, float]
    team_reward: float


def sensor_infos(
    site_names: Sequence[str], masks: np.ndarray, shared: dict[str, Any], step: StepInfo | None
) -> dict[str, dict[str, Any]]:
    """The agents' infos (``sensor_m``) of the parallel env and of every copy of a batch:
    ``masks [M, N + 1]`` int8, ``shared`` the values every agent sees (step, time, catalogue
    statistics, view), ``step`` what the last step did (``None`` after a reset)."""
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
    """The centralised tasker's info: its flat mask ``[M * (N + 1)]``, every agent's info, the
    ``[M, D]`` agent observations and the values of :data:`SHARED_INFO_KEYS`."""
    first = agent_infos[agent_name(0)]
    return {
        "action_mask": flat_mask,
        "agents": agent_infos,
        "agent_observations": agent_observations,
        **{key: first[key] for key in SHARED_INFO_KEYS if key in first},
    }
