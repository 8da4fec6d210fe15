"""The policy interface.

A policy decides for one sensor (:meth:`Policy.act`) and/or for the whole network
(:meth:`Policy.act_joint`). ``mask`` is a boolean array over the actions (index 0 = null,
``n + 1`` = target ``n``); ``info`` is what the environment gives, unchanged:

* :meth:`act`: the parallel env's ``infos[agent]``, whose ``"view"`` is a
  :class:`~ssa_marl.envs.view.CatalogueView` of *estimated* quantities (never the truth) and whose
  ``"sensor"`` is the index ``m`` the decision is for;
* :meth:`act_joint`: the centralised tasker's info, with the same ``"view"`` and
  ``"agent_observations"`` (``[M, D]``, every agent's observation vector).

So ``GreedyPolicy().act(obs["observation"], obs["action_mask"] > 0, infos[agent])`` works on
a raw ``parallel_env`` step. Decentralised scheme: one instance per sensor, each calling
:meth:`act` with that sensor's observation and mask. Centralised scheme: one instance calling
:meth:`act_joint` with every sensor's mask ``[M, N + 1]`` (the default calls :meth:`act` per
sensor with that sensor's observation vector and ``info["sensor"] = m``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ssa_marl.envs.view import CatalogueView
from ssa_marl.errors import PolicyError

__all__ = ["CatalogueView", "Policy", "PolicyError", "argmax_random_tie", "masked_choice"]


class Policy:
    """Base class: override :meth:`act` (per sensor) and/or :meth:`act_joint` (network)."""

    name = "policy"
    centralised_only = False  # True: cannot decide for one sensor alone

    def __init__(self) -> None:
        self.rng = np.random.default_rng(0)

    def reset(self, seed: int | np.random.SeedSequence | None = None) -> None:
        """Start an episode; ``seed`` drives every random choice of the policy."""
        self.rng = np.random.default_rng(seed)

    def act(self, observation: np.ndarray, mask: np.ndarray, info: dict[str, Any]) -> int:
        raise NotImplementedError(f"{self.name} does not decide for a single sensor")

    def check(self, scenario, scheme: str) -> None:
        """Raise :class:`PolicyError` if this policy cannot run ``scenario`` in ``scheme``
        (e.g. a trained model of another observation size); the default accepts everything."""

    def act_joint(self, observations: Any, masks: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        """``[M]`` actions for all sensors; ``masks`` is ``[M, N + 1]`` bool."""
        agents = info.get("agent_observations")
        return np.array(
            [
                self.act(
                    observations if agents is None else agents[m], masks[m], {**info, "sensor": m}
                )
                for m in range(len(masks))
            ],
            dtype=np.int64,
        )


def argmax_random_tie(values: np.ndarray, rng: np.random.Generator) -> int:
    """Index of the largest value, ties broken uniformly at random."""
    best = np.flatnonzero(values == values.max())
    return int(best[0] if best.size == 1 else rng.choice(best))


def masked_choice(
    logits: np.ndarray, masks: np.ndarray, deterministic: bool, rng: np.random.Generator
) -> np.ndarray:
    """One action per row of ``logits [B, K]`` among the allowed ``masks [B, K]``: the largest
    allowed logit, or a draw from the masked softmax."""
    masked = np.where(masks, logits.astype(np.float64), -np.inf)
    if deterministic:
        return masked.argmax(axis=1)
    z = np.exp(masked - masked.max(axis=1, keepdims=True))
    cumulative = np.cumsum(z / z.sum(axis=1, keepdims=True), axis=1)
    draws = rng.random((masked.shape[0], 1))
    return np.minimum((cumulative < draws).sum(axis=1), masked.shape[1] - 1)
