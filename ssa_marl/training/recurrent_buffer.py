"""The rollout buffer of masked recurrent PPO: sb3-contrib's recurrent buffer with the masks.

:class:`MaskableRecurrentRolloutBuffer` stores each step's action masks (their length:
:func:`mask_dims`) and pads them with the sequences like every other field, so that
:class:`~ssa_marl.training.recurrent.MaskableRecurrentPPO` applies them again in the loss;
its minibatches are :class:`MaskableRecurrentRolloutBufferSamples`.
"""

from __future__ import annotations

from collections.abc import Generator
from typing import NamedTuple

import numpy as np
import torch as th
from gymnasium import spaces
from sb3_contrib.common.recurrent.buffers import RecurrentRolloutBuffer
from sb3_contrib.common.recurrent.type_aliases import RNNStates


def mask_dims(action_space: spaces.Space) -> int:
    """The length of the flat action mask of an action space: one entry per action of each
    head.

    Args:
        action_space: a ``Discrete`` or ``MultiDiscrete`` space.

    Returns:
        ``n`` for ``Discrete(n)``, the sum of ``nvec`` for ``MultiDiscrete(nvec)``.

    Raises:
        ValueError: another kind of space.

    Example:
        >>> from gymnasium import spaces
        >>> mask_dims(spaces.MultiDiscrete([5, 5, 5])), mask_dims(spaces.Discrete(11))
        (15, 11)
    """
    if isinstance(action_space, spaces.Discrete):
        return int(action_space.n)
    if isinstance(action_space, spaces.MultiDiscrete):
        return int(np.sum(action_space.nvec))
    raise ValueError(f"masks need a Discrete or MultiDiscrete action space, got {action_space}")


class MaskableRecurrentRolloutBufferSamples(NamedTuple):
    """A minibatch of padded sequences: ``RecurrentRolloutBufferSamples`` and the action masks.
    ``mask`` is 1 on real steps and 0 on padding; ``action_masks`` is ``[padded batch, sum of
    action sizes]`` bool (padding: every action allowed)."""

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
    """sb3-contrib's ``RecurrentRolloutBuffer`` that also stores each step's action masks
    (``action_masks`` ``[buffer_size, n_envs, mask size]``, all ones until added), flattened
    and padded with the sequences like every other field.

    Built with ``RecurrentRolloutBuffer``'s arguments: ``buffer_size`` (steps per env in a
    rollout, ``n_steps``), ``observation_space``, ``action_space`` (``Discrete`` or
    ``MultiDiscrete``; it sets the mask size, :func:`mask_dims`), ``hidden_state_shape`` (the
    LSTM states' ``(n_steps, layers, n_envs, hidden size)``), ``device``, ``gae_lambda``,
    ``gamma`` and ``n_envs`` (the VecEnv's entries).

    Example:
        >>> from gymnasium import spaces
        >>> buffer = MaskableRecurrentRolloutBuffer(4, spaces.Box(-1, 1, (36,)),
        ...                                         spaces.MultiDiscrete([5, 5, 5]), (4, 1, 2, 8),
        ...                                         n_envs=2)
        >>> buffer.action_masks.shape
        (4, 2, 15)
    """

    def reset(self) -> None:
        """Empty the buffer; every stored mask allows every action again."""
        super().reset()
        dims = mask_dims(self.action_space)
        self.action_masks = np.ones((self.buffer_size, self.n_envs, dims), dtype=np.float32)

    def add(self, *args, action_masks: np.ndarray | None = None, **kwargs) -> None:
        """Add one step, as ``RecurrentRolloutBuffer.add`` (``lstm_states=`` among the
        keywords), with the step's masks ``[n_envs, mask size]`` (``None``: all allowed)."""
        if action_masks is not None:
            self.action_masks[self.pos] = action_masks.reshape(self.n_envs, -1)
        super().add(*args, **kwargs)

    def get(  # type: ignore[override]  # the samples carry the action masks as well
        self, batch_size: int | None = None
    ) -> Generator[MaskableRecurrentRolloutBufferSamples]:
        """Minibatches of padded sequences, as ``RecurrentRolloutBuffer.get``, with the masks.

        Args:
            batch_size: steps per minibatch (``None``: the whole rollout at once).

        Yields:
            :class:`MaskableRecurrentRolloutBufferSamples`.
        """
        if not self.generator_ready:  # same flattening as the other fields (sequence order)
            self.action_masks = self.swap_and_flatten(self.action_masks)
        yield from super().get(batch_size)  # type: ignore[misc]  # what _get_samples returns

    # sb3-contrib's recurrent buffers add env_change to the base class's signature
    def _get_samples(  # type: ignore[override]
        self, batch_inds: np.ndarray, env_change: np.ndarray, env=None
    ):
        samples = super()._get_samples(batch_inds, env_change, env)
        masks = self.pad(self.action_masks[batch_inds], padding_value=1.0)  # padding: all allowed
        return MaskableRecurrentRolloutBufferSamples(
            *samples, action_masks=masks.reshape(-1, masks.shape[-1]) > 0.5
        )
