"""The environments' infos: a schema of numbers and arrays only, with the same keys after a
reset and after every step, built in one place for the parallel env, the centralised tasker
and every batched copy.

Clients that turn every info value into a tensor (TorchRL, BenchMARL) or store the infos
(RLlib) read them as they are. What is not a number is asked for where it lives: the site
names (``env.site_names``), the raw value of each reward component
(``env.last_reward_components``) and the estimated catalogue the heuristics read
(``env.catalogue_view()``, or ``"view"`` in every info with ``catalogue_view=True``).

Each agent's info (:data:`AGENT_INFO_KEYS`): ``sensor`` (its index ``m``), ``step``, ``time_s``,
the catalogue statistics :data:`EPISODE_KEYS`; what the last step did (:class:`StepInfo`:
``action`` executed, ``invalid_action``, ``failed_observation``, ``duplicate_tasking``,
``slewing``, ``team_reward``; after a reset the neutral values 0, ``False`` and 0.0) and
``TimeLimit.truncated``. The action mask is in the observation
(``observations[agent]["action_mask"]``), not repeated here: a client that finds it in both
(TorchRL's ``PettingZooWrapper``) fails.

The tasker's info (:data:`TASKER_INFO_KEYS`, :func:`tasker_info`): the flat ``action_mask``
``[M * (N + 1)]``, ``agent_observations`` ``[M, D]``, the shared values, and the per-sensor
fields as ``[M]`` arrays.

Example:
    >>> import ssa_marl
    >>> env = ssa_marl.parallel_env(overrides={"targets.count": 5})
    >>> observations, infos = env.reset(seed=0)
    >>> tuple(infos["sensor_1"]) == AGENT_INFO_KEYS
    True
    >>> _, _, _, _, infos = env.step({agent: 0 for agent in env.agents})
    >>> tuple(infos["sensor_1"]) == AGENT_INFO_KEYS, infos["sensor_1"]["step"]
    (True, 1)
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from ssa_marl.types import agent_name

EPISODE_KEYS = ("mean_trace_pos_km2", "median_trace_pos_km2", "custody_fraction")
"""The catalogue statistics in every info (and recorded with every finished episode)."""
STEP_KEYS = ("action", "invalid_action", "failed_observation", "duplicate_tasking", "slewing")
"""The per-sensor fields of what a step did."""
AGENT_INFO_KEYS = ("sensor", "step", "time_s", *EPISODE_KEYS, *STEP_KEYS,
                   "team_reward", "TimeLimit.truncated")  # fmt: skip
"""Every agent's info, in this order, after a reset and after every step (``"view"`` follows
with ``catalogue_view=True``)."""
TASKER_INFO_KEYS = ("action_mask", "agent_observations", "step", "time_s", *EPISODE_KEYS,
                    *STEP_KEYS, "team_reward", "TimeLimit.truncated")  # fmt: skip
"""The centralised tasker's info, in this order (``"view"`` follows with
``catalogue_view=True``)."""


class StepInfo(NamedTuple):
    """What a step did, for every agent's info: per-sensor ``[M]`` arrays (each agent's info
    gets its own entry, as a Python scalar) and the network reward."""

    action: np.ndarray  # [M] executed actions
    invalid_action: np.ndarray  # [M] bool, the requested action was masked
    failed_observation: np.ndarray  # [M] bool, the tasked target was truly not visible
    duplicate_tasking: np.ndarray  # [M] bool, a lower-numbered sensor tasked the same target
    slewing: np.ndarray  # [M] bool, tasked but still slewing to the target (no measurement)
    team_reward: float  # the network reward

    @classmethod
    def neutral(cls, num_sensors: int) -> StepInfo:
        """The values after a reset, when no step has been taken: null actions, no flags, no
        reward.

        Args:
            num_sensors: ``M``.

        Returns:
            The :class:`StepInfo` of "nothing happened".

        Example:
            >>> StepInfo.neutral(2).action.tolist(), StepInfo.neutral(2).team_reward
            ([0, 0], 0.0)
        """
        no = np.zeros(num_sensors, dtype=bool)
        return cls(np.zeros(num_sensors, dtype=np.int64), no, no, no, no, 0.0)


def sensor_infos(
    shared: dict[str, Any], step: StepInfo, truncated: bool
) -> dict[str, dict[str, Any]]:
    """The agents' infos of the parallel env, and of every copy of a batch.

    Args:
        shared: the values every agent sees (step, time, catalogue statistics; ``view`` with
            ``catalogue_view=True``), in the order of :data:`AGENT_INFO_KEYS`.
        step: what the last step did (:meth:`StepInfo.neutral` after a reset).
        truncated: ``TimeLimit.truncated``: the episode ended at its horizon, not by
            termination.

    Returns:
        ``{"sensor_m": info}``, the keys of each info in the order of :data:`AGENT_INFO_KEYS`
        (then ``view``, if ``shared`` has it).

    Example:
        >>> import numpy as np
        >>> shared = {"step": 1, "time_s": 100.0}
        >>> flags = np.array([True, False])
        >>> step = StepInfo(np.array([2, 0]), ~flags, flags, ~flags, ~flags, 1.0)
        >>> info = sensor_infos(shared, step, False)["sensor_0"]
        >>> info["sensor"], info["action"], info["failed_observation"], info["team_reward"]
        (0, 2, True, 1.0)
    """
    actions, invalid, failed, duplicate, slewing = (np.asarray(v).tolist() for v in step[:5])
    view = shared.get("view")
    numbers = {k: v for k, v in shared.items() if k != "view"}
    infos = {}
    for m in range(len(actions)):
        info = {"sensor": m, **numbers, "action": actions[m],
                "invalid_action": invalid[m], "failed_observation": failed[m],
                "duplicate_tasking": duplicate[m], "slewing": slewing[m],
                "team_reward": step.team_reward,
                "TimeLimit.truncated": truncated}  # fmt: skip
        if view is not None:
            info["view"] = view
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
        The keys of :data:`TASKER_INFO_KEYS`: the per-sensor fields as ``[M]`` arrays, the
        shared values from the first agent's info (and its ``view``, if it has one).

    Example:
        >>> import numpy as np
        >>> infos = sensor_infos({"custody_fraction": 1.0}, StepInfo.neutral(2), False)
        >>> info = tasker_info(np.ones(6, bool), infos, np.zeros((2, 4), np.float32))
        >>> info["invalid_action"].tolist(), info["custody_fraction"]
        ([False, False], 1.0)
    """
    agents = list(agent_infos.values())
    first = agents[0]
    out: dict[str, Any] = {"action_mask": flat_mask, "agent_observations": agent_observations}
    for key in TASKER_INFO_KEYS[2:]:
        if key in STEP_KEYS:
            out[key] = np.array([info[key] for info in agents])
        elif key in first:
            out[key] = first[key]
    if "view" in first:
        out["view"] = first["view"]
    return out
