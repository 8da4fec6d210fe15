"""Behaviour cloning: start a policy from a teacher's decisions before PPO (``--pretrain``).

:func:`demonstrations` plays the teacher (a policy spec, e.g. ``forecast_greedy``) for a number
of environment steps and records what the learner will see in training — the same observation
vectors (:class:`~ssa_marl.training.vec_env.CopyEnv`'s, agent id and state included), masks —
with the teacher's actions and the discounted returns that followed. :func:`clone` then fits the
policy to those actions (masked cross-entropy) and its value function to those returns, so PPO
starts from the teacher's behaviour instead of a uniform policy.

>>> from ssa_marl.scenario import load_scenario
>>> scenario = load_scenario("action_masking_study_corrected",
...                          overrides={"targets.count": 4, "horizon_steps": 5})
>>> demos = demonstrations(scenario, "greedy", scheme="centralised", steps=5, gamma=0.9, seed=0)
>>> demos.observations.shape, demos.masks.shape, demos.actions.shape, demos.returns.shape
((5, 36), (5, 15), (5, 3), (5,))
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch
from tqdm import tqdm

from ssa_marl.envs.parallel import parallel_env
from ssa_marl.envs.tasker import CentralisedTasker
from ssa_marl.policies import make_policy
from ssa_marl.scenario import Scenario
from ssa_marl.sim.actions import duplicate_taskings
from ssa_marl.training.vec_env import CopyEnv


@dataclass(frozen=True)
class Demonstrations:
    """A teacher's demonstrations in the learner's format: one sample per VecEnv entry and
    environment step (per sensor agent and step in the decentralised scheme).

    Attributes:
        observations: ``[S, D]`` float32: what the learner sees (its observation vectors).
        masks: ``[S, K]`` bool: the action masks, ``K = N + 1`` (decentralised) or
            ``M (N + 1)`` (centralised, flat).
        actions: the teacher's actions, ``[S]`` (decentralised) or ``[S, M]`` (centralised).
        returns: ``[S]``: the discounted return from each sample on, within its episode (the
            agent's own rewards decentralised, the sum over the agents centralised).
    """

    observations: np.ndarray  # [S, D] float32
    masks: np.ndarray  # [S, K] bool (K = N + 1, or M (N + 1) centralised)
    actions: np.ndarray  # [S] (decentralised) or [S, M] (centralised) int
    returns: np.ndarray  # [S] discounted returns from each sample on, within its episode


def demonstrations(
    scenario: Scenario,
    teacher: str,
    *,
    scheme: str,
    steps: int,
    gamma: float,
    seed: int,
    agent_id: bool = False,
    with_state: bool = False,
    progress: bool = False,
) -> Demonstrations:
    """Play ``teacher`` for at least ``steps`` environment steps of whole episodes (seeds
    ``seed``, ``seed + 1``, ...) in the centralised tasker, and record what the learner would
    see (:class:`~ssa_marl.training.vec_env.CopyEnv`'s observations), the masks, the teacher's
    joint actions and the discounted returns that followed.

    Args:
        scenario: the :class:`~ssa_marl.scenario.Scenario` to play.
        teacher: a policy spec (:func:`~ssa_marl.policies.make_policy`), e.g. ``"greedy"``.
        scheme: the learner's scheme: ``"decentralised"`` (one sample per agent and step) or
            ``"centralised"`` (one per step).
        steps: environment steps to play at least (the last episode is played to its end).
        gamma: the discount factor of the returns.
        seed: the first episode's seed; the teacher is reset with
            ``SeedSequence([seed, episode])``.
        agent_id: decentralised: the learner's vectors end with the one-hot sensor id.
        with_state: decentralised: the learner's vectors end with the global state (a state
            critic).
        progress: show a progress bar over the environment steps.

    Returns:
        The :class:`Demonstrations`.

    Raises:
        PolicyError: ``teacher`` is not a policy spec.

    Example:
        >>> from ssa_marl.scenario import load_scenario
        >>> scenario = load_scenario("action_masking_study_corrected",
        ...                          overrides={"targets.count": 4, "horizon_steps": 5})
        >>> demos = demonstrations(scenario, "greedy", scheme="decentralised", steps=5,
        ...                        gamma=0.9, seed=0)
        >>> demos.observations.shape, demos.masks.shape, demos.actions.shape  # 5 steps x 3 agents
        ((15, 28), (15, 5), (15,))
    """
    penv = parallel_env(scenario, catalogue_view=True)  # the view the heuristics read
    tasker = CentralisedTasker(penv)
    view = CopyEnv(tasker, "agents" if scheme == "decentralised" else "state", agent_id, with_state)
    policy = make_policy(teacher)
    obs, masks, actions, returns = [], [], [], []
    episode, done_steps = 0, 0
    horizon = scenario.horizon_steps  # whole episodes: the steps played unless one ends early
    bar = tqdm(total=math.ceil(steps / horizon) * horizon, desc=f"demonstrations ({teacher})",
               unit="step", disable=not progress)  # fmt: skip
    while done_steps < steps:
        state, info = tasker.reset(seed=seed + episode)
        policy.reset(np.random.SeedSequence([seed, episode]))
        rewards = []
        while True:
            m = tasker.action_masks().reshape(penv.num_sensors, -1)
            joint = np.asarray(policy.act_joint(state, m, info), dtype=np.int64)
            obs.append(view._observation(state))
            masks.append(m if scheme == "decentralised" else m.ravel())
            actions.append(joint)
            state, _, terminated, truncated, info = tasker.step(joint)
            rewards.append([penv.last_rewards[a] for a in penv.possible_agents])
            done_steps += 1
            bar.update()
            if terminated or truncated:
                break
        returns.append(_discounted(np.array(rewards), gamma))
        episode += 1
    bar.total = done_steps  # the same, unless an episode ended early (termination)
    bar.refresh()
    bar.close()
    obs_arr, mask_arr, act_arr = np.array(obs), np.array(masks), np.array(actions)
    ret_arr = np.concatenate(returns)  # [S_env, M]
    if scheme == "decentralised":  # one sample per agent
        return Demonstrations(
            obs_arr.reshape(-1, obs_arr.shape[-1]),
            mask_arr.reshape(-1, mask_arr.shape[-1]),
            act_arr.reshape(-1),
            ret_arr.reshape(-1),
        )
    return Demonstrations(obs_arr, mask_arr, act_arr, ret_arr.sum(axis=1))


def duplicate_fraction(actions: np.ndarray) -> float:
    """The fraction of joint actions ``[S, M]`` in which two sensors take one target.

    Args:
        actions: ``[S, M]`` joint actions (``0`` the null action, which may repeat).

    Returns:
        A fraction in ``[0, 1]`` (``0.0`` for no samples).

    Example:
        >>> duplicate_fraction(np.array([[1, 2, 0], [3, 3, 0], [0, 0, 1], [2, 1, 2]]))
        0.5
    """
    actions = np.asarray(actions)
    if actions.size == 0:
        return 0.0
    return float(duplicate_taskings(actions).any(axis=1).mean())


def _discounted(rewards: np.ndarray, gamma: float) -> np.ndarray:
    """``[T, M]`` rewards -> discounted returns from every step on."""
    out = np.zeros_like(rewards, dtype=float)
    running = np.zeros(rewards.shape[1])
    for t in range(len(rewards) - 1, -1, -1):
        running = rewards[t] + gamma * running
        out[t] = running
    return out


def clone(
    model, demos: Demonstrations, *, epochs: int, batch_size: int, seed: int, progress: bool = False
) -> dict:
    """Behaviour cloning: fit ``model``'s policy to the teacher's actions (masked
    cross-entropy) and its value function to the returns (squared error, weight 0.5), with the
    model's optimizer and gradient clipping, in shuffled minibatches.

    Args:
        model: a ``MaskablePPO`` model whose observation and action spaces are those of
            ``demos`` (its policy takes ``action_masks``).
        demos: the teacher's :class:`Demonstrations`.
        epochs: passes over the samples.
        batch_size: samples per gradient step.
        seed: the seed of the shuffling.
        progress: show a progress bar over the samples of every epoch.

    Returns:
        ``{"samples", "agreement", "nontrivial_agreement", "value_rmse"}``: the number of
        samples, the fraction whose most probable allowed action (of every head) is the
        teacher's, the same fraction over the decisions with more than one allowed action (1.0
        if there are none), and the value function's RMS error against the returns.

    Example:
        >>> from sb3_contrib import MaskablePPO
        >>> from ssa_marl.scenario import load_scenario
        >>> from ssa_marl.training import make_vec_env
        >>> scenario = load_scenario("action_masking_study_corrected",
        ...                          overrides={"targets.count": 4, "horizon_steps": 5})
        >>> demos = demonstrations(scenario, "greedy", scheme="decentralised", steps=5,
        ...                        gamma=0.9, seed=0)
        >>> vec = make_vec_env(scenario, scheme="decentralised")
        >>> model = MaskablePPO("MlpPolicy", vec, n_steps=8, batch_size=8, seed=0,
        ...                     policy_kwargs={"net_arch": [8]})
        >>> result = clone(model, demos, epochs=1, batch_size=8, seed=0)
        >>> sorted(result), result["samples"]
        (['agreement', 'nontrivial_agreement', 'samples', 'value_rmse'], 15)
    """
    policy = model.policy
    policy.set_training_mode(True)
    generator = torch.Generator().manual_seed(seed)
    obs = torch.as_tensor(demos.observations, dtype=torch.float32)
    masks = torch.as_tensor(demos.masks)
    actions = torch.as_tensor(demos.actions)
    returns = torch.as_tensor(demos.returns, dtype=torch.float32)
    n = obs.shape[0]
    bar = tqdm(total=epochs * n, desc="behaviour cloning", unit="sample", disable=not progress)
    for _ in range(epochs):
        for idx in torch.randperm(n, generator=generator).split(batch_size):
            values, log_prob, _ = policy.evaluate_actions(
                obs[idx], actions[idx], action_masks=masks[idx].numpy()
            )
            loss = -log_prob.mean() + 0.5 * ((values.flatten() - returns[idx]) ** 2).mean()
            policy.optimizer.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(policy.parameters(), model.max_grad_norm)
            policy.optimizer.step()
            bar.update(len(idx))
    bar.close()
    policy.set_training_mode(False)
    agree_parts, value_parts = [], []
    with torch.no_grad():  # in minibatches: a large catalogue's activations of every sample
        for idx in torch.arange(n).split(batch_size):  # at once would take gigabytes
            dist = policy.get_distribution(obs[idx], action_masks=masks[idx].numpy())
            chosen = dist.get_actions(deterministic=True)
            agree_parts.append((chosen == actions[idx]).reshape(len(idx), -1))  # [s, heads]
            value_parts.append(policy.predict_values(obs[idx]).flatten())
    agree, values = torch.cat(agree_parts), torch.cat(value_parts)
    heads = agree.shape[1]
    choices = masks.reshape(n, heads, -1).sum(dim=-1)  # allowed actions per head
    open_ = choices > 1  # decisions with a choice to make
    return {
        "samples": int(n),
        "agreement": float(agree.all(dim=1).float().mean()),
        "nontrivial_agreement": float(agree[open_].float().mean()) if open_.any() else 1.0,
        "value_rmse": float(((values - returns) ** 2).mean().sqrt()),
    }
