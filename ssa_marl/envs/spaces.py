"""The Gymnasium spaces of the environments, built from a scenario's sizes.

An agent observes ``Dict(observation: Box(float32, (D,)), action_mask: Box(int8, (N + 1,)))``
and acts in ``Discrete(N + 1)`` (0 the null action, ``n + 1`` target ``n``); the global state
is a ``Box(float32, (S,))``; the joint action of the network (the centralised tasker's, the
vector env's) is ``MultiDiscrete([N + 1] * M)``. Observation vectors lie in
``[-clip, clip]`` (the scenario's ``observation.clip``); masks are 0 or 1.
"""

from __future__ import annotations

import gymnasium
import numpy as np


def observation_box(clip: float, size: int) -> gymnasium.spaces.Box:
    """The space of an observation vector: an agent's ``"observation"`` or the global state.

    Args:
        clip: the bound of every entry (the scenario's ``observation.clip``).
        size: the vector's length (``D`` for an agent, ``S`` for the state).

    Returns:
        ``Box(-clip, clip, (size,), float32)``.

    Example:
        >>> observation_box(5.0, 3)
        Box(-5.0, 5.0, (3,), float32)
    """
    bound = np.float32(clip)
    return gymnasium.spaces.Box(-bound, bound, (size,), np.float32)


def mask_box(size: int) -> gymnasium.spaces.Box:
    """The space of an agent's action mask (1 allowed, 0 not).

    Args:
        size: the number of actions (``N + 1``).

    Returns:
        ``Box(0, 1, (size,), int8)``.

    Example:
        >>> mask_box(11)
        Box(0, 1, (11,), int8)
    """
    return gymnasium.spaces.Box(0, 1, (size,), np.int8)


def agent_observation_space(clip: float, size: int, num_targets: int) -> gymnasium.spaces.Dict:
    """The space of an agent's observation in the parallel env: its vector and its mask.

    Args:
        clip: the bound of the vector's entries (the scenario's ``observation.clip``).
        size: ``D``, the length of the agent's ``"observation"`` vector.
        num_targets: ``N``, the targets of the catalogue.

    Returns:
        ``Dict(observation: Box(float32, (D,)), action_mask: Box(int8, (N + 1,)))``.

    Example:
        >>> space = agent_observation_space(5.0, 36, 10)
        >>> space["observation"].shape, space["action_mask"].shape
        ((36,), (11,))
    """
    return gymnasium.spaces.Dict(
        {"observation": observation_box(clip, size), "action_mask": mask_box(num_targets + 1)}
    )


def agent_action_space(num_targets: int) -> gymnasium.spaces.Discrete:
    """The space of one sensor's action.

    Args:
        num_targets: ``N``, the targets of the catalogue.

    Returns:
        ``Discrete(N + 1)``: 0 is the null action, ``n + 1`` target ``n``.

    Example:
        >>> agent_action_space(10)
        Discrete(11)
    """
    return gymnasium.spaces.Discrete(num_targets + 1)


def joint_action_space(num_targets: int, num_sensors: int) -> gymnasium.spaces.MultiDiscrete:
    """The space of the network's joint action: one action per sensor.

    Args:
        num_targets: ``N``, the targets of the catalogue.
        num_sensors: ``M``, the sensors.

    Returns:
        ``MultiDiscrete([N + 1] * M)``: position ``m`` is sensor ``m``'s action.

    Example:
        >>> joint_action_space(5, 3)
        MultiDiscrete([6 6 6])
    """
    return gymnasium.spaces.MultiDiscrete([num_targets + 1] * num_sensors)
