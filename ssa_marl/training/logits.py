"""The forward pass of a Stable-Baselines3 actor-critic policy, for acting: the raw action
logits (no mask applied, no gradients) of a feed-forward policy, and one step of a recurrent
one with its LSTM state. torch is imported when they are called, not with this module.
"""

from __future__ import annotations

import numpy as np


def recurrent_logits(policy, observations: np.ndarray, state):
    """One step of a recurrent SB3 policy: its action logits, and its LSTM state after the step.

    Args:
        policy: a recurrent actor-critic policy (``model.policy`` of
            :class:`~ssa_marl.training.recurrent.MaskableRecurrentPPO`).
        observations: a batch of observations ``[B, D]``, one per instance.
        state: the actor LSTM's ``(hidden, cell)`` states ``[layers, B, H]`` of the previous
            step, or ``None`` at the start of an episode (zero states).

    Returns:
        ``(logits, state)``: the logits ``[B, K]`` (``K`` the sum of the action sizes, no mask
        applied) and the new ``(hidden, cell)`` torch tensors, to pass to the next step.

    Example:
        >>> from ssa_marl.training import MaskableRecurrentPPO, make_vec_env
        >>> vec = make_vec_env("action_masking_study_corrected", scheme="centralised",
        ...                    overrides={"targets.count": 4, "horizon_steps": 5})
        >>> model = MaskableRecurrentPPO("MlpLstmPolicy", vec, n_steps=8, batch_size=8,
        ...                              policy_kwargs={"lstm_hidden_size": 8})
        >>> logits, state = recurrent_logits(model.policy, vec.reset(), None)
        >>> logits.shape, tuple(state[0].shape)  # 3 sensors x (4 targets + null)
        ((1, 15), (1, 1, 8))
    """
    import torch

    obs, _ = policy.obs_to_tensor(observations)
    n = obs.shape[0]
    with torch.no_grad():
        if state is None:
            zeros = torch.zeros((policy.lstm_actor.num_layers, n, policy.lstm_actor.hidden_size))
            state = (zeros, zeros.clone())
        starts = torch.zeros(n)
        features = policy.extract_features(obs)
        features = features[0] if isinstance(features, tuple) else features
        latent, state = policy._process_sequence(features, state, starts, policy.lstm_actor)
        logits = policy.action_net(policy.mlp_extractor.forward_actor(latent))
    return logits.cpu().numpy(), state


def policy_logits(policy, observations: np.ndarray) -> np.ndarray:
    """The raw action logits (no mask applied) of an SB3 actor-critic policy, without
    gradients. Our networks (:mod:`ssa_marl.training.networks`) read the actor's inputs alone,
    at any catalogue size; other policies check the observations against their space.

    Args:
        policy: an SB3 or sb3-contrib actor-critic policy (``model.policy``).
        observations: the actor's observations ``[B, D]``.

    Returns:
        The logits ``[B, K]``, ``K`` the sum of the action sizes.

    Example:
        >>> import numpy as np
        >>> from ssa_marl.training.loading import TrainedRun, load_model
        >>> model = load_model(TrainedRun.from_path("zoo/encoding10_ts"))  # target scoring
        >>> policy_logits(model.policy, np.zeros((2, 41), np.float32)).shape  # N = 4 targets
        (2, 5)
    """
    import torch

    if hasattr(policy, "action_logits"):  # ours, at any catalogue size: no space check
        with torch.no_grad():
            return policy.action_logits(observations).cpu().numpy()
    with torch.no_grad():
        obs, _ = policy.obs_to_tensor(observations)
        features = policy.extract_features(obs)
        if isinstance(features, tuple):  # separate actor and critic feature extractors
            features = features[0]
        latent = policy.mlp_extractor.forward_actor(features)
        return policy.action_net(latent).cpu().numpy()
