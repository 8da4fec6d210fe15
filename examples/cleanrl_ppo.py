"""PPO with action masks and parameter sharing on the parallel env, in one file (CleanRL style).

Uses only the public API: ``ssa_marl.parallel_env`` (one agent per sensor, ``Dict`` observations
with ``action_mask``). Every sensor agent is one sample for a single shared actor-critic;
masked logits are set to a large negative number before the softmax (Eq. 3.10).

    python examples/cleanrl_ppo.py --total-steps 20000 --targets 20
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

import ssa_marl


@dataclass
class Args:
    scenario: str = "action_masking_study_corrected"
    targets: int = 20  # targets.count override
    horizon: int = 288  # horizon_steps override
    total_steps: int = 20_000  # environment steps
    rollout_steps: int = 512  # environment steps per update
    learning_rate: float = 3e-4
    gamma: float = 0.99
    gae_lambda: float = 0.95
    update_epochs: int = 4
    minibatches: int = 4
    clip_coef: float = 0.2
    ent_coef: float = 0.01
    vf_coef: float = 0.5
    max_grad_norm: float = 0.5
    hidden: int = 64
    seed: int = 0


def parse_args() -> Args:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    for field in dataclasses.fields(Args):
        flag = "--" + field.name.replace("_", "-")
        parser.add_argument(flag, type=type(field.default), default=field.default)
    return Args(**vars(parser.parse_args()))


class Agent(nn.Module):
    def __init__(self, obs_size: int, num_actions: int, hidden: int) -> None:
        super().__init__()

        def mlp(out: int, gain: float) -> nn.Sequential:
            last = nn.Linear(hidden, out)
            nn.init.orthogonal_(last.weight, gain)
            nn.init.zeros_(last.bias)
            return nn.Sequential(
                nn.Linear(obs_size, hidden), nn.Tanh(), nn.Linear(hidden, hidden), nn.Tanh(), last
            )

        self.actor, self.critic = mlp(num_actions, 0.01), mlp(1, 1.0)

    def value(self, x: torch.Tensor) -> torch.Tensor:
        return self.critic(x).squeeze(-1)

    def act(self, x: torch.Tensor, mask: torch.Tensor, action: torch.Tensor | None = None):
        logits = self.actor(x).masked_fill(~mask, -1e8)  # Eq. 3.10
        dist = torch.distributions.Categorical(logits=logits)
        if action is None:
            action = dist.sample()
        return action, dist.log_prob(action), dist.entropy(), self.value(x)


def main(args: Args) -> dict[str, float]:
    torch.set_num_threads(1)
    torch.manual_seed(args.seed)
    env = ssa_marl.parallel_env(
        args.scenario, overrides={"targets.count": args.targets, "horizon_steps": args.horizon}
    )
    agents = env.possible_agents
    m = len(agents)
    obs_size = env.observation_space(agents[0])["observation"].shape[0]
    num_actions = env.action_space(agents[0]).n
    agent = Agent(obs_size, num_actions, args.hidden)
    optimizer = torch.optim.Adam(agent.parameters(), lr=args.learning_rate, eps=1e-5)

    t, k = args.rollout_steps, m  # rollout length, agents per step
    obs_buf = torch.zeros((t, k, obs_size))
    mask_buf = torch.zeros((t, k, num_actions), dtype=torch.bool)
    act_buf = torch.zeros((t, k), dtype=torch.long)
    logp_buf, rew_buf, done_buf, val_buf = (torch.zeros((t, k)) for _ in range(4))

    def observe(observations):
        x = np.stack([observations[a]["observation"] for a in agents])
        mask = np.stack([observations[a]["action_mask"] for a in agents]) > 0
        return torch.as_tensor(x), torch.as_tensor(mask)

    observations, _ = env.reset(seed=args.seed)
    x, mask = observe(observations)
    returns, episode_return, start = [], 0.0, time.time()
    for _update in range(max(1, args.total_steps // t)):
        for step in range(t):
            with torch.no_grad():
                action, logp, _, value = agent.act(x, mask)
            obs_buf[step], mask_buf[step], act_buf[step] = x, mask, action
            logp_buf[step], val_buf[step] = logp, value
            observations, rewards, terms, truncs, _ = env.step(
                {a: int(action[i]) for i, a in enumerate(agents)}
            )
            rew_buf[step] = torch.tensor([rewards[a] for a in agents])
            episode_return += rewards[agents[0]]
            done = any(terms.values()) or any(truncs.values())
            done_buf[step] = float(done)  # episodes end by truncation: bootstrap from V
            if done:
                returns.append(episode_return)
                episode_return = 0.0
                final_x, _ = observe(observations)
                with torch.no_grad():
                    rew_buf[step] += args.gamma * agent.value(final_x)
                observations, _ = env.reset()
            x, mask = observe(observations)

        with torch.no_grad():  # generalised advantage estimation
            next_value = agent.value(x)
            advantages = torch.zeros_like(rew_buf)
            last = torch.zeros(k)
            for step in reversed(range(t)):
                nonterminal = 1.0 - done_buf[step]
                nxt = next_value if step == t - 1 else val_buf[step + 1]
                delta = rew_buf[step] + args.gamma * nxt * nonterminal - val_buf[step]
                last = delta + args.gamma * args.gae_lambda * nonterminal * last
                advantages[step] = last
            targets = advantages + val_buf

        b_obs, b_mask = obs_buf.reshape(t * k, -1), mask_buf.reshape(t * k, -1)
        b_act, b_logp = act_buf.reshape(-1), logp_buf.reshape(-1)
        b_adv, b_ret = advantages.reshape(-1), targets.reshape(-1)
        size = t * k // args.minibatches
        for _epoch in range(args.update_epochs):
            for idx in torch.randperm(t * k).split(size):
                _, logp, entropy, value = agent.act(b_obs[idx], b_mask[idx], b_act[idx])
                ratio = (logp - b_logp[idx]).exp()
                adv = b_adv[idx]
                adv = (adv - adv.mean()) / (adv.std() + 1e-8)
                pg_loss = torch.max(
                    -adv * ratio, -adv * ratio.clamp(1 - args.clip_coef, 1 + args.clip_coef)
                ).mean()
                v_loss = 0.5 * ((value - b_ret[idx]) ** 2).mean()
                loss = pg_loss - args.ent_coef * entropy.mean() + args.vf_coef * v_loss
                optimizer.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(agent.parameters(), args.max_grad_norm)
                optimizer.step()
        if returns:
            print(f"env steps {(_update + 1) * t:7d}  mean return {np.mean(returns[-5:]):8.2f}")
    steps_per_s = max(1, args.total_steps // t) * t / (time.time() - start)
    return {"episodes": len(returns), "env_steps_per_s": steps_per_s}


if __name__ == "__main__":
    print(main(parse_args()))
