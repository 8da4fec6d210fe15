"""A target-scoring policy: one shared network scores every target, at any catalogue size.

A flat MLP over ``N x F`` inputs has to learn the same per-target judgement once per target
index (``docs/learning.md``). :class:`TargetScoringPolicy` instead reads the observation's
per-target layout (:class:`~ssa_marl.envs.observations.ObservationLayout`) and, for each
view ``c`` (the deciding agent, or each sensor of the centralised joint action) and target ``n``:

* encodes the target's features ``x[c, n]`` (plus a learned sensor embedding in the
  centralised view) with a shared MLP into ``h[c, n]``;
* pools ``mean_n h`` and ``max_n h`` (a deep-sets summary of the whole catalogue);
* scores ``logit[c, n + 1] = score([h[c, n], pool[c], context[c]])`` and the null action
  ``logit[c, 0] = null([pool[c], context[c]])``; the action masks apply to these logits;
* the value head reads a separate encoder's pool over every target (and view).

The scores are equivariant to permuting the targets and the weights do not depend on ``N``: a
model trained at ``N = 20`` scores a catalogue of 100 (``sb3:`` loading relaxes the size check
for this network). For sb3-contrib's ``MaskablePPO`` (``TargetScoringPolicy``) and SB3's ``PPO``
(``TargetScoringPPOPolicy``).
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from typing import Any

import numpy as np
import torch
from sb3_contrib.common.maskable.policies import MaskableActorCriticPolicy
from stable_baselines3.common.policies import ActorCriticPolicy
from torch import nn

from ssa_marl.envs.observations import ObservationBuilder, ObservationLayout
from ssa_marl.scenario import Observation

SENSOR_EMBEDDING = 8
"""Width of the learned sensor embedding of the centralised view."""


def layout_spec(
    observation: Observation, num_sensors: int, view: str, agent_id: bool, critic: str = "local"
) -> dict:
    """What a network needs to find the layout of any catalogue size (stored with the model).
    ``critic="state"``: each vector is the agent's, then the global state (for the critic)."""
    if view not in ("agent", "state"):
        raise ValueError(f"view must be 'agent' or 'state', got {view!r}")
    if critic not in ("local", "state") or (critic == "state" and view != "agent"):
        raise ValueError(f"critic must be 'local', or 'state' with the agent view; got {critic!r}")
    return {
        "observation": observation.model_dump(mode="json"),
        "num_sensors": int(num_sensors),
        "view": view,
        "agent_id": bool(agent_id),
        "critic": critic,
    }


class _Layouts:
    """The layouts of ``spec`` for the catalogue size implied by a vector length (cached):
    the actor's view and, with a state critic, the state appended after it."""

    def __init__(self, spec: dict) -> None:
        self.spec = spec
        self.config = Observation.model_validate(spec["observation"])
        self.state_critic = spec.get("critic", "local") == "state"
        self._cache: dict[tuple[int, bool], tuple] = {}
        self.actor_line = self._line(lambda n: self._actor(n).size)
        self.full_line = self._line(lambda n: self._full_size(n))

    @staticmethod
    def _line(size_of) -> tuple[int, int]:
        """``(per target, fixed)``: vector lengths are affine in the catalogue size."""
        small, large = size_of(1), size_of(2)
        return large - small, 2 * small - large

    def _builder(self, n: int) -> ObservationBuilder:
        return ObservationBuilder(self.config, n, self.spec["num_sensors"])

    def _actor(self, n: int) -> ObservationLayout:
        if self.spec["view"] == "state":
            return self._builder(n).state_layout()
        return self._builder(n).agent_layout(self.spec["agent_id"])

    def _full_size(self, n: int) -> int:
        size = self._actor(n).size
        return size + self._builder(n).state_size if self.state_critic else size

    def __call__(self, size: int, actor_only: bool = False) -> tuple:
        """``(N, actor size, actor target index, actor context index, critic target index,
        critic context index)`` for a vector of length ``size`` (the actor's part alone with
        ``actor_only``)."""
        key = (size, actor_only or not self.state_critic)
        if key not in self._cache:
            per_target, fixed = self.actor_line if key[1] else self.full_line
            n, rest = divmod(size - fixed, per_target)
            if rest or n < 1:
                raise ValueError(
                    f"an observation of length {size} is no catalogue size of this layout "
                    f"({per_target} values per target + {fixed})"
                )
            actor = self._actor(n)
            critic_target, critic_context = actor.target_index, actor.context_index
            if self.state_critic:
                state = self._builder(n).state_layout()
                critic_target = state.target_index + actor.size
                critic_context = state.context_index + actor.size
            self._cache[key] = (
                n,
                actor.size,
                *(torch.as_tensor(a) for a in (actor.target_index, actor.context_index)),
                *(torch.as_tensor(a) for a in (critic_target, critic_context)),
            )
        return self._cache[key]


def _mlp(sizes: Sequence[int], activation: type[nn.Module], last_activation: bool) -> nn.Sequential:
    layers: list[nn.Module] = []
    for k, (a, b) in enumerate(itertools.pairwise(sizes)):
        layers.append(nn.Linear(a, b))
        if last_activation or k < len(sizes) - 2:
            layers.append(activation())
    return nn.Sequential(*layers)


class TargetScoringExtractor(nn.Module):
    """SB3's ``mlp_extractor`` slot: ``forward_actor`` returns the logits themselves
    ``[B, C * (N + 1)]`` (the policy's ``action_net`` is the identity), ``forward_critic`` a
    pooled latent ``[B, H]``."""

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
        """Small final layers: a near-uniform initial policy over the allowed actions."""
        for head in (self.score, self.null):
            nn.init.orthogonal_(head[-1].weight, gain=0.01)
            nn.init.zeros_(head[-1].bias)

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
        """Logits ``[B, C * (N + 1)]``; ``actor_only``: ``obs`` is the actor's part alone (a
        state critic's state not appended)."""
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
        _, _, _, _, target_index, context_index = self.layouts(obs.shape[-1])
        targets, context = self._inputs(obs, target_index, context_index, self.critic_embedding)
        g = self.critic_encoder(targets)  # [B, C, N, H]
        return self.critic_head(torch.cat([self._pool(g, (1, 2)), context.mean(dim=1)], dim=-1))

    def forward(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return self.forward_actor(obs), self.forward_critic(obs)


def _as_batch(obs: np.ndarray | torch.Tensor) -> torch.Tensor:
    x = obs if torch.is_tensor(obs) else torch.as_tensor(np.asarray(obs, dtype=np.float32))
    return x.reshape(-1, x.shape[-1]).float()


class _TargetScoring:
    """Turns an SB3 actor-critic policy into a target-scoring one (module docstring)."""

    def __init__(self, *args: Any, layout: dict, **kwargs: Any) -> None:
        self.layout = layout
        super().__init__(*args, **kwargs)

    def _build_mlp_extractor(self) -> None:
        arch = self.net_arch
        actor, critic = (arch["pi"], arch["vf"]) if isinstance(arch, dict) else (arch, arch)
        self.mlp_extractor = TargetScoringExtractor(self.layout, actor, critic, self.activation_fn)

    def _build(self, lr_schedule) -> None:
        super()._build(lr_schedule)
        self.action_net = nn.Identity()  # the extractor's actor output is the logits
        self.mlp_extractor.reset_heads()
        self.optimizer = self.optimizer_class(
            self.parameters(), lr=lr_schedule(1), **self.optimizer_kwargs
        )

    def _get_constructor_parameters(self) -> dict[str, Any]:
        return {**super()._get_constructor_parameters(), "layout": self.layout}

    def action_logits(self, obs: np.ndarray | torch.Tensor) -> torch.Tensor:
        """Logits ``[B, C * (N + 1)]`` of the actor's observations ``[B, D]`` (no state
        appended) of any catalogue size."""
        x = _as_batch(obs)
        return self.mlp_extractor.forward_actor(x, actor_only=True)


class TargetScoringPolicy(_TargetScoring, MaskableActorCriticPolicy):
    """The target-scoring policy for sb3-contrib's ``MaskablePPO``."""


class TargetScoringPPOPolicy(_TargetScoring, ActorCriticPolicy):
    """The target-scoring policy for SB3's ``PPO``."""


# -- a flat MLP actor with a state critic (MAPPO-style) ------------------------------------------


class StateCriticExtractor(nn.Module):
    """SB3's ``mlp_extractor`` slot for vectors ``[agent observation, global state]``: the actor
    MLP reads the first ``actor_size`` values, the critic MLP the state after them."""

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
        return self.policy_net(obs if actor_only else obs[:, : self.actor_size])

    def forward_critic(self, obs: torch.Tensor) -> torch.Tensor:
        return self.value_net(obs[:, self.actor_size :])

    def forward(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return self.forward_actor(obs), self.forward_critic(obs)


class _StateCritic:
    """An SB3 actor-critic policy whose critic sees the global state (``--critic state``)."""

    def __init__(self, *args: Any, actor_size: int, **kwargs: Any) -> None:
        self.actor_size = actor_size
        super().__init__(*args, **kwargs)

    def _build_mlp_extractor(self) -> None:
        arch = self.net_arch
        actor, critic = (arch["pi"], arch["vf"]) if isinstance(arch, dict) else (arch, arch)
        critic_size = self.features_dim - self.actor_size
        self.mlp_extractor = StateCriticExtractor(
            self.actor_size, critic_size, actor, critic, self.activation_fn
        )

    def _get_constructor_parameters(self) -> dict[str, Any]:
        return {**super()._get_constructor_parameters(), "actor_size": self.actor_size}

    def action_logits(self, obs: np.ndarray | torch.Tensor) -> torch.Tensor:
        """Logits of the actor's observations ``[B, actor_size]`` (no state appended)."""
        return self.action_net(self.mlp_extractor.forward_actor(_as_batch(obs), actor_only=True))


class StateCriticPolicy(_StateCritic, MaskableActorCriticPolicy):
    """MLP actor on the agent's observation, MLP critic on the global state (``MaskablePPO``)."""


class StateCriticPPOPolicy(_StateCritic, ActorCriticPolicy):
    """The same for SB3's ``PPO``."""
