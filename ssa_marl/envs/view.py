"""The estimated catalogue as a decision maker may see it: never the truth.

:class:`CatalogueView` is what the heuristics read and what the environments put in every info
as ``info["view"]``: read-only views of the world's *estimated* quantities at the current step.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from ssa_marl.sim.world import WorldState


@dataclass(frozen=True, eq=False)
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

    def __eq__(self, other: object) -> bool:
        """Field by field, arrays exactly (so infos holding views can be compared, as the
        PettingZoo and Gymnasium seed checks do)."""
        if not isinstance(other, CatalogueView):
            return NotImplemented
        return all(
            np.array_equal(getattr(self, f.name), getattr(other, f.name)) for f in fields(self)
        )

    __hash__ = None  # mutable-looking arrays: not hashable
