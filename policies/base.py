"""The policy interface and the estimated-catalogue view that heuristics read.

A policy decides for one sensor (:meth:`Policy.act`) and/or for the whole network
(:meth:`Policy.act_joint`). ``mask`` is a boolean array over the actions (index 0 = null,
``n + 1`` = target ``n``); ``info`` is the environment's info plus:

* ``info["view"]``: a :class:`CatalogueView` of *estimated* quantities (never the truth);
* ``info["sensor"]``: the sensor index ``m`` the decision is for (in :meth:`act`).

Decentralised scheme: one instance per sensor, each calling :meth:`act` with that sensor's
observation and mask. Centralised scheme: one instance calling :meth:`act_joint` with every
sensor's mask ``[M, N + 1]`` (the default loops :meth:`act` over the sensors).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ssa_marl.world import WorldState


@dataclass(frozen=True)
class CatalogueView:
    """Estimated catalogue quantities at the current step (arrays are read-only views)."""

    step: int
    dt_s: float
    horizon_steps: int
    trace_pos_km2: np.ndarray  # [N] tr(P_1:3) of the estimates
    est_visibility: np.ndarray  # [N, M] Eq. 5.3 value from the estimates (> 0 visible)
    custody: np.ndarray  # [N] bool
    windows_remaining: np.ndarray  # [N, T+1] Algorithm 1 table (from estimates)
    time_to_window_s: np.ndarray  # [N, T+1] Algorithm 2 table (from estimates; inf: none)

    @classmethod
    def from_world(cls, world: WorldState) -> CatalogueView:
        arrays = {
            "trace_pos_km2": world.trace_pos_km2,
            "est_visibility": world.est_visibility,
            "custody": world.custody,
            "windows_remaining": world.windows_remaining,
            "time_to_window_s": world.time_to_window_s,
        }
        views = {}
        for name, array in arrays.items():  # read-only views; the world's arrays stay as they are
            views[name] = array.view()
            views[name].flags.writeable = False
        return cls(world.step, world.config.dt_s, world.config.horizon_steps, **views)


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

    def act_joint(self, observations: Any, masks: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        """``[M]`` actions for all sensors; ``masks`` is ``[M, N + 1]`` bool."""
        return np.array(
            [self.act(observations, masks[m], {**info, "sensor": m}) for m in range(len(masks))],
            dtype=np.int64,
        )


def argmax_random_tie(values: np.ndarray, rng: np.random.Generator) -> int:
    """Index of the largest value, ties broken uniformly at random."""
    best = np.flatnonzero(values == values.max())
    return int(best[0] if best.size == 1 else rng.choice(best))
