"""The shared-weight networks in SB3's ``mlp_extractor`` slot (plain ``torch`` modules).

:class:`TargetScoringExtractor` scores every target with one shared network, at any catalogue
size (the network of :class:`~ssa_marl.training.networks.TargetScoringPolicy`);
:class:`StateCriticExtractor` is the flat MLP actor with an MLP critic on the global state of
``--critic state`` (:class:`~ssa_marl.training.networks.StateCriticPolicy`). The policies that
put them in the slot are in :mod:`ssa_marl.training.networks`.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import torch
from torch import nn

from ssa_marl.training.layouts import _Layouts

SENSOR_EMBEDDING = 8
"""Width of the learned sensor embedding of the centralised view."""


def _mlp(sizes: Sequence[int], activation: type[nn.Module], last_activation: bool) -> nn.Sequential:
    layers: list[nn.Module] = []
    for k, (a, b) in enumerate(itertools.pairwise(sizes)):
        layers.append(nn.Linear(a, b))
        if last_activation or k < len(sizes) - 2:
            layers.append(activation())
    return nn.Sequential(*layers)


class TargetScoringExtractor(nn.Module):
    """The target-scoring network in SB3's ``mlp_extractor`` slot: ``forward_actor`` returns
    the logits themselves ``[B, C * (N + 1)]`` (``C`` views: 1 for an agent's vector, ``M`` for
    the state; the policy's ``action_net`` is the identity), ``forward_critic`` a pooled latent
    ``[B, H]`` for the value head. The catalogue size ``N`` is read from each batch's vector
    length.

    Args:
        spec: the :func:`layout_spec` of the observations.
        actor: hidden sizes of the per-target encoder of the actor (``[]``: ``[64]``); the last
            is the width ``h`` of the target encodings.
        critic: hidden sizes of the critic's per-target encoder (``[]``: ``[64]``); the last is
            the latent width ``H``.
        activation: the activation class, e.g. ``torch.nn.Tanh``.

    Example:
        >>> import torch
        >>> from ssa_marl.scenario import load_scenario
        >>> from ssa_marl.training.layouts import layout_spec
        >>> scenario = load_scenario("action_masking_study_corrected",
        ...                          overrides={"targets.count": 4})
        >>> spec = layout_spec(scenario.observation, scenario.num_sensors, "agent", False)
        >>> net = TargetScoringExtractor(spec, [16], [16], torch.nn.Tanh)
        >>> obs = torch.zeros(2, 28)  # two agent vectors at N = 4
        >>> tuple(net.forward_actor(obs).shape), tuple(net.forward_critic(obs).shape)
        ((2, 5), (2, 16))
        >>> tuple(net.forward_actor(torch.zeros(2, 70)).shape)  # N = 10, the same weights
        (2, 11)
    """

    def __init__(
        self, spec: dict, actor: Sequence[int], critic: Sequence[int], activation: type[nn.Module]
    ) -> None:
        super().__init__()
        self.layouts = _Layouts(spec)
        _, _, a_target, a_context, c_target, c_context = self.layouts(sum(self.layouts.full_line))
        views, features, context = a_target.shape[0], a_target.shape[2], a_context.shape[1]
        c_views, c_features, c_context_width = (
            c_target.shape[0],
            c_target.shape[2],
            c_context.shape[1],
        )
        # A learned embedding tells the sensors of a multi-view (state) layout apart.
        self.embedding = nn.Embedding(views, SENSOR_EMBEDDING) if views > 1 else None
        self.critic_embedding = nn.Embedding(c_views, SENSOR_EMBEDDING) if c_views > 1 else None
        extra = SENSOR_EMBEDDING if views > 1 else 0
        c_extra = SENSOR_EMBEDDING if c_views > 1 else 0
        actor, critic = list(actor) or [64], list(critic) or [64]
        h, hv = actor[-1], critic[-1]
        self.actor_encoder = _mlp([features + extra, *actor], activation, last_activation=True)
        self.score = _mlp([3 * h + context + extra, h, 1], activation, last_activation=False)
        self.null = _mlp([2 * h + context + extra, h, 1], activation, last_activation=False)
        self.critic_encoder = _mlp([c_features + c_extra, *critic], activation, True)
        self.critic_head = _mlp([2 * hv + c_context_width + c_extra, hv], activation, True)
        self.latent_dim_pi = views * 2  # unused: the policy's action_net is the identity
        self.latent_dim_vf = hv

    def reset_heads(self) -> None:
        """Initialise the final layers of the score and null heads small (orthogonal, gain
        0.01, zero bias): a near-uniform initial policy over the allowed actions."""
        for head in (self.score, self.null):
            final = head[-1]
            assert isinstance(final, nn.Linear)  # _mlp ends a head with its linear layer
            nn.init.orthogonal_(final.weight, gain=0.01)
            nn.init.zeros_(final.bias)

    @staticmethod
    def _inputs(obs, target_index, context_index, embedding) -> tuple[torch.Tensor, torch.Tensor]:
        """``([B, C, N, F'], [B, C, E'])``: per-target features and the views' context."""
        targets, context = obs[:, target_index], obs[:, context_index]
        if embedding is not None:
            emb = embedding.weight  # [C, K]
            b, c, n, _ = targets.shape
            targets = torch.cat([targets, emb[None, :, None].expand(b, c, n, -1)], dim=-1)
            context = torch.cat([context, emb[None].expand(b, c, -1)], dim=-1)
        return targets, context

    @staticmethod
    def _pool(h: torch.Tensor, dims: tuple[int, ...]) -> torch.Tensor:
        return torch.cat([h.mean(dim=dims), h.amax(dim=dims)], dim=-1)

    def forward_actor(self, obs: torch.Tensor, actor_only: bool = False) -> torch.Tensor:
        """The action logits of a batch, view after view (null action first).

        Args:
            obs: observation vectors ``[B, D]`` of any catalogue size.
            actor_only: ``obs`` is the actor's part alone (a state critic's state not
                appended).

        Returns:
            The logits ``[B, C * (N + 1)]``.
        """
        _, _, target_index, context_index, _, _ = self.layouts(obs.shape[-1], actor_only)
        targets, context = self._inputs(obs, target_index, context_index, self.embedding)
        h = self.actor_encoder(targets)  # [B, C, N, H]
        pooled = self._pool(h, (2,))  # [B, C, 2H]
        n = h.shape[2]
        both = torch.cat([pooled, context], dim=-1)  # [B, C, 2H + E']
        scores = self.score(torch.cat([h, both[:, :, None].expand(-1, -1, n, -1)], dim=-1))
        logits = torch.cat([self.null(both), scores.squeeze(-1)], dim=-1)  # [B, C, N + 1]
        return logits.flatten(1)

    def forward_critic(self, obs: torch.Tensor) -> torch.Tensor:
        """The critic's latent ``[B, H]`` of observation vectors ``[B, D]`` (the state
        appended with a state critic): the critic head of the pooled target encodings and the
        views' mean context."""
        _, _, _, _, target_index, context_index = self.layouts(obs.shape[-1])
        x = self.layouts.critic_input(obs)  # obs, or the state pooled over the sensors
        targets, context = self._inputs(x, target_index, context_index, self.critic_embedding)
        g = self.critic_encoder(targets)  # [B, C, N, H]
        return self.critic_head(torch.cat([self._pool(g, (1, 2)), context.mean(dim=1)], dim=-1))

    def forward(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``(logits [B, C * (N + 1)], critic latent [B, H])`` of observation vectors
        ``[B, D]``."""
        return self.forward_actor(obs), self.forward_critic(obs)


# -- a flat MLP actor with a state critic (MAPPO-style) ------------------------------------------


class StateCriticExtractor(nn.Module):
    """SB3's ``mlp_extractor`` slot for vectors ``[agent observation, global state]``: the actor
    MLP reads the first ``actor_size`` values, the critic MLP the state after them.

    Args:
        actor_size: ``D``, the length of the agent's observation (the actor's input).
        critic_size: ``S``, the length of the global state after it (the critic's input).
        actor: hidden sizes of the actor MLP (at least one layer).
        critic: hidden sizes of the critic MLP (at least one layer).
        activation: the activation class, e.g. ``torch.nn.Tanh``.

    Example:
        >>> import torch
        >>> net = StateCriticExtractor(28, 36, [8], [16], torch.nn.Tanh)
        >>> actor, critic = net(torch.zeros(2, 28 + 36))
        >>> tuple(actor.shape), tuple(critic.shape)
        ((2, 8), (2, 16))
    """

    def __init__(
        self,
        actor_size: int,
        critic_size: int,
        actor: Sequence[int],
        critic: Sequence[int],
        activation: type[nn.Module],
    ) -> None:
        super().__init__()
        self.actor_size = actor_size
        self.policy_net = _mlp([actor_size, *actor], activation, last_activation=True)
        self.value_net = _mlp([critic_size, *critic], activation, last_activation=True)
        self.latent_dim_pi, self.latent_dim_vf = actor[-1], critic[-1]

    def forward_actor(self, obs: torch.Tensor, actor_only: bool = False) -> torch.Tensor:
        """The actor's latent ``[B, actor[-1]]`` of vectors ``[B, D + S]`` (``actor_only``:
        of the agent's observations ``[B, D]`` alone)."""
        return self.policy_net(obs if actor_only else obs[:, : self.actor_size])

    def forward_critic(self, obs: torch.Tensor) -> torch.Tensor:
        """The critic's latent ``[B, critic[-1]]`` of the state part of vectors ``[B, D + S]``."""
        return self.value_net(obs[:, self.actor_size :])

    def forward(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``(actor latent, critic latent)`` of vectors ``[B, D + S]``."""
        return self.forward_actor(obs), self.forward_critic(obs)
