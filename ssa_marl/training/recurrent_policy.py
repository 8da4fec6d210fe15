"""The network of masked recurrent PPO: FC layers, an LSTM, then the logits with the masks.

:class:`FCFeatures` is the fully connected part before the LSTM (the dissertation's Fig. 5.2);
:class:`MaskableRecurrentActorCriticPolicy` is sb3-contrib's recurrent policy whose action
distribution takes invalid-action masks, the ``"MlpLstmPolicy"`` of
:class:`~ssa_marl.training.recurrent.MaskableRecurrentPPO`.
"""

from __future__ import annotations

import itertools

import numpy as np
import torch as th
from gymnasium import spaces
from sb3_contrib.common.maskable.distributions import make_masked_proba_distribution
from sb3_contrib.common.recurrent.policies import RecurrentActorCriticPolicy
from sb3_contrib.common.recurrent.type_aliases import RNNStates
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn


class FCFeatures(BaseFeaturesExtractor):
    """Fully connected layers before the LSTM, as in the dissertation's Fig. 5.2 (FC -> LSTM ->
    mask): ``policy_kwargs={"features_extractor_class": FCFeatures, "features_extractor_kwargs":
    {"layers": [250, 100]}, "net_arch": []}``. Each layer is a linear map and the activation.

    Args:
        observation_space: the observation ``Box`` (flattened).
        layers: the layer widths, at least one; the last is the features' width.
        activation: the activation class (default ``torch.nn.Tanh``).

    Example:
        >>> import torch
        >>> from gymnasium import spaces
        >>> features = FCFeatures(spaces.Box(-1, 1, (36,)), [16, 8])
        >>> features.features_dim, tuple(features(torch.zeros(2, 36)).shape)
        (8, (2, 8))
    """

    def __init__(self, observation_space: spaces.Box, layers: list[int], activation=nn.Tanh):
        super().__init__(observation_space, features_dim=layers[-1])
        sizes = [int(np.prod(observation_space.shape)), *layers]
        modules: list[nn.Module] = [nn.Flatten()]
        for a, b in itertools.pairwise(sizes):
            modules += [nn.Linear(a, b), activation()]
        self.net = nn.Sequential(*modules)

    def forward(self, observations: th.Tensor) -> th.Tensor:
        """The features ``[B, layers[-1]]`` of observations ``[B, ...]``."""
        return self.net(observations)


def _pair(states: tuple[th.Tensor, ...]) -> tuple[th.Tensor, th.Tensor]:
    """An LSTM's ``(hidden, cell)`` states as the pair sb3-contrib's methods take (its
    ``RNNStates`` types them as tuples of any length)."""
    hidden, cell = states
    return hidden, cell


class MaskableRecurrentActorCriticPolicy(RecurrentActorCriticPolicy):
    """sb3-contrib's ``RecurrentActorCriticPolicy`` whose action distribution takes masks: its
    ``forward``, ``evaluate_actions``, ``get_distribution`` and ``predict`` accept
    ``action_masks`` (flat ``[B, sum of action sizes]``, true where allowed) and apply them to
    the logits. It is the ``"MlpLstmPolicy"`` of :class:`MaskableRecurrentPPO`.

    Built with ``RecurrentActorCriticPolicy``'s arguments (observation space, action space,
    learning-rate schedule, which the algorithm passes) and keywords (``policy_kwargs``), e.g.
    ``lstm_hidden_size``, ``n_lstm_layers``, ``enable_critic_lstm``, ``net_arch``,
    ``activation_fn``, ``features_extractor_class``.

    Example:
        >>> import numpy as np
        >>> from ssa_marl.training import MaskableRecurrentPPO, make_vec_env
        >>> vec = make_vec_env("action_masking_study_corrected", scheme="decentralised",
        ...                    overrides={"targets.count": 4, "horizon_steps": 5})
        >>> model = MaskableRecurrentPPO("MlpLstmPolicy", vec, n_steps=8, batch_size=8,
        ...                              policy_kwargs={"lstm_hidden_size": 8})
        >>> masks = np.zeros((3, 5), bool)
        >>> masks[:, 0] = True  # only the null action allowed
        >>> actions, state = model.policy.predict(vec.reset(), action_masks=masks)
        >>> actions.tolist(), state[0].shape
        ([0, 0, 0], (1, 3, 8))
    """

    def _build(self, lr_schedule) -> None:
        super()._build(lr_schedule)  # its action_net is a linear layer for either distribution
        self.action_dist = make_masked_proba_distribution(self.action_space)

    def _get_action_dist_from_latent(self, latent_pi):
        return self.action_dist.proba_distribution(action_logits=self.action_net(latent_pi))

    def _lstm(
        self, features: th.Tensor, states: tuple[th.Tensor, ...], starts: th.Tensor, lstm: nn.LSTM
    ) -> tuple[th.Tensor, tuple[th.Tensor, th.Tensor]]:
        """``_process_sequence``: the LSTM's output and its ``(hidden, cell)`` states after."""
        latent, after = self._process_sequence(features, _pair(states), starts, lstm)
        return latent, after  # type: ignore[return-value]  # sb3-contrib: the states as a tensor

    def _latents(self, obs, lstm_states: RNNStates, episode_starts):
        features = self.extract_features(obs)
        pi_features, vf_features = features if isinstance(features, tuple) else (features,) * 2
        latent_pi, states_pi = self._lstm(
            pi_features, lstm_states.pi, episode_starts, self.lstm_actor
        )
        if self.lstm_critic is not None:
            latent_vf, states_vf = self._lstm(
                vf_features, lstm_states.vf, episode_starts, self.lstm_critic
            )
        elif self.shared_lstm:
            latent_vf = latent_pi.detach()
            states_vf = (states_pi[0].detach(), states_pi[1].detach())
        else:
            assert self.critic is not None  # no LSTM for the critic: sb3-contrib's linear layer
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
        """Sample (or take the most probable) actions of the masked distribution.

        Returns:
            ``(actions, values, log probabilities, new RNNStates)``, as
            ``RecurrentActorCriticPolicy.forward``.
        """
        latent_pi, latent_vf, states = self._latents(obs, lstm_states, episode_starts)
        distribution = self._distribution(latent_pi, action_masks)
        actions = distribution.get_actions(deterministic=deterministic)
        log_prob = distribution.log_prob(actions)
        actions = actions.reshape((-1, *self.action_space.shape))
        return actions, self.value_net(latent_vf), log_prob, states

    def evaluate_actions(self, obs, actions, lstm_states, episode_starts, action_masks=None):
        """The values, the log probabilities of ``actions`` and the entropy under the masked
        distribution (the loss of :meth:`MaskableRecurrentPPO.train`).

        Returns:
            ``(values, log probabilities, entropy)``.
        """
        latent_pi, latent_vf, _ = self._latents(obs, lstm_states, episode_starts)
        distribution = self._distribution(latent_pi, action_masks)
        return self.value_net(latent_vf), distribution.log_prob(actions), distribution.entropy()

    def get_distribution(self, obs, lstm_states, episode_starts, action_masks=None):
        """The action distribution with ``action_masks`` applied, and the actor LSTM's states.

        Returns:
            ``(distribution, (hidden, cell))``.
        """
        distribution, states = super().get_distribution(obs, lstm_states, episode_starts)
        if action_masks is not None:
            distribution.apply_masking(action_masks)
        return distribution, states

    def _predict(
        self, observation, lstm_states, episode_starts, deterministic=False, action_masks=None
    ):
        distribution, states = self.get_distribution(
            observation, lstm_states, episode_starts, action_masks
        )
        return distribution.get_actions(deterministic=deterministic), states

    def predict(
        self, observation, state=None, episode_start=None, deterministic=False, action_masks=None
    ):
        """Actions for observations, as ``RecurrentActorCriticPolicy.predict``, with the masks
        of ``MaskablePPO``.

        Args:
            observation: a batch ``[B, ...]`` (or one observation).
            state: the LSTM ``(hidden, cell)`` arrays ``[layers, B, H]`` of the previous step;
                ``None``: zero states.
            episode_start: ``[B]`` bool, true where an episode starts (the state is reset);
                ``None``: none does.
            deterministic: take the most probable allowed actions instead of sampling.
            action_masks: flat masks ``[B, sum of action sizes]``, true where allowed;
                ``None``: no mask.

        Returns:
            ``(actions, state)``: the actions ``[B, ...]`` (numpy) and the new LSTM states.
        """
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
