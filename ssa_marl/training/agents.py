"""What a parameter-shared policy sees in the decentralised scheme: each agent's observation
vector, optionally followed by its one-hot sensor id (``agent_id``) and by the global state
(``critic="state"``, for a value function that sees it). Used by every SB3 vector env of
copies and by the trained-model policy, so that training and evaluation see the same inputs.

>>> import numpy as np
>>> shared_policy_observations(np.zeros((3, 4)), np.ones(5), agent_id=True, with_state=True).shape
(3, 12)
"""

from __future__ import annotations

import gymnasium
import numpy as np


def with_agent_ids(observations: np.ndarray) -> np.ndarray:
    """Append each agent's one-hot sensor id to its observation vector: what a parameter-shared
    policy trained with ``agent_id=True`` sees.

    Args:
        observations: the agents' vectors ``[..., M, D]`` (row ``m`` is sensor ``m``'s).

    Returns:
        ``[..., M, D + M]``: row ``m`` followed by the ``m``-th unit vector, in the dtype of
        ``observations``.

    Example:
        >>> import numpy as np
        >>> with_agent_ids(np.zeros((2, 3))).shape
        (2, 5)
        >>> with_agent_ids(np.zeros((2, 3)))[1].tolist()
        [0.0, 0.0, 0.0, 0.0, 1.0]
    """
    num_agents = observations.shape[-2]
    ids = np.broadcast_to(
        np.eye(num_agents, dtype=observations.dtype), (*observations.shape[:-1], num_agents)
    )
    return np.concatenate([observations, ids], axis=-1)


def shared_policy_observations(
    agents: np.ndarray, states: np.ndarray, agent_id: bool, with_state: bool
) -> np.ndarray:
    """The agents' vectors as a parameter-shared policy sees them: each followed by its one-hot
    sensor id (``agent_id``) and then by the global state (``with_state``, for a critic that
    sees it).

    Args:
        agents: the agents' observation vectors ``[..., M, D]``.
        states: the global states ``[..., S]`` (one per leading index of ``agents``; read only
            with ``with_state``).
        agent_id: append the one-hot sensor id ``[M]`` (:func:`with_agent_ids`).
        with_state: append the global state after each agent's vector.

    Returns:
        ``[..., M, D + (M if agent_id) + (S if with_state)]``; ``agents`` itself when both
        flags are off.

    Example:
        >>> import numpy as np
        >>> agents, states = np.zeros((2, 3, 4)), np.ones((2, 5))  # 2 copies, M = 3, D = 4
        >>> shared_policy_observations(agents, states, agent_id=False, with_state=True).shape
        (2, 3, 9)
        >>> shared_policy_observations(agents, states, agent_id=True, with_state=True).shape
        (2, 3, 12)
    """
    obs = with_agent_ids(agents) if agent_id else agents
    if with_state:
        shape = (*obs.shape[:-1], states.shape[-1])
        obs = np.concatenate([obs, np.broadcast_to(states[..., None, :], shape)], axis=-1)
    return obs


def shared_policy_space(
    agent_size: int, state_size: int, num_agents: int, agent_id: bool, with_state: bool, clip: float
) -> gymnasium.spaces.Box:
    """The observation space of the ``[M, width]`` stack that :func:`shared_policy_observations`
    returns for one copy of the world.

    Args:
        agent_size: ``D``, the length of one agent's observation vector.
        state_size: ``S``, the length of the global state.
        num_agents: ``M``, the number of sensor agents.
        agent_id: the vectors carry the one-hot sensor id (``M`` more values).
        with_state: the vectors carry the global state (``S`` more values).
        clip: the observation bound: values lie in ``[-clip, clip]`` (the scenario's
            ``observation.clip``).

    Returns:
        A float32 ``Box(-clip, clip, (M, width))`` with ``width = D + (M if agent_id) +
        (S if with_state)``.

    Example:
        >>> space = shared_policy_space(4, 5, 3, agent_id=True, with_state=False, clip=10.0)
        >>> space.shape, space.dtype.name, float(space.high.max())
        ((3, 7), 'float32', 10.0)
    """
    width = agent_size + (num_agents if agent_id else 0) + (state_size if with_state else 0)
    bound = np.float32(clip)
    return gymnasium.spaces.Box(-bound, bound, (num_agents, width), np.float32)
