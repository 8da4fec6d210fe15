"""Behaviour cloning: start a policy from a teacher's decisions before PPO (``--pretrain``).

:func:`demonstrations` plays the teacher (a policy spec, e.g. ``forecast_greedy``) for a number
of environment steps and records what the learner will see in training — the same observation
vectors (:class:`~ssa_marl.training.vec_env.CopyEnv`'s, agent id and state included), masks —
with the teacher's actions and the discounted returns that followed. :func:`clone` then fits the
policy to those actions (masked cross-entropy) and its value function to those returns, so PPO
starts from the teacher's behaviour instead of a uniform policy.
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
from ssa_marl.training.vec_env import CopyEnv


@dataclass(frozen=True)
class Demonstrations:
    """Samples of the learner's format (one per VecEnv entry and step)."""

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
    """Play ``teacher`` for ``steps`` environment steps (whole episodes, seeds ``seed``, ``seed
    + 1``, ...) and record the learner's observations, masks, the teacher's actions, returns
    (``progress``: a bar over the environment steps)."""
    penv = parallel_env(scenario)  # with the catalogue view the heuristics read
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


def _discounted(rewards: np.ndarray, gamma: float) -> np.ndarray:
    """``[T, M]`` rewards -> discounted returns from every step on."""
    out = np.zeros_like(rewards, dtype=float)
    running = np.zeros(rewards.shape[1])
    for t in range(len(rewards) - 1, -1, -1):
        running = rewards[t] + gamma * running
        out[t] = running
    return out


def clone(model, demos: Demonstrations, *, epochs: int, batch_size: int, seed: int) -> dict:
    """Fit ``model``'s policy to the teacher's actions and its value to the returns. Returns
    the fraction of samples whose most probable action is the teacher's (``agreement``; over
    the decisions with more than one allowed action: ``nontrivial_agreement``) and the value
    error."""
    policy = model.policy
    policy.set_training_mode(True)
    generator = torch.Generator().manual_seed(seed)
    obs = torch.as_tensor(demos.observations, dtype=torch.float32)
    masks = torch.as_tensor(demos.masks)
    actions = torch.as_tensor(demos.actions)
    returns = torch.as_tensor(demos.returns, dtype=torch.float32)
    n = obs.shape[0]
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
    policy.set_training_mode(False)
    with torch.no_grad():
        dist = policy.get_distribution(obs, action_masks=masks.numpy())
        agree = (dist.get_actions(deterministic=True) == actions).reshape(n, -1)  # [S, heads]
        values = policy.predict_values(obs).flatten()
    heads = agree.shape[1]
    choices = masks.reshape(n, heads, -1).sum(dim=-1)  # allowed actions per head
    open_ = choices > 1  # decisions with a choice to make
    return {
        "samples": int(n),
        "agreement": float(agree.all(dim=1).float().mean()),
        "nontrivial_agreement": float(agree[open_].float().mean()) if open_.any() else 1.0,
        "value_rmse": float(((values - returns) ** 2).mean().sqrt()),
    }
