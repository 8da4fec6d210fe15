"""The estimated catalogue as a decision maker may see it: never the truth.

:class:`CatalogueView` is what the heuristics read and what the environments put in every info
as ``info["view"]``: read-only views of the world's *estimated* quantities at the current step.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np

from ssa_marl.sim.slew import slew_times_s
from ssa_marl.sim.state import WorldState
from ssa_marl.sim.world import estimated_world


@dataclass(frozen=True, eq=False)
class CatalogueView:
    """Estimated catalogue quantities at the current step (arrays are read-only views of the
    world's): what a decision maker may know. Built with :meth:`from_world`; two views are
    equal when every field is (arrays exactly); views are not hashable.

    Shapes: ``N`` targets, ``M`` sensors, ``T`` = ``horizon_steps``.
    """

    step: int
    dt_s: float
    horizon_steps: int
    trace_pos_km2: np.ndarray  # [N] tr(P_1:3) of the estimates
    est_visibility: np.ndarray  # [N, M] Eq. 5.3 value from the estimates (> 0 visible)
    custody: np.ndarray  # [N] bool
    windows_remaining: np.ndarray  # [N, T+1] Algorithm 1: visible steps left (from estimates)
    time_to_window_s: np.ndarray  # [N, T+1] Algorithm 2: s to the next window (inf: none)
    slew_time_s: np.ndarray | None = None  # [N, M] s to slew onto each target and settle
    model: WorldState | None = field(default=None, compare=False)  # the estimated world

    # ``model``: :func:`~ssa_marl.sim.world.estimated_world`, the world with the truth replaced
    # by the estimates: what a planner may simulate ahead (``rollout``).

    @classmethod
    def from_world(cls, world: WorldState) -> CatalogueView:
        """The view of a world's estimated catalogue now.

        Args:
            world: the :class:`~ssa_marl.sim.state.WorldState` (a single world).

        Returns:
            A :class:`CatalogueView` whose arrays are read-only views of the world's (no
            copies; the world's own arrays stay writeable).

        Example:
            >>> import numpy as np
            >>> from ssa_marl.scenario import load_scenario
            >>> from ssa_marl.sim.world import initial_world
            >>> scenario = load_scenario("environment_encoding_study", {"targets.count": 4})
            >>> view = CatalogueView.from_world(initial_world(scenario, np.random.default_rng(0)))
            >>> view.step, view.trace_pos_km2.shape, view.windows_remaining.shape
            (0, (4,), (4, 201))
            >>> view.custody.flags.writeable
            False
        """
        arrays = {
            "trace_pos_km2": world.trace_pos_km2,
            "est_visibility": world.est_visibility,
            "custody": world.custody,
            "windows_remaining": world.windows_remaining,
            "time_to_window_s": world.time_to_window_s,
            "slew_time_s": slew_times_s(world),
        }
        views = {}
        for name, array in arrays.items():  # read-only views; the world's arrays stay as they are
            views[name] = array.view()
            views[name].flags.writeable = False
        return cls(world.step, world.config.dt_s, world.config.horizon_steps, **views,
                   model=estimated_world(world))  # fmt: skip

    def __eq__(self, other: object) -> bool:
        """Field by field, arrays exactly (so infos holding views can be compared, as the
        PettingZoo and Gymnasium seed checks do)."""
        if not isinstance(other, CatalogueView):
            return NotImplemented
        return all(
            np.array_equal(getattr(self, f.name), getattr(other, f.name))
            for f in fields(self)
            if f.compare
        )

    # Mutable-looking arrays: not hashable. (typeshed declares object.__hash__ a method, but
    # None is how Python marks a class unhashable.)
    __hash__ = None  # type: ignore[assignment]
