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

:class:`StateCriticPolicy` (``StateCriticPPOPolicy`` for ``PPO``) is the flat MLP of
``--critic state``: the actor reads the agent's observation, the critic the global state after
it (MAPPO-style centralised training, decentralised execution).

>>> import numpy as np
>>> from sb3_contrib import MaskablePPO
>>> from ssa_marl.scenario import load_scenario
>>> from ssa_marl.training import make_vec_env
>>> scenario = load_scenario("action_masking_study_corrected",
...                          overrides={"targets.count": 4, "horizon_steps": 5})
>>> layout = layout_spec(scenario.observation, scenario.num_sensors, "agent", agent_id=False)
>>> model = MaskablePPO(TargetScoringPolicy, make_vec_env(scenario, scheme="decentralised"),
...                     n_steps=8, batch_size=8, policy_kwargs={"layout": layout, "net_arch": [8]})
>>> tuple(model.policy.action_logits(np.zeros((2, 70), np.float32)).shape)  # N = 10 as well
(2, 11)
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import torch
from sb3_contrib.common.maskable.policies import MaskableActorCriticPolicy
from stable_baselines3.common.policies import ActorCriticPolicy
from torch import nn

from ssa_marl.envs.observations import ObservationBuilder, ObservationLayout
from ssa_marl.scenario import Observation

if TYPE_CHECKING:
    from stable_baselines3.common.policies import BasePolicy
    from stable_baselines3.common.type_aliases import Schedule

    class _ActorCriticBase(BasePolicy):
        """What the mixins below use of the SB3 or sb3-contrib actor-critic policy they are
        mixed into (both declare these)."""

        net_arch: list[int] | dict[str, list[int]]
        activation_fn: type[nn.Module]
        features_dim: int
        action_net: nn.Module

        def _build(self, lr_schedule: Schedule) -> None: ...

else:  # at run time the mixins precede the policy class in the MRO
    _ActorCriticBase = object

SENSOR_EMBEDDING = 8
"""Width of the learned sensor embedding of the centralised view."""


def layout_spec(
    observation: Observation, num_sensors: int, view: str, agent_id: bool, critic: str = "local"
) -> dict:
    """What a network needs to find the observation layout at any catalogue size (stored with
    the model, as the ``layout`` keyword of :class:`TargetScoringPolicy`).

    Args:
        observation: the scenario's observation settings (``scenario.observation``).
        num_sensors: ``M``, the sensors of the scenario.
        view: ``"agent"`` (one agent's vector: the decentralised scheme) or ``"state"`` (the
            global state: the centralised scheme, one view per sensor).
        agent_id: the agent's vector ends with the one-hot sensor id.
        critic: ``"local"``, or ``"state"`` (agent view only: each vector is the agent's, then
            the global state, for the critic).

    Returns:
        A JSON-friendly mapping: ``observation`` (the settings), ``num_sensors``, ``view``,
        ``agent_id`` and ``critic``.

    Raises:
        ValueError: a bad ``view`` or ``critic``, or ``critic="state"`` with the state view.

    Example:
        >>> from ssa_marl.scenario import load_scenario
        >>> scenario = load_scenario("action_masking_study_corrected")
        >>> spec = layout_spec(scenario.observation, scenario.num_sensors, "agent", False)
        >>> spec["view"], spec["num_sensors"], spec["critic"]
        ('agent', 3, 'local')
    """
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
        targets, context = self._inputs(obs, target_index, context_index, self.critic_embedding)
        g = self.critic_encoder(targets)  # [B, C, N, H]
        return self.critic_head(torch.cat([self._pool(g, (1, 2)), context.mean(dim=1)], dim=-1))

    def forward(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``(logits [B, C * (N + 1)], critic latent [B, H])`` of observation vectors
        ``[B, D]``."""
        return self.forward_actor(obs), self.forward_critic(obs)


def _as_batch(obs: np.ndarray | torch.Tensor) -> torch.Tensor:
    x = obs if torch.is_tensor(obs) else torch.as_tensor(np.asarray(obs, dtype=np.float32))
    return x.reshape(-1, x.shape[-1]).float()


class _TargetScoring(_ActorCriticBase):
    """Turns an SB3 actor-critic policy into a target-scoring one: its ``mlp_extractor`` is a
    :class:`TargetScoringExtractor` of the ``layout`` keyword, whose actor output is the logits
    (``action_net`` the identity)."""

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
        self.optimizer = self.optimizer_class(  # type: ignore[call-arg]  # SB3: type[Optimizer]
            self.parameters(), lr=lr_schedule(1), **self.optimizer_kwargs
        )

    def _get_constructor_parameters(self) -> dict[str, Any]:
        return {**super()._get_constructor_parameters(), "layout": self.layout}

    def action_logits(self, obs: np.ndarray | torch.Tensor) -> torch.Tensor:
        """Logits ``[B, C * (N + 1)]`` of the actor's observations ``[B, D]`` (no state
        appended) of any catalogue size."""
        x = _as_batch(obs)
        return self.mlp_extractor.forward_actor(x, actor_only=True)


# The ignores below: the mixins put their own networks in the slot SB3 types as MlpExtractor.
class TargetScoringPolicy(_TargetScoring, MaskableActorCriticPolicy):  # type: ignore[misc]
    """The target-scoring policy for sb3-contrib's ``MaskablePPO``: every target scored by
    one shared network (:class:`TargetScoringExtractor`), the masks applied to the scores; it
    runs at any catalogue size (:meth:`action_logits`).

    Args:
        layout: the :func:`layout_spec` of the observations (saved with the model).
        *args: ``MaskableActorCriticPolicy``'s positional arguments (observation space,
            action space, learning-rate schedule), which ``MaskablePPO`` passes.
        **kwargs: its keywords (``policy_kwargs``): ``net_arch`` gives the hidden sizes of the
            per-target encoders (a list, or ``{"pi": [...], "vf": [...]}``), ``activation_fn``
            their activation.

    Example:
        >>> import numpy as np
        >>> from sb3_contrib import MaskablePPO
        >>> from ssa_marl.scenario import load_scenario
        >>> from ssa_marl.training import make_vec_env
        >>> scenario = load_scenario("action_masking_study_corrected",
        ...                          overrides={"targets.count": 4, "horizon_steps": 5})
        >>> vec = make_vec_env(scenario, scheme="centralised")
        >>> layout = layout_spec(scenario.observation, scenario.num_sensors, "state", False)
        >>> model = MaskablePPO(TargetScoringPolicy, vec, n_steps=8, batch_size=8,
        ...                     policy_kwargs={"layout": layout, "net_arch": [8]})
        >>> tuple(model.policy.action_logits(vec.reset()).shape)  # 3 sensors x (4 targets + 1)
        (1, 15)
    """


class TargetScoringPPOPolicy(_TargetScoring, ActorCriticPolicy):  # type: ignore[misc]
    """The target-scoring policy for SB3's ``PPO`` (no masks in training): every target scored
    by one shared network (:class:`TargetScoringExtractor`), at any catalogue size.

    Args:
        layout: the :func:`layout_spec` of the observations (saved with the model).
        *args: ``ActorCriticPolicy``'s positional arguments, which ``PPO`` passes.
        **kwargs: its keywords (``policy_kwargs``): ``net_arch`` gives the hidden sizes of the
            per-target encoders, ``activation_fn`` their activation.

    Example:
        >>> import numpy as np
        >>> from stable_baselines3 import PPO
        >>> from ssa_marl.scenario import load_scenario
        >>> from ssa_marl.training import make_vec_env
        >>> scenario = load_scenario("action_masking_study_corrected",
        ...                          overrides={"targets.count": 4, "horizon_steps": 5})
        >>> layout = layout_spec(scenario.observation, scenario.num_sensors, "agent", False)
        >>> model = PPO(TargetScoringPPOPolicy, make_vec_env(scenario, scheme="decentralised"),
        ...             n_steps=8, batch_size=8, policy_kwargs={"layout": layout, "net_arch": [8]})
        >>> tuple(model.policy.action_logits(np.zeros((2, 28), np.float32)).shape)
        (2, 5)
    """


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


class _StateCritic(_ActorCriticBase):
    """An SB3 actor-critic policy whose critic sees the global state (``--critic state``):
    its ``mlp_extractor`` is a :class:`StateCriticExtractor` split at ``actor_size``."""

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


class StateCriticPolicy(_StateCritic, MaskableActorCriticPolicy):  # type: ignore[misc]
    """An MLP actor on the agent's observation and an MLP critic on the global state after it,
    for sb3-contrib's ``MaskablePPO`` (``--critic state``). The actor never reads the state, so
    the policy acts on the agent's observation alone (:meth:`action_logits`).

    Args:
        actor_size: ``D``, the length of the agent's observation at the start of each vector.
        *args: ``MaskableActorCriticPolicy``'s positional arguments, which ``MaskablePPO``
            passes.
        **kwargs: its keywords (``policy_kwargs``): ``net_arch`` gives the hidden sizes of
            both MLPs (a list, or ``{"pi": [...], "vf": [...]}``), ``activation_fn`` their
            activation.

    Example:
        >>> import numpy as np
        >>> from sb3_contrib import MaskablePPO
        >>> from ssa_marl.training import make_vec_env
        >>> vec = make_vec_env("action_masking_study_corrected", scheme="decentralised",
        ...                    critic="state", overrides={"targets.count": 4, "horizon_steps": 5})
        >>> vec.observation_space.shape  # the agent's 28 values, then the state's 36
        (64,)
        >>> model = MaskablePPO(StateCriticPolicy, vec, n_steps=8, batch_size=8,
        ...                     policy_kwargs={"actor_size": 28, "net_arch": [8]})
        >>> tuple(model.policy.action_logits(np.zeros((2, 28), np.float32)).shape)
        (2, 5)
    """


class StateCriticPPOPolicy(_StateCritic, ActorCriticPolicy):  # type: ignore[misc]
    """An MLP actor on the agent's observation and an MLP critic on the global state after it,
    for SB3's ``PPO`` (``--critic state`` without masks in training).

    Args:
        actor_size: ``D``, the length of the agent's observation at the start of each vector.
        *args: ``ActorCriticPolicy``'s positional arguments, which ``PPO`` passes.
        **kwargs: its keywords (``policy_kwargs``): ``net_arch`` and ``activation_fn`` of both
            MLPs.

    Example:
        >>> import numpy as np
        >>> from stable_baselines3 import PPO
        >>> from ssa_marl.training import make_vec_env
        >>> vec = make_vec_env("action_masking_study_corrected", scheme="decentralised",
        ...                    critic="state", overrides={"targets.count": 4, "horizon_steps": 5})
        >>> model = PPO(StateCriticPPOPolicy, vec, n_steps=8, batch_size=8,
        ...             policy_kwargs={"actor_size": 28, "net_arch": [8]})
        >>> tuple(model.policy.action_logits(np.zeros((2, 28), np.float32)).shape)
        (2, 5)
    """
