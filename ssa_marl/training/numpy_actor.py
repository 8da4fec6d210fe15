"""The target-scoring actor's forward pass in numpy, for acting.

A trained model decides every step of an episode from a handful of observation vectors. At that
batch size torch's per-call overhead, not arithmetic, is most of the forward pass (about 0.5 ms
for the zoo model of the masking study, against 0.1 ms here: ``benchmarks/decision_time.py``).
:class:`NumpyActor` copies the actor's weights out of a
:class:`~ssa_marl.training.extractors.TargetScoringExtractor` once and computes the same logits
with numpy, in float32 as torch does; ``sb3:`` policies (:class:`~ssa_marl.training.policy.
SB3Policy`) act with it. Training keeps torch (gradients).

The score head's first layer reads ``[h[c, n], pool[c], context[c]]``; its product is split into
the per-target part and the per-view part, which is computed once per view instead of once per
target: the same sum, without the ``[B, C, N, 3h + E]`` concatenation.

Example:
    >>> import numpy as np, torch
    >>> from ssa_marl.training.loading import TrainedRun, load_model
    >>> policy = load_model(TrainedRun.from_path("zoo/encoding10_ts")).policy
    >>> actor = NumpyActor.of(policy)
    >>> obs = np.random.default_rng(0).normal(size=(2, 41)).astype(np.float32)  # N = 4
    >>> with torch.no_grad():
    ...     expected = policy.action_logits(obs).numpy()
    >>> bool(np.allclose(actor.logits(obs), expected, atol=1e-5))
    True
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

Layer = tuple[np.ndarray, np.ndarray]
"""A linear layer's ``(weight [in, out], bias [out])``, float32."""

_ACTIVATIONS: dict[str, Callable[[np.ndarray], np.ndarray]] = {
    "Tanh": np.tanh,
    "ReLU": lambda x: np.maximum(x, 0.0, out=x),
}


def _layers(sequential) -> tuple[list[Layer], Callable[[np.ndarray], np.ndarray]] | None:
    """The linear layers of an ``_mlp`` and its activation, or ``None`` for an activation
    this module does not compute."""
    layers, activation = [], None
    for module in sequential:
        name = type(module).__name__
        if name == "Linear":
            weight = module.weight.detach().cpu().numpy().astype(np.float32)
            bias = module.bias.detach().cpu().numpy().astype(np.float32)
            layers.append((np.ascontiguousarray(weight.T), bias))
        elif name in _ACTIVATIONS:
            activation = _ACTIVATIONS[name]
        else:
            return None
    return layers, activation or _ACTIVATIONS["Tanh"]


def _run(x: np.ndarray, layers: list[Layer], act, last_activation: bool) -> np.ndarray:
    for k, (weight, bias) in enumerate(layers):
        x = x @ weight + bias
        if last_activation or k < len(layers) - 1:
            x = act(x)
    return x


class NumpyActor:
    """The logits of a target-scoring actor, computed with numpy from a copy of its weights.

    Build it with :meth:`of`; the copy does not follow later training of the torch module.

    Args:
        layouts: the extractor's ``_Layouts`` (the observation layout at any catalogue size).
        encoder: the per-target encoder's layers (an activation after each).
        score: the score head's layers (no activation after the last).
        null: the null head's layers.
        embedding: the sensor embedding ``[C, K]`` of a multi-view (state) layout, or ``None``.
        activation: the activation function.

    Example:
        >>> import numpy as np
        >>> from ssa_marl.training.loading import TrainedRun, load_model
        >>> actor = NumpyActor.of(load_model(TrainedRun.from_path("zoo/masking100_bc")).policy)
        >>> obs = np.zeros((3, 9 * 50), np.float32)  # three sensors' vectors at N = 50
        >>> allowed = np.zeros((3, 51), bool)
        >>> allowed[:, :3] = True  # the null action and targets 1 and 2
        >>> logits = actor.logits(obs, allowed)
        >>> logits.shape, np.isfinite(logits[:, :3]).all(), np.isinf(logits[:, 3:]).all()
        ((3, 51), np.True_, np.True_)
    """

    def __init__(self, layouts, encoder: list[Layer], score: list[Layer], null: list[Layer],
                 embedding: np.ndarray | None, activation) -> None:  # fmt: skip
        self.layouts = layouts
        self.encoder, self.null, self.embedding, self.act = encoder, null, embedding, activation
        width = encoder[-1][0].shape[1]  # h
        first, bias = score[0]
        self.score_target = first[:width]  # the rows of h[c, n]
        self.score_view = first[width:]  # the rows of [pool[c], context[c]]
        self.score_bias, self.score_rest = bias, score[1:]
        self._indexes: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    @classmethod
    def of(cls, policy) -> NumpyActor | None:
        """The numpy actor of an SB3 policy whose ``mlp_extractor`` is a
        :class:`~ssa_marl.training.extractors.TargetScoringExtractor` (the target-scoring and
        conflict-free networks), or ``None`` for any other policy (a flat MLP, a recurrent
        one) or an activation other than ``tanh`` and ``relu``."""
        from ssa_marl.training.extractors import TargetScoringExtractor

        net = getattr(policy, "mlp_extractor", None)
        if not isinstance(net, TargetScoringExtractor) or hasattr(policy, "lstm_actor"):
            return None
        parts = [_layers(net.actor_encoder), _layers(net.score), _layers(net.null)]
        if any(p is None for p in parts):
            return None
        (encoder, act), (score, _), (null, _) = parts  # type: ignore[misc]
        embedding = None
        if net.embedding is not None:
            embedding = net.embedding.weight.detach().cpu().numpy().astype(np.float32)
        return cls(net.layouts, encoder, score, null, embedding, act)

    def _index(self, size: int) -> tuple[np.ndarray, np.ndarray]:
        if size not in self._indexes:
            _, _, target, context, _, _ = self.layouts(size, True)
            self._indexes[size] = (target.numpy(), context.numpy())
        return self._indexes[size]

    def logits(self, observations: np.ndarray, allowed: np.ndarray | None = None) -> np.ndarray:
        """The logits ``[B, C * (N + 1)]`` (null action first in each view) of the actor's
        observation vectors ``[B, D]`` of any catalogue size, as the torch module's
        ``forward_actor(obs, actor_only=True)`` computes them.

        Args:
            observations: ``[B, D]`` the actor's observation vectors.
            allowed: ``[B, C * (N + 1)]`` bool, the actions that may be taken, or ``None``
                (all). Only the allowed targets are scored; the others' logits are ``-inf``
                (a masked choice is the same, and scoring the few targets in view of a
                sensor is most of the saving on a large catalogue).
        """
        obs = np.asarray(observations, dtype=np.float32).reshape(-1, np.shape(observations)[-1])
        target_index, context_index = self._index(obs.shape[1])
        targets, context = obs[:, target_index], obs[:, context_index]  # [B, C, N, F], [B, C, E]
        b, c, n, _ = targets.shape
        if self.embedding is not None:
            emb = self.embedding
            targets = np.concatenate(
                [targets, np.broadcast_to(emb[None, :, None], (b, c, n, emb.shape[1]))], axis=-1
            )
            context = np.concatenate(
                [context, np.broadcast_to(emb[None], (b, c, emb.shape[1]))], axis=-1
            )
        h = _run(targets, self.encoder, self.act, last_activation=True)  # [B, C, N, h]
        both = np.concatenate([h.mean(axis=2), h.max(axis=2), context], axis=-1)  # [B, C, 2h+E]
        view = both @ self.score_view + self.score_bias  # [B, C, h]: once per view
        out = np.empty((b, c, n + 1), np.float32)
        out[:, :, 0] = _run(both, self.null, self.act, last_activation=False)[..., 0]
        if allowed is None:
            first = h @ self.score_target + view[:, :, None]
            out[:, :, 1:] = _run(self.act(first), self.score_rest, self.act, False)[..., 0]
        else:
            out[:, :, 1:] = -np.inf
            rows = np.nonzero(np.asarray(allowed, bool).reshape(b, c, n + 1)[:, :, 1:])
            first = h[rows] @ self.score_target + view[rows[0], rows[1]]
            out[:, :, 1:][rows] = _run(self.act(first), self.score_rest, self.act, False)[:, 0]
        return out.reshape(b, -1)
