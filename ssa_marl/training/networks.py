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

This module holds the SB3 policy classes; the networks they put in SB3's ``mlp_extractor``
slot are in :mod:`ssa_marl.training.extractors`, the observation layouts in
:mod:`ssa_marl.training.layouts`.

>>> import numpy as np
>>> from sb3_contrib import MaskablePPO
>>> from ssa_marl.scenario import load_scenario
>>> from ssa_marl.training import make_vec_env
>>> from ssa_marl.training.layouts import layout_spec
>>> scenario = load_scenario("action_masking_study_corrected",
...                          overrides={"targets.count": 4, "horizon_steps": 5})
>>> layout = layout_spec(scenario.observation, scenario.num_sensors, "agent", agent_id=False)
>>> model = MaskablePPO(TargetScoringPolicy, make_vec_env(scenario, scheme="decentralised"),
...                     n_steps=8, batch_size=8, policy_kwargs={"layout": layout, "net_arch": [8]})
>>> tuple(model.policy.action_logits(np.zeros((2, 70), np.float32)).shape)  # N = 10 as well
(2, 11)
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import torch
from sb3_contrib.common.maskable.policies import MaskableActorCriticPolicy
from stable_baselines3.common.policies import ActorCriticPolicy
from torch import nn

from ssa_marl._compat import moved_names
from ssa_marl.training.extractors import StateCriticExtractor, TargetScoringExtractor

if not TYPE_CHECKING:  # the names of 0.5 that live elsewhere now (deprecated; not typed)
    __getattr__ = moved_names(__name__)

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
        >>> from ssa_marl.training.layouts import layout_spec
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
        >>> from ssa_marl.training.layouts import layout_spec
        >>> scenario = load_scenario("action_masking_study_corrected",
        ...                          overrides={"targets.count": 4, "horizon_steps": 5})
        >>> layout = layout_spec(scenario.observation, scenario.num_sensors, "agent", False)
        >>> model = PPO(TargetScoringPPOPolicy, make_vec_env(scenario, scheme="decentralised"),
        ...             n_steps=8, batch_size=8, policy_kwargs={"layout": layout, "net_arch": [8]})
        >>> tuple(model.policy.action_logits(np.zeros((2, 28), np.float32)).shape)
        (2, 5)
    """


# -- a flat MLP actor with a state critic (MAPPO-style) ------------------------------------------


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
        >>> from ssa_marl.training.layouts import layout_spec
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
        >>> from ssa_marl.training.layouts import layout_spec
        >>> vec = make_vec_env("action_masking_study_corrected", scheme="decentralised",
        ...                    critic="state", overrides={"targets.count": 4, "horizon_steps": 5})
        >>> model = PPO(StateCriticPPOPolicy, vec, n_steps=8, batch_size=8,
        ...             policy_kwargs={"actor_size": 28, "net_arch": [8]})
        >>> tuple(model.policy.action_logits(np.zeros((2, 28), np.float32)).shape)
        (2, 5)
    """
