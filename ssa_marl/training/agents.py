"""What a parameter-shared policy sees in the decentralised scheme: each agent's observation
vector, optionally followed by its one-hot sensor id (``agent_id``) and by the global state
(``critic="state"``, for a value function that sees it). Used by every SB3 vector env of
copies and by the trained-model policy, so that training and evaluation see the same inputs."""

from __future__ import annotations

import gymnasium
import numpy as np


def with_agent_ids(observations: np.ndarray) -> np.ndarray:
    """``[..., M, D]`` agent vectors -> ``[..., M, D + M]``: each followed by its one-hot sensor
    id (what a parameter-shared policy trained with ``agent_id=True`` sees)."""
    num_agents = observations.shape[-2]
    ids = np.broadcast_to(np.eye(num_agents, dtype=observations.dtype),
                          (*observations.shape[:-1], num_agents))  # fmt: skip
    return np.concatenate([observations, ids], axis=-1)


def shared_policy_observations(
    agents: np.ndarray, states: np.ndarray, agent_id: bool, with_state: bool
) -> np.ndarray:
    """``[..., M, D]`` agent vectors as a parameter-shared policy sees them: each followed by
    its one-hot sensor id (``agent_id``) and by the global state ``[..., S]`` (``with_state``,
    for a critic that sees it)."""
    obs = with_agent_ids(agents) if agent_id else agents
    if with_state:
        shape = (*obs.shape[:-1], states.shape[-1])
        obs = np.concatenate([obs, np.broadcast_to(states[..., None, :], shape)], axis=-1)
    return obs


def shared_policy_space(
    agent_size: int, state_size: int, num_agents: int, agent_id: bool, with_state: bool, clip: float
) -> gymnasium.spaces.Box:
    """The ``Box`` of :func:`shared_policy_observations`' ``[M, width]`` stack, from the agents'
    vector size ``D`` and the global state's size ``S``."""
    width = agent_size + (num_agents if agent_id else 0) + (state_size if with_state else 0)
    bound = np.float32(clip)
    return gymnasium.spaces.Box(-bound, bound, (num_agents, width), np.float32)
