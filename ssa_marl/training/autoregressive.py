"""A conflict-free centralised policy: the sensors choose in turn, each among the targets that
the sensors before it left (``ssa-marl train --scheme centralised --net autoregressive``).

The target-scoring network (:class:`~ssa_marl.training.extractors.TargetScoringExtractor`)
scores every target for every sensor, ``logit[m, a]`` with ``a = 0`` the null action. A
product of independent categoricals over those scores (``--net target_scoring``) may put two
sensors on one target. :class:`ConflictFreeDistribution` instead draws sensor ``0`` from its
masked scores, then sensor ``1`` from its scores with the target sensor ``0`` took masked as
well, and so on:

    ``pi(a) = prod_m softmax(logit[m] | allowed[m] and not taken by a[0..m-1])[a[m]]``

so no target is tasked twice (the null action is never taken away, and a sensor whose allowed
targets are all taken keeps the null action, as :func:`~ssa_marl.envs.masks.allowed_actions_batch`
does). Its log-probability of a given joint action is computed for every sensor at once
(teacher forcing); sampling goes sensor by sensor. Its entropy is the sum of the sensors'
conditional entropies given the actions last sampled or evaluated, whose expectation is the
joint entropy (the chain rule), as PPO's entropy bonus needs.

:class:`ConflictFreePolicy` is :class:`~ssa_marl.training.networks.TargetScoringPolicy` with this
distribution, for sb3-contrib's ``MaskablePPO``; as ``sb3:DIR`` it acts with the same rule
(:func:`~ssa_marl.policies.base.distinct_choice`).

>>> import torch
>>> dist = ConflictFreeDistribution([3, 3]).proba_distribution(torch.zeros(1, 6))
>>> dist.apply_masking(torch.ones(1, 6, dtype=torch.bool))
>>> [round(float(dist.log_prob(torch.tensor([a])).exp()), 4) for a in ([1, 1], [1, 2], [0, 0])]
[0.0, 0.1667, 0.1111]
"""

from __future__ import annotations

import torch
from sb3_contrib.common.maskable.distributions import MaskableDistribution, MaybeMasks
from torch import nn

from ssa_marl.training.networks import TargetScoringPolicy

_HUGE_NEG = -1e8  # sb3-contrib's masked logit: a probability of 0 without NaN gradients


def free_targets(masks: torch.Tensor, taken: torch.Tensor) -> torch.Tensor:
    """What a sensor may choose once the targets ``taken`` are gone: its allowed actions but
    the taken targets, and the null action when nothing else is left.

    Args:
        masks: ``[..., K]`` bool, the allowed actions (``0`` the null action).
        taken: ``[..., K]`` bool, the targets taken by the sensors before (column 0 ignored).

    Returns:
        ``[..., K]`` bool.

    Example:
        >>> free_targets(torch.tensor([[False, True, True]]), torch.tensor([[False, True, True]]))
        tensor([[ True, False, False]])
    """
    free = masks.clone()
    free[..., 1:] &= ~taken[..., 1:]
    free[..., 0] |= ~free[..., 1:].any(dim=-1)
    return free


class ConflictFreeDistribution(MaskableDistribution):
    """The sensors of a joint ``MultiDiscrete([K] * M)`` action choose in turn (sensor ``0``
    first), each among its allowed actions but the targets already taken.

    Args:
        action_dims: the action sizes ``[K] * M`` (every sensor the same ``K = N + 1``).

    Raises:
        ValueError: the sizes differ between sensors.

    Example:
        >>> import torch
        >>> dist = ConflictFreeDistribution([4] * 3).proba_distribution(torch.randn(5, 12))
        >>> dist.apply_masking(None)
        >>> actions = dist.sample()
        >>> [len(set(row[row > 0].tolist())) == int((row > 0).sum()) for row in actions]
        [True, True, True, True, True]
    """

    def __init__(self, action_dims: list[int]) -> None:
        super().__init__()
        if len(set(action_dims)) != 1:
            raise ValueError(f"every sensor needs the same action size, got {action_dims}")
        self.action_dims = [int(k) for k in action_dims]
        self.sensors, self.size = len(self.action_dims), self.action_dims[0]
        self.logits: torch.Tensor | None = None  # [B, M, K]
        self.masks: torch.Tensor | None = None  # [B, M, K] bool
        self._free: torch.Tensor | None = None  # [B, M, K]: the choices of the last actions

    def proba_distribution_net(self, latent_dim: int) -> nn.Module:
        """A linear layer to the flat logits (unused by :class:`ConflictFreePolicy`, whose
        network outputs the logits)."""
        return nn.Linear(latent_dim, sum(self.action_dims))

    def proba_distribution(self, action_logits: torch.Tensor) -> ConflictFreeDistribution:
        """Set the logits ``[B, M * K]`` (no masks until :meth:`apply_masking`)."""
        self.logits = action_logits.reshape(-1, self.sensors, self.size)
        self.masks, self._free = None, None
        return self

    def apply_masking(self, masks: MaybeMasks) -> None:
        """Set the allowed actions ``[B, M * K]`` (``None``: every action allowed)."""
        assert self.logits is not None, "set the logits first (proba_distribution)"
        if masks is None:
            self.masks = None
        else:
            device = self.logits.device
            self.masks = torch.as_tensor(masks, dtype=torch.bool, device=device).reshape(
                self.logits.shape
            )
        self._free = None

    def _allowed(self) -> torch.Tensor:
        assert self.logits is not None, "set the logits first (proba_distribution)"
        if self.masks is None:
            return torch.ones(self.logits.shape, dtype=torch.bool, device=self.logits.device)
        return self.masks

    def _log_softmax(self, free: torch.Tensor) -> torch.Tensor:
        assert self.logits is not None
        return torch.log_softmax(torch.where(free, self.logits, _HUGE_NEG), dim=-1)

    def _taken_before(self, actions: torch.Tensor) -> torch.Tensor:
        """``[B, M, K]`` bool: the targets that the sensors before each sensor chose."""
        chosen = nn.functional.one_hot(actions, self.size).bool()  # [B, M, K]
        before = chosen.cumsum(dim=1) - chosen.long()  # exclusive: sensors 0..m-1
        return before > 0

    def log_prob(self, actions: torch.Tensor) -> torch.Tensor:
        """The joint log-probability ``[B]`` of the joint actions ``[B, M]``: the sum of each
        sensor's log-probability among what the sensors before it left. A joint action with
        a duplicate target has probability 0 (a log-probability near ``-1e8``)."""
        actions = actions.reshape(-1, self.sensors).long()
        self._free = free_targets(self._allowed(), self._taken_before(actions))
        log_p = self._log_softmax(self._free).gather(-1, actions[..., None]).squeeze(-1)
        return log_p.sum(dim=1)

    def _choose(self, deterministic: bool) -> torch.Tensor:
        assert self.logits is not None, "set the logits first (proba_distribution)"
        allowed = self._allowed()
        batch = self.logits.shape[0]
        taken = torch.zeros(batch, self.size, dtype=torch.bool, device=self.logits.device)
        actions, frees = [], []
        rows = torch.arange(batch, device=self.logits.device)
        for m in range(self.sensors):  # M is a handful of sensors; each step is batched
            free = free_targets(allowed[:, m], taken)
            logits = torch.where(free, self.logits[:, m], _HUGE_NEG)
            if deterministic:
                a = logits.argmax(dim=-1)
            else:
                a = torch.distributions.Categorical(logits=logits).sample()
            taken[rows, a] = True
            actions.append(a)
            frees.append(free)
        self._free = torch.stack(frees, dim=1)
        return torch.stack(actions, dim=1)

    def sample(self) -> torch.Tensor:
        """Joint actions ``[B, M]`` drawn sensor by sensor."""
        return self._choose(deterministic=False)

    def mode(self) -> torch.Tensor:
        """The sensor-by-sensor most probable joint actions ``[B, M]``: each sensor takes its
        most probable action among what the sensors before it left (the first on a tie)."""
        return self._choose(deterministic=True)

    def entropy(self) -> torch.Tensor:
        """``[B]``: the sum of the sensors' conditional entropies given the joint actions last
        evaluated (:meth:`log_prob`) or drawn (an unbiased estimate of the joint entropy); a
        draw is made if there were none."""
        if self._free is None:
            self.sample()
        assert self._free is not None
        log_p = self._log_softmax(self._free)
        p_log_p = torch.where(self._free, log_p.exp() * log_p, torch.zeros_like(log_p))
        return -p_log_p.sum(dim=(1, 2))

    def actions_from_params(self, action_logits: torch.Tensor, deterministic: bool = False):
        """Joint actions of the logits ``action_logits`` (no masks)."""
        self.proba_distribution(action_logits)
        return self.get_actions(deterministic=deterministic)

    def log_prob_from_params(self, action_logits: torch.Tensor):
        """``(actions, log_prob)`` drawn from the logits (no masks)."""
        actions = self.actions_from_params(action_logits)
        return actions, self.log_prob(actions)


class ConflictFreePolicy(TargetScoringPolicy):
    """:class:`~ssa_marl.training.networks.TargetScoringPolicy` over the global state with the
    conflict-free joint action (:class:`ConflictFreeDistribution`), for sb3-contrib's
    ``MaskablePPO`` in the centralised scheme (``--net autoregressive``).

    Args:
        *args: :class:`~ssa_marl.training.networks.TargetScoringPolicy`'s arguments (``layout``
            the state view).
        **kwargs: its keywords.

    Raises:
        ValueError: the action space is not ``MultiDiscrete([N + 1] * M)``.

    Example:
        >>> from sb3_contrib import MaskablePPO
        >>> from ssa_marl.scenario import load_scenario
        >>> from ssa_marl.training import make_vec_env
        >>> from ssa_marl.training.layouts import layout_spec
        >>> scenario = load_scenario("action_masking_study_corrected",
        ...                          overrides={"targets.count": 2, "horizon_steps": 5})
        >>> vec = make_vec_env(scenario, scheme="centralised")
        >>> layout = layout_spec(scenario.observation, scenario.num_sensors, "state", False)
        >>> model = MaskablePPO(ConflictFreePolicy, vec, n_steps=8, batch_size=8, seed=0,
        ...                     policy_kwargs={"layout": layout, "net_arch": [8]})
        >>> from sb3_contrib.common.maskable.utils import get_action_masks
        >>> actions, _ = model.predict(vec.reset(), action_masks=get_action_masks(vec))
        >>> targets = actions[0][actions[0] > 0]  # 3 sensors over 2 targets: one at most idle
        >>> len(set(targets.tolist())) == len(targets)
        True
    """

    def _build(self, lr_schedule) -> None:
        nvec = getattr(self.action_space, "nvec", None)
        if nvec is None:
            raise ValueError("the conflict-free head needs the centralised MultiDiscrete action")
        self.action_dist = ConflictFreeDistribution([int(k) for k in nvec])
        super()._build(lr_schedule)
