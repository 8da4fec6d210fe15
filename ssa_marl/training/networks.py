"""A target-scoring policy: one shared network scores every target, at any catalogue size.

A flat MLP over ``N x F`` inputs has to learn the same per-target judgement once per target
index (``docs/learning.md``). :class:`TargetScoringPolicy` instead reads the observation's
per-target layout (:class:`~ssa_marl.features.ObservationLayout`) and, for each view ``c`` (the
deciding agent, or each sensor of the centralised joint action) and target ``n``:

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

from ssa_marl.features import ObservationBuilder, ObservationLayout
from ssa_marl.scenario import Observation

SENSOR_EMBEDDING = 8
"""Width of the learned sensor embedding of the centralised view."""


def layout_spec(observation: Observation, num_sensors: int, view: str, agent_id: bool) -> dict:
    """What a network needs to find the layout of any catalogue size (stored with the model)."""
    if view not in ("agent", "state"):
        raise ValueError(f"view must be 'agent' or 'state', got {view!r}")
    return {
        "observation": observation.model_dump(mode="json"),
        "num_sensors": int(num_sensors),
        "view": view,
        "agent_id": bool(agent_id),
    }


class _Layouts:
    """The layout of ``spec`` for the catalogue size implied by a vector length (cached)."""

    def __init__(self, spec: dict) -> None:
        self.spec = spec
        self.config = Observation.model_validate(spec["observation"])
        self._cache: dict[int, tuple[ObservationLayout, torch.Tensor, torch.Tensor]] = {}
        small, large = (self._layout(n).size for n in (1, 2))
        self.per_target, self.fixed = large - small, 2 * small - large

    def _layout(self, num_targets: int) -> ObservationLayout:
        builder = ObservationBuilder(self.config, num_targets, self.spec["num_sensors"])
        if self.spec["view"] == "state":
            return builder.state_layout()
        return builder.agent_layout(self.spec["agent_id"])

    def __call__(self, size: int) -> tuple[ObservationLayout, torch.Tensor, torch.Tensor]:
        if size not in self._cache:
            n, rest = divmod(size - self.fixed, self.per_target)
            if rest or n < 1:
                raise ValueError(
                    f"an observation of length {size} is no catalogue size of this layout "
                    f"({self.per_target} values per target + {self.fixed})"
                )
            layout = self._layout(n)
            self._cache[size] = (
                layout,
                torch.as_tensor(layout.target_index),
                torch.as_tensor(layout.context_index),
            )
        return self._cache[size]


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
        probe, _, _ = self.layouts(self.layouts.fixed + self.layouts.per_target)
        views, _, features = probe.target_index.shape
        context = probe.context_index.shape[1]
        self.views = views
        self.embedding = nn.Embedding(views, SENSOR_EMBEDDING) if views > 1 else None
        width = features + (SENSOR_EMBEDDING if self.embedding is not None else 0)
        ctx = context + (SENSOR_EMBEDDING if self.embedding is not None else 0)
        actor, critic = list(actor) or [64], list(critic) or [64]
        h, hv = actor[-1], critic[-1]
        self.actor_encoder = _mlp([width, *actor], activation, last_activation=True)
        self.score = _mlp([h + 2 * h + ctx, h, 1], activation, last_activation=False)
        self.null = _mlp([2 * h + ctx, h, 1], activation, last_activation=False)
        self.critic_encoder = _mlp([width, *critic], activation, last_activation=True)
        self.critic_head = _mlp([2 * hv + ctx, hv], activation, last_activation=True)
        self.latent_dim_pi = views * (probe.num_targets + 1)  # unused: action_net is identity
        self.latent_dim_vf = hv

    def reset_heads(self) -> None:
        """Small final layers: a near-uniform initial policy over the allowed actions."""
        for head in (self.score, self.null):
            nn.init.orthogonal_(head[-1].weight, gain=0.01)
            nn.init.zeros_(head[-1].bias)

    def _inputs(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``([B, C, N, F'], [B, C, E'])``: per-target features and the views' context."""
        _, target_index, context_index = self.layouts(obs.shape[-1])
        targets, context = obs[:, target_index], obs[:, context_index]
        if self.embedding is not None:
            emb = self.embedding.weight  # [C, K]
            b, c, n, _ = targets.shape
            targets = torch.cat([targets, emb[None, :, None].expand(b, c, n, -1)], dim=-1)
            context = torch.cat([context, emb[None].expand(b, c, -1)], dim=-1)
        return targets, context

    @staticmethod
    def _pool(h: torch.Tensor, dims: tuple[int, ...]) -> torch.Tensor:
        return torch.cat([h.mean(dim=dims), h.amax(dim=dims)], dim=-1)

    def forward_actor(self, obs: torch.Tensor) -> torch.Tensor:
        targets, context = self._inputs(obs)
        h = self.actor_encoder(targets)  # [B, C, N, H]
        pooled = self._pool(h, (2,))  # [B, C, 2H]
        n = h.shape[2]
        both = torch.cat([pooled, context], dim=-1)  # [B, C, 2H + E']
        scores = self.score(torch.cat([h, both[:, :, None].expand(-1, -1, n, -1)], dim=-1))
        logits = torch.cat([self.null(both), scores.squeeze(-1)], dim=-1)  # [B, C, N + 1]
        return logits.flatten(1)

    def forward_critic(self, obs: torch.Tensor) -> torch.Tensor:
        targets, context = self._inputs(obs)
        g = self.critic_encoder(targets)  # [B, C, N, H]
        return self.critic_head(torch.cat([self._pool(g, (1, 2)), context.mean(dim=1)], dim=-1))

    def forward(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return self.forward_actor(obs), self.forward_critic(obs)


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
        """Logits ``[B, C * (N + 1)]`` of observations ``[B, D]`` of any catalogue size."""
        x = torch.as_tensor(np.asarray(obs, dtype=np.float32) if not torch.is_tensor(obs) else obs)
        return self.mlp_extractor.forward_actor(x.reshape(-1, x.shape[-1]).float())


class TargetScoringPolicy(_TargetScoring, MaskableActorCriticPolicy):
    """The target-scoring policy for sb3-contrib's ``MaskablePPO``."""


class TargetScoringPPOPolicy(_TargetScoring, ActorCriticPolicy):
    """The target-scoring policy for SB3's ``PPO``."""
