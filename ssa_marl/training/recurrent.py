"""Masked recurrent PPO: sb3-contrib's ``RecurrentPPO`` with invalid-action masks.

The dissertation's Ch. 5 network is FC -> LSTM -> mask (Fig. 5.2); sb3-contrib has recurrent PPO
and masked PPO but not both (its issue #101). :class:`MaskableRecurrentPPO` adds to
``RecurrentPPO``:

* masks read from the env each step (``env_method("action_masks")``, as ``MaskablePPO``) and
  applied to the logits when sampling;
* the masks stored in the rollout buffer (:class:`MaskableRecurrentRolloutBuffer`, padded with
  the sequences like every other field) and applied again in the loss, so the ratio and the
  entropy are those of the masked distribution;
* LSTM states reset at episode starts, as in ``RecurrentPPO``.

Its interface follows sb3-contrib: the policy ``"MlpLstmPolicy"``
(:class:`MaskableRecurrentActorCriticPolicy`, with ``lstm_hidden_size`` and the other keywords of
``RecurrentActorCriticPolicy``), ``learn(..., use_masking=True)`` and
``predict(observation, state=None, episode_start=None, deterministic=False, action_masks=None)``,
which returns ``(actions, state)`` as both ``RecurrentPPO`` and ``MaskablePPO`` do.
"""

from __future__ import annotations

import itertools
from collections.abc import Generator
from copy import deepcopy
from typing import ClassVar, NamedTuple

import numpy as np
import torch as th
from gymnasium import spaces
from sb3_contrib import RecurrentPPO
from sb3_contrib.common.maskable.distributions import make_masked_proba_distribution
from sb3_contrib.common.maskable.utils import get_action_masks, is_masking_supported
from sb3_contrib.common.recurrent.buffers import RecurrentRolloutBuffer
from sb3_contrib.common.recurrent.policies import RecurrentActorCriticPolicy
from sb3_contrib.common.recurrent.type_aliases import RNNStates
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from stable_baselines3.common.utils import explained_variance, obs_as_tensor
from stable_baselines3.common.vec_env import VecEnv
from torch import nn


class FCFeatures(BaseFeaturesExtractor):
    """Fully connected layers before the LSTM, as the dissertation's Fig. 5.2 (FC -> LSTM ->
    mask): ``policy_kwargs={"features_extractor_class": FCFeatures, "features_extractor_kwargs":
    {"layers": [250, 100]}, "net_arch": []}``."""

    def __init__(self, observation_space: spaces.Box, layers: list[int], activation=nn.Tanh):
        super().__init__(observation_space, features_dim=layers[-1])
        sizes = [int(np.prod(observation_space.shape)), *layers]
        modules: list[nn.Module] = [nn.Flatten()]
        for a, b in itertools.pairwise(sizes):
            modules += [nn.Linear(a, b), activation()]
        self.net = nn.Sequential(*modules)

    def forward(self, observations: th.Tensor) -> th.Tensor:
        return self.net(observations)


def mask_dims(action_space: spaces.Space) -> int:
    """Length of the flat mask of a ``Discrete`` or ``MultiDiscrete`` action space."""
    if isinstance(action_space, spaces.Discrete):
        return int(action_space.n)
    if isinstance(action_space, spaces.MultiDiscrete):
        return int(np.sum(action_space.nvec))
    raise ValueError(f"masks need a Discrete or MultiDiscrete action space, got {action_space}")


class MaskableRecurrentRolloutBufferSamples(NamedTuple):
    observations: th.Tensor
    actions: th.Tensor
    old_values: th.Tensor
    old_log_prob: th.Tensor
    advantages: th.Tensor
    returns: th.Tensor
    lstm_states: RNNStates
    episode_starts: th.Tensor
    mask: th.Tensor  # 1 on real steps, 0 on padding
    action_masks: th.Tensor  # [padded batch, sum of action sizes] bool


class MaskableRecurrentRolloutBuffer(RecurrentRolloutBuffer):
    """``RecurrentRolloutBuffer`` that also stores each step's action masks."""

    def reset(self) -> None:
        super().reset()
        dims = mask_dims(self.action_space)
        self.action_masks = np.ones((self.buffer_size, self.n_envs, dims), dtype=np.float32)

    def add(self, *args, action_masks: np.ndarray | None = None, **kwargs) -> None:
        if action_masks is not None:
            self.action_masks[self.pos] = action_masks.reshape(self.n_envs, -1)
        super().add(*args, **kwargs)

    def get(
        self, batch_size: int | None = None
    ) -> Generator[MaskableRecurrentRolloutBufferSamples]:
        if not self.generator_ready:  # same flattening as the other fields (sequence order)
            self.action_masks = self.swap_and_flatten(self.action_masks)
        yield from super().get(batch_size)

    def _get_samples(self, batch_inds: np.ndarray, env_change: np.ndarray, env=None):
        samples = super()._get_samples(batch_inds, env_change, env)
        masks = self.pad(self.action_masks[batch_inds], padding_value=1.0)  # padding: all allowed
        return MaskableRecurrentRolloutBufferSamples(
            *samples, action_masks=masks.reshape(-1, masks.shape[-1]) > 0.5
        )


class MaskableRecurrentActorCriticPolicy(RecurrentActorCriticPolicy):
    """``RecurrentActorCriticPolicy`` whose action distribution takes masks."""

    def _build(self, lr_schedule) -> None:
        super()._build(lr_schedule)  # its action_net is a linear layer for either distribution
        self.action_dist = make_masked_proba_distribution(self.action_space)

    def _get_action_dist_from_latent(self, latent_pi):
        return self.action_dist.proba_distribution(action_logits=self.action_net(latent_pi))

    def _latents(self, obs, lstm_states: RNNStates, episode_starts):
        features = self.extract_features(obs)
        pi_features, vf_features = features if isinstance(features, tuple) else (features,) * 2
        latent_pi, states_pi = self._process_sequence(
            pi_features, lstm_states.pi, episode_starts, self.lstm_actor
        )
        if self.lstm_critic is not None:
            latent_vf, states_vf = self._process_sequence(
                vf_features, lstm_states.vf, episode_starts, self.lstm_critic
            )
        elif self.shared_lstm:
            latent_vf = latent_pi.detach()
            states_vf = (states_pi[0].detach(), states_pi[1].detach())
        else:
            latent_vf, states_vf = self.critic(vf_features), states_pi
        return (
            self.mlp_extractor.forward_actor(latent_pi),
            self.mlp_extractor.forward_critic(latent_vf),
            RNNStates(states_pi, states_vf),
        )

    def _distribution(self, latent_pi, action_masks):
        distribution = self._get_action_dist_from_latent(latent_pi)
        if action_masks is not None:
            distribution.apply_masking(action_masks)
        return distribution

    def forward(self, obs, lstm_states, episode_starts, deterministic=False, action_masks=None):
        latent_pi, latent_vf, states = self._latents(obs, lstm_states, episode_starts)
        distribution = self._distribution(latent_pi, action_masks)
        actions = distribution.get_actions(deterministic=deterministic)
        log_prob = distribution.log_prob(actions)
        actions = actions.reshape((-1, *self.action_space.shape))
        return actions, self.value_net(latent_vf), log_prob, states

    def evaluate_actions(self, obs, actions, lstm_states, episode_starts, action_masks=None):
        latent_pi, latent_vf, _ = self._latents(obs, lstm_states, episode_starts)
        distribution = self._distribution(latent_pi, action_masks)
        return self.value_net(latent_vf), distribution.log_prob(actions), distribution.entropy()

    def get_distribution(self, obs, lstm_states, episode_starts, action_masks=None):
        distribution, states = super().get_distribution(obs, lstm_states, episode_starts)
        if action_masks is not None:
            distribution.apply_masking(action_masks)
        return distribution, states

    def _predict(self, observation, lstm_states, episode_starts, deterministic=False,
                 action_masks=None):  # fmt: skip
        distribution, states = self.get_distribution(
            observation, lstm_states, episode_starts, action_masks
        )
        return distribution.get_actions(deterministic=deterministic), states

    def predict(self, observation, state=None, episode_start=None, deterministic=False,
                action_masks=None):  # fmt: skip
        """As ``RecurrentActorCriticPolicy.predict``, with the masks of ``MaskablePPO``."""
        self.set_training_mode(False)
        obs, vectorized = self.obs_to_tensor(observation)
        n_envs = obs.shape[0]
        if state is None:
            zeros = np.concatenate([np.zeros(self.lstm_hidden_state_shape)] * n_envs, axis=1)
            state = (zeros, zeros)
        if episode_start is None:
            episode_start = np.zeros(n_envs, dtype=bool)
        with th.no_grad():
            states = tuple(th.tensor(s, dtype=th.float32, device=self.device) for s in state)
            starts = th.tensor(episode_start, dtype=th.float32, device=self.device)
            actions, states = self._predict(obs, states, starts, deterministic, action_masks)
        actions = actions.cpu().numpy().reshape((-1, *self.action_space.shape))
        if not vectorized:
            actions = actions.squeeze(axis=0)
        return actions, (states[0].cpu().numpy(), states[1].cpu().numpy())


class MaskableRecurrentPPO(RecurrentPPO):
    """Recurrent PPO with invalid-action masks (module docstring)."""

    policy_aliases: ClassVar[dict[str, type]] = {
        "MlpLstmPolicy": MaskableRecurrentActorCriticPolicy
    }

    def _setup_model(self) -> None:
        super()._setup_model()
        if not isinstance(self.policy, MaskableRecurrentActorCriticPolicy):
            raise ValueError("MaskableRecurrentPPO needs a MaskableRecurrentActorCriticPolicy")
        self.rollout_buffer = MaskableRecurrentRolloutBuffer(
            self.n_steps,
            self.observation_space,
            self.action_space,
            self.rollout_buffer.hidden_state_shape,
            self.device,
            gamma=self.gamma,
            gae_lambda=self.gae_lambda,
            n_envs=self.n_envs,
        )
        self.use_masking = True

    def learn(self, total_timesteps: int, callback=None, log_interval: int = 1,
              tb_log_name: str = "MaskableRecurrentPPO", reset_num_timesteps: bool = True,
              progress_bar: bool = False, use_masking: bool = True):  # fmt: skip
        self.use_masking = use_masking
        return super().learn(
            total_timesteps, callback, log_interval, tb_log_name, reset_num_timesteps, progress_bar
        )

    def predict(self, observation, state=None, episode_start=None, deterministic=False,
                action_masks=None):  # fmt: skip
        return self.policy.predict(observation, state, episode_start, deterministic, action_masks)

    def collect_rollouts(
        self,
        env: VecEnv,
        callback: BaseCallback,
        rollout_buffer: MaskableRecurrentRolloutBuffer,
        n_rollout_steps: int,
    ) -> bool:
        """One rollout of ``n_rollout_steps`` per env, sampling from the masked policy."""
        use_masking = self.use_masking
        if use_masking and not is_masking_supported(env):
            raise ValueError("the environment gives no action_masks(); use use_masking=False")
        self.policy.set_training_mode(False)
        rollout_buffer.reset()
        callback.on_rollout_start()
        lstm_states = deepcopy(self._last_lstm_states)
        masks = None
        for _ in range(n_rollout_steps):
            if use_masking:
                masks = get_action_masks(env)
            with th.no_grad():
                obs = obs_as_tensor(self._last_obs, self.device)
                starts = th.tensor(self._last_episode_starts, dtype=th.float32, device=self.device)
                actions, values, log_probs, lstm_states = self.policy(
                    obs, lstm_states, starts, action_masks=masks
                )
            actions = actions.cpu().numpy()
            new_obs, rewards, dones, infos = env.step(actions)
            self.num_timesteps += env.num_envs
            callback.update_locals(locals())
            if not callback.on_step():
                return False
            self._update_info_buffer(infos, dones)
            if isinstance(self.action_space, spaces.Discrete):
                actions = actions.reshape(-1, 1)
            for idx, done in enumerate(dones):  # bootstrap truncated episodes (SB3 #633)
                terminal = infos[idx].get("terminal_observation")
                if done and terminal is not None and infos[idx].get("TimeLimit.truncated", False):
                    state = tuple(s[:, idx : idx + 1, :].contiguous() for s in lstm_states.vf)
                    with th.no_grad():
                        value = self.policy.predict_values(
                            self.policy.obs_to_tensor(terminal)[0],
                            state,
                            th.zeros(1, dtype=th.float32, device=self.device),
                        )[0]
                    rewards[idx] += self.gamma * value
            rollout_buffer.add(
                self._last_obs,
                actions,
                rewards,
                self._last_episode_starts,
                values,
                log_probs,
                lstm_states=self._last_lstm_states,
                action_masks=masks,
            )
            self._last_obs, self._last_episode_starts = new_obs, dones
            self._last_lstm_states = lstm_states
        with th.no_grad():
            starts = th.tensor(dones, dtype=th.float32, device=self.device)
            values = self.policy.predict_values(
                obs_as_tensor(new_obs, self.device), lstm_states.vf, starts
            )
        rollout_buffer.compute_returns_and_advantage(last_values=values, dones=dones)
        callback.on_rollout_end()
        return True

    def train(self) -> None:
        """PPO's clipped objective over padded sequences, with the stored masks applied."""
        self.policy.set_training_mode(True)
        self._update_learning_rate(self.policy.optimizer)
        clip_range = self.clip_range(self._current_progress_remaining)
        log: dict[str, list[float]] = {k: [] for k in ("pg", "value", "entropy", "clip", "kl")}
        for _ in range(self.n_epochs):
            stop = False
            for data in self.rollout_buffer.get(self.batch_size):
                actions = data.actions
                if isinstance(self.action_space, spaces.Discrete):
                    actions = actions.long().flatten()
                real = data.mask > 1e-8  # not padding
                values, log_prob, entropy = self.policy.evaluate_actions(
                    data.observations,
                    actions,
                    data.lstm_states,
                    data.episode_starts,
                    action_masks=data.action_masks if self.use_masking else None,
                )
                advantages = data.advantages
                if self.normalize_advantage:
                    advantages = (advantages - advantages[real].mean()) / (
                        advantages[real].std() + 1e-8
                    )
                ratio = th.exp(log_prob - data.old_log_prob)
                surrogate = th.min(
                    advantages * ratio, advantages * th.clamp(ratio, 1 - clip_range, 1 + clip_range)
                )
                policy_loss = -surrogate[real].mean()
                value_loss = ((data.returns - values.flatten()) ** 2)[real].mean()
                entropy_loss = -entropy[real].mean()
                loss = policy_loss + self.ent_coef * entropy_loss + self.vf_coef * value_loss
                with th.no_grad():
                    log_ratio = log_prob - data.old_log_prob
                    kl = ((th.exp(log_ratio) - 1) - log_ratio)[real].mean().item()
                for key, value in (
                    ("pg", policy_loss.item()),
                    ("value", value_loss.item()),
                    ("entropy", entropy_loss.item()),
                    ("clip", ((ratio - 1).abs() > clip_range).float()[real].mean().item()),
                    ("kl", kl),
                ):
                    log[key].append(value)
                if self.target_kl is not None and kl > 1.5 * self.target_kl:
                    stop = True
                    break
                self.policy.optimizer.zero_grad()
                loss.backward()
                th.nn.utils.clip_grad_norm_(self.policy.parameters(), self.max_grad_norm)
                self.policy.optimizer.step()
            self._n_updates += 1
            if stop:
                break
        buffer = self.rollout_buffer
        names = {"entropy": "entropy_loss", "pg": "policy_gradient_loss", "value": "value_loss",
                 "kl": "approx_kl", "clip": "clip_fraction"}  # fmt: skip
        for key, name in names.items():
            self.logger.record(f"train/{name}", float(np.mean(log[key])) if log[key] else 0.0)
        self.logger.record(
            "train/explained_variance",
            explained_variance(buffer.values.flatten(), buffer.returns.flatten()),
        )
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/clip_range", clip_range)
