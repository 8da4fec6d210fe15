"""Observation features (the dissertation's Tables 3.2 and 5.1, its lists of observation
features) as named pure functions of the world state.

Two kinds:

* **catalogue** features describe each target and are shared by every sensor: an ``[N]`` or
  ``[N, k]`` array, flattened target-major;
* **sensor** features have one column per sensor, ``[N, M]`` (or ``[N + 1, M]`` for the action
  mask); a sensor agent sees its own column and, with ``share_other_sensors``, the columns of
  the other sensors after it (in sensor order, its own excluded).

Rates are discrete time derivatives, ``(x(t) - x(t - dt)) / dt`` per second (0 at reset).
The value of every feature is multiplied by its scale factor, then optionally ``symlog``
transformed (``sign(x) log(1 + |x|)``; not the 0/1 indicators ``custody``,
``visibility_discrete`` and ``action_mask``), then clipped to ``[-clip, clip]`` and cast to
float32, so an observation is always finite even when a covariance diverges to 1e40 km^2.

Example:
    >>> import numpy as np
    >>> from ssa_marl.envs.masks import allowed_actions
    >>> from ssa_marl.scenario import load_scenario
    >>> from ssa_marl.sim.world import initial_world
    >>> scenario = load_scenario("action_masking_study", {"targets.count": 4})
    >>> builder = ObservationBuilder(scenario.observation, 4, 3)
    >>> builder.layout()  # 6 covariance diagonals per target, then the sensor's visibility
    [('covariance_diagonals', 0, 24), ('visibility_discrete', 24, 28)]
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ssa_marl.scenario import Observation
from ssa_marl.sim.forecast import pass_structure
from ssa_marl.sim.slew import slew_times_s
from ssa_marl.sim.state import WorldState

FeatureFn = Callable[[WorldState, np.ndarray], np.ndarray]
"""``(state, mask [N + 1, M] or [E, N + 1, M]) -> values`` of one feature (unscaled)."""


@dataclass(frozen=True)
class Feature:
    """One observation feature of the registry :data:`FEATURES`: its name (as the scenario's
    ``observation.features`` spell it), whether it has one column per sensor, its units, where
    the dissertation defines it, the function that computes it, and whether it is a 0/1
    indicator (never ``symlog`` transformed)."""

    name: str
    per_sensor: bool  # [K, M] sensor columns (True) or [N, k] catalogue values (False)
    units: str
    source: str  # where it is defined in the dissertation
    compute: FeatureFn  # (state, mask [(N+1), M]) -> array
    binary: bool = False  # 0/1 indicator: never transformed


def _custody_proximity(trace_km2: np.ndarray, rho: float) -> np.ndarray:
    return np.clip(rho - trace_km2, 0.0, rho)  # Eq. 5.13


def _prev_trace_pos(state: WorldState) -> np.ndarray:
    return state.prev_covariance_diag[:, :3].sum(axis=1)


def _rho(state: WorldState) -> float:
    rho = state.config.custody_threshold_km2
    assert rho is not None  # the scenario schema refuses custody features without it
    return float(rho)


def _pass(state: WorldState) -> tuple[np.ndarray, np.ndarray]:
    cfg = state.config
    k = min(state.step, cfg.horizon_steps)
    return pass_structure(
        state.windows_remaining, state.time_to_window_s, k, cfg.horizon_steps, cfg.dt_s
    )


def _time_to_next_window(state: WorldState, _mask: np.ndarray) -> np.ndarray:
    # "No window left" is inf in the world; here a finite time beyond the horizon.
    never = (state.config.horizon_steps + 1) * state.config.dt_s
    return np.minimum(state.windows_now()[1], never)


FEATURES: dict[str, Feature] = {
    f.name: f
    for f in (
        Feature(
            "covariance_diagonals",
            False,
            "km^2, km^2/s^2",
            "Table 3.2",
            lambda s, _m: np.diagonal(s.bank.P, axis1=1, axis2=2),
        ),
        Feature(
            "windows_remaining",
            False,
            "steps",
            "Eq. 5.4, Algorithm 1",
            lambda s, _m: s.windows_now()[0].astype(float),
        ),
        Feature("time_to_next_window", False, "s", "Eq. 5.10, Algorithm 2", _time_to_next_window),
        Feature(
            "custody_proximity",
            False,
            "km^2",
            "Eq. 5.13",
            lambda s, _m: _custody_proximity(s.trace_pos_km2, _rho(s)),
        ),
        Feature(
            "custody_proximity_rate",
            False,
            "km^2/s",
            "Sec. 5.3.2.4",
            lambda s, _m: (
                (
                    _custody_proximity(s.trace_pos_km2, _rho(s))
                    - _custody_proximity(_prev_trace_pos(s), _rho(s))
                )
                / s.config.dt_s
            ),
        ),
        Feature("staleness", False, "s", "Eq. 5.14", lambda s, _m: s.time_s - s.last_measurement_s),
        Feature("covariance_trace", False, "km^2", "Table 5.1", lambda s, _m: s.trace_pos_km2),
        Feature(
            "covariance_trace_rate",
            False,
            "km^2/s",
            "Table 5.1",
            lambda s, _m: (s.trace_pos_km2 - _prev_trace_pos(s)) / s.config.dt_s,
        ),
        Feature("custody", False, "1", "Eq. 5.1", lambda s, _m: s.custody.astype(float), True),
        Feature(
            "pass_steps_remaining",
            False,
            "steps",
            "new (forecast_greedy's r_n)",
            lambda s, _m: _pass(s)[0].astype(float),
        ),
        Feature(
            "gap_after_pass", False, "s", "new (forecast_greedy's gap_n)", lambda s, _m: _pass(s)[1]
        ),
        Feature(
            "visibility_discrete",
            True,
            "1",
            "Eq. 3.1",
            lambda s, _m: (s.est_visibility > 0).astype(float),
            True,
        ),
        Feature("visibility", True, "rad", "Eq. 5.2-5.3", lambda s, _m: s.est_visibility),
        Feature(
            "visibility_rate",
            True,
            "rad/s",
            "Sec. 5.3.2.2",
            lambda s, _m: (s.est_visibility - s.prev_est_visibility) / s.config.dt_s,
        ),
        Feature("action_mask", True, "1", "Eq. 5.15", lambda _s, m: m.astype(float), True),
        Feature(
            "slew_time",
            True,
            "s",
            "new (a site's slew_rate_deg_s and settle_s)",
            lambda s, m: slew_times_s(s, m.shape[0]),
        ),
    )
}
"""The feature registry; its names and order are those of the scenario schema (tested)."""


@dataclass(frozen=True)
class ObservationLayout:
    """Where each target's values sit in a flat observation vector, for networks that score
    targets with shared weights (:meth:`ObservationBuilder.agent_layout` /
    :meth:`ObservationBuilder.state_layout`).

    ``C`` views ("columns"): 1 for an agent's observation (its own decision), ``M`` for the
    global state (one per sensor). For view ``c``, target ``n`` is described by the ``F``
    values ``x[target_index[c, n]]`` (its catalogue features, then its entries in the sensor
    columns the view sees); ``x[context_index[c]]`` are the ``E`` values of the view that belong
    to no target (the null action's mask entry, the one-hot sensor id). Names say which is which:
    ``covariance_diagonals[3]`` is diag(P)[3], ``visibility@1`` the next sensor's column.
    """

    size: int  # length of the flat vector
    num_targets: int  # N
    target_index: np.ndarray  # [C, N, F] int positions in the vector
    context_index: np.ndarray  # [C, E] int positions in the vector
    feature_names: tuple[str, ...]  # F
    context_names: tuple[str, ...]  # E

    def targets(self, x: np.ndarray) -> np.ndarray:
        """Every target's values, gathered from flat vectors ``x [..., size]``.

        Returns:
            ``[..., C, N, F]``: view ``c``'s ``F`` values of target ``n``.
        """
        return x[..., self.target_index]

    def context(self, x: np.ndarray) -> np.ndarray:
        """The values that belong to no target, gathered from flat vectors ``x [..., size]``.

        Returns:
            ``[..., C, E]``: view ``c``'s ``E`` context values.
        """
        return x[..., self.context_index]


class ObservationBuilder:
    """Turns a world state and its mask into per-agent observations and the global state.

    An agent's observation is every catalogue feature (target-major), then its own sensor
    column (with ``share_other_sensors``, then the other sensors' columns in sensor order);
    the global state is every catalogue feature, then every sensor's column in sensor order.
    Values are scaled, optionally ``symlog`` transformed, clipped and cast to float32.

    Args:
        config: the scenario's ``observation`` section (features, scale, transform, clip).
        num_targets: ``N``.
        num_sensors: ``M``.

    Attributes:
        agent_size: ``D``, the length of one agent's observation vector.
        state_size: ``S``, the length of the global state.
        catalogue_size: the length of the catalogue features' part (shared by all).
        column_size: the length of one sensor's column.

    Example:
        >>> import numpy as np
        >>> from ssa_marl.envs.masks import allowed_actions
        >>> from ssa_marl.scenario import load_scenario
        >>> from ssa_marl.sim.world import initial_world
        >>> scenario = load_scenario("action_masking_study", {"targets.count": 4})
        >>> builder = ObservationBuilder(scenario.observation, 4, 3)
        >>> builder.agent_size, builder.state_size  # 4 * 6 diagonals + 4 (+ 2 * 4) visibility
        (28, 36)
        >>> state = initial_world(scenario, np.random.default_rng(0))
        >>> mask = allowed_actions(state, scenario.masks)
        >>> observations, global_state = builder.build(state, mask)
        >>> observations.shape, global_state.shape, observations.dtype
        ((3, 28), (36,), dtype('float32'))
    """

    def __init__(self, config: Observation, num_targets: int, num_sensors: int) -> None:
        self.config = config
        self.num_sensors = num_sensors
        self._num_targets = num_targets
        factors = config.scale_factors()
        self.catalogue = [
            (FEATURES[n], factors[n]) for n in config.features if not FEATURES[n].per_sensor
        ]
        self.sensor = [(FEATURES[n], factors[n]) for n in config.features if FEATURES[n].per_sensor]
        special = {"covariance_diagonals": 6 * num_targets, "action_mask": num_targets + 1}
        self._widths = {n: special.get(n, num_targets) for n in config.features}
        self.catalogue_size = sum(self._widths[f.name] for f, _ in self.catalogue)
        self.column_size = sum(self._widths[f.name] for f, _ in self.sensor)
        columns = num_sensors if config.share_other_sensors else 1
        self.agent_size = self.catalogue_size + columns * self.column_size
        self.state_size = self.catalogue_size + num_sensors * self.column_size
        binary = [np.full(self._widths[f.name], f.binary) for f, _ in self.catalogue]
        column = [np.full(self._widths[f.name], f.binary) for f, _ in self.sensor]
        self._binary = np.concatenate([*binary, *column * num_sensors, np.zeros(0, bool)])
        # Column order seen by agent m: its own, then the others in sensor order.
        self._column_order = np.array(
            [[m, *[k for k in range(num_sensors) if k != m]] for m in range(num_sensors)]
        )

    def _finish(self, x: np.ndarray) -> np.ndarray:
        if self.config.transform == "symlog":
            x = np.where(self._binary, x, np.copysign(np.log1p(np.abs(x)), x))
        return np.clip(x, -self.config.clip, self.config.clip).astype(np.float32)

    def build(self, state: WorldState, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The observations of a single world.

        Args:
            state: the world now.
            mask: ``[N + 1, M]`` its action mask (:func:`~ssa_marl.envs.masks.allowed_actions`).

        Returns:
            ``(observations [M, agent_size], global_state [state_size])``, float32.
        """
        obs, global_state = self.build_batch(state, mask[None])
        return obs[0], global_state[0]

    def build_batch(self, state: WorldState, masks: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The observations of ``E`` stacked worlds, every feature computed once over the
        ``E * N`` targets.

        Args:
            state: the stacked state (a :class:`~ssa_marl.sim.batch.WorldBatch`'s).
            masks: ``[E, N + 1, M]`` their action masks.

        Returns:
            ``(observations [E, M, agent_size], global_states [E, state_size])``, float32.
        """
        episodes, m = masks.shape[0], self.num_sensors
        parts = [f.compute(state, masks).reshape(episodes, -1) * s for f, s in self.catalogue]
        catalogue = np.concatenate(parts, axis=1) if parts else np.zeros((episodes, 0))
        columns = [f.compute(state, masks).reshape(episodes, -1, m) * s for f, s in self.sensor]
        sensor = np.concatenate(columns, axis=1) if columns else np.zeros((episodes, 0, m))
        flat = sensor.transpose(0, 2, 1).reshape(episodes, -1)
        global_state = self._finish(np.concatenate([catalogue, flat], axis=1))
        cat = global_state[:, : self.catalogue_size]
        per_sensor = global_state[:, self.catalogue_size :].reshape(episodes, m, self.column_size)
        if self.config.share_other_sensors:
            own = per_sensor[:, self._column_order].reshape(episodes, m, -1)
        else:
            own = per_sensor
        observations = np.empty((episodes, m, cat.shape[1] + own.shape[2]), dtype=np.float32)
        observations[:, :, : cat.shape[1]] = cat[:, None, :]
        observations[:, :, cat.shape[1] :] = own
        return observations, global_state

    def layout(self) -> list[tuple[str, int, int]]:
        """Where each feature sits in one agent's observation (its own column only).

        Returns:
            ``[(feature, start, stop)]``: the slice of each selected feature, catalogue
            features first.
        """
        out, start = [], 0
        for f, _ in self.catalogue + self.sensor:
            out.append((f.name, start, start + self._widths[f.name]))
            start += self._widths[f.name]
        return out

    def _catalogue_layout(self) -> tuple[list[np.ndarray], list[str]]:
        """Per-target positions ``[N, k]`` and names of the catalogue features."""
        n = self._num_targets
        parts, names, start = [], [], 0
        for f, _ in self.catalogue:
            width = self._widths[f.name] // n
            parts.append(start + np.arange(n * width).reshape(n, width))
            names += [f"{f.name}[{i}]" for i in range(width)] if width > 1 else [f.name]
            start += self._widths[f.name]
        return parts, names

    def _column_layout(self, start: int, suffix: str):
        """Per-target positions ``[N, k]``, names and context positions of one sensor column
        starting at ``start``."""
        n = self._num_targets
        parts, names, context, context_names = [], [], [], []
        for f, _ in self.sensor:
            if f.name == "action_mask":
                context.append(start)
                context_names.append(f"action_mask[null]{suffix}")
                parts.append((start + 1 + np.arange(n))[:, None])
            else:
                parts.append((start + np.arange(n))[:, None])
            names.append(f.name + suffix)
            start += self._widths[f.name]
        return parts, names, context, context_names

    def _layout(
        self, columns: list[list[int]], size: int, extra: Sequence[tuple[int, str]] = ()
    ) -> ObservationLayout:
        cat_parts, cat_names = self._catalogue_layout()
        target_index, context_index = [], []
        for starts in columns:  # one view: the column starts it sees, own first
            parts, names = list(cat_parts), list(cat_names)
            ctx: list[int] = []
            ctx_names: list[str] = []
            for k, start in enumerate(starts):
                p, nm, c, cn = self._column_layout(start, "" if k == 0 else f"@{k}")
                parts, names, ctx, ctx_names = parts + p, names + nm, ctx + c, ctx_names + cn
            target_index.append(np.concatenate(parts, axis=1))
            context_index.append(ctx + [pos for pos, _ in extra])
            ctx_names += [name for _, name in extra]
        return ObservationLayout(
            size=size,
            num_targets=self._num_targets,
            target_index=np.stack(target_index).astype(np.int64),
            context_index=np.array(context_index, dtype=np.int64).reshape(len(columns), -1),
            feature_names=tuple(names),
            context_names=tuple(ctx_names),
        )

    def agent_layout(self, agent_id: bool = False) -> ObservationLayout:
        """The layout of one agent's observation vector (``C = 1`` view).

        Args:
            agent_id: of the vector followed by the one-hot sensor id (``M`` more context
                values), as the training vector envs give it.

        Returns:
            The :class:`ObservationLayout`.
        """
        seen = self.num_sensors if self.config.share_other_sensors else 1
        starts = [self.catalogue_size + k * self.column_size for k in range(seen)]
        size = self.agent_size
        extra = [(size + m, f"agent_id[{m}]") for m in range(self.num_sensors)] if agent_id else []
        return self._layout([starts], size + len(extra), extra)

    def state_layout(self) -> ObservationLayout:
        """The layout of the global state: ``C = M`` views, view ``m`` the catalogue features
        and sensor ``m``'s column.

        Returns:
            The :class:`ObservationLayout`.
        """
        columns = [[self.catalogue_size + m * self.column_size] for m in range(self.num_sensors)]
        return self._layout(columns, self.state_size)
