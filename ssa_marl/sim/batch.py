"""Batched worlds: ``E`` synchronous episodes of one scenario stepped by one vectorised transition.

A :class:`WorldBatch` stacks the ``E`` worlds' catalogues into one
:class:`~ssa_marl.sim.state.WorldState` over ``E * N`` targets (episode ``e`` owns targets
``e * N .. (e + 1) * N - 1``; every per-target array keeps its single-world meaning and gains
the episodes along its first axis: truth ``[E * N, 6]``, covariances ``[E * N, 6, 6]``,
visibility ``[E * N, M]``, forecast tables ``[E * N, T + 1]``, ...; the counters
``failed_observations`` and ``duplicate_taskings`` are ``[E]``). All episodes of a batch are at
the same step, so one Earth rotation, one forecast step and one propagation serve them all:
:func:`transition_batch` costs one pass of numpy calls over ``E * N`` targets.

Each episode keeps its own random stream, drawn in the order of the single world, so episode
``e`` of a batch built from ``rngs[e]`` is bit for bit the single world built from
``rngs[e]`` (:meth:`WorldBatch.episode`; tested for every measurement model, propagator and
Earth model). Episodes that end at other steps (early termination) leave their batch
(:meth:`WorldBatch.take`) and restart in another one (:func:`stack`): see
:mod:`ssa_marl.envs.vector`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ssa_marl.estimation.ukf import UKFBank
from ssa_marl.scenario import Scenario
from ssa_marl.sim.actions import validate_assignment
from ssa_marl.sim.forecast import freeze
from ssa_marl.sim.state import StepEvents, WorldState
from ssa_marl.sim.world import initial_worlds, step_world

TARGET_FIELDS = (
    "truth",
    "est_visibility",
    "true_visibility",
    "prev_est_visibility",
    "prev_covariance_diag",
    "custody",
    "last_measurement_s",
    "windows_remaining",
    "time_to_window_s",
    "measurements",
)
"""WorldState arrays with the targets on their first axis."""
EPISODE_FIELDS = ("failed_observations", "duplicate_taskings", "pointing", "on_target")
"""WorldState fields with one entry per episode in a batch (a single world's have no episode
axis: its counters are ints, its sensors' pointing ``[M, 3]``)."""


@dataclass(frozen=True)
class WorldBatch:
    """``E`` synchronous episodes of one scenario, all at the same step, stacked in one
    :class:`~ssa_marl.sim.state.WorldState` over ``E * N`` targets so that one vectorised
    :func:`transition_batch` steps them all.

    Episode ``e`` owns targets ``e * N .. (e + 1) * N - 1`` of the stacked state; every
    per-target array keeps its single-world meaning with the episodes along its first axis
    (truth ``[E * N, 6]``, covariances ``[E * N, 6, 6]``, visibility ``[E * N, M]``, ...), and
    the counters ``failed_observations`` and ``duplicate_taskings`` are ``[E]``. Build one with
    :func:`initial_batch` or :func:`stack`; :meth:`episode` gives one episode back as a single
    world, bit for bit the world built from the same random stream.

    Attributes:
        state: the stacked state.
        episodes: ``E``.
    """

    state: WorldState  # stacked: per-target arrays [E * N, ...], counters [E]
    episodes: int  # E

    @property
    def num_targets(self) -> int:
        """Targets per episode (N)."""
        return self.state.num_targets // self.episodes

    @property
    def step(self) -> int:
        """The step every episode of the batch is at (``0..horizon_steps``)."""
        return self.state.step

    @property
    def done(self) -> bool:
        """Whether the episodes have reached the horizon (they all end there together)."""
        return self.state.done

    def targets(self, episodes: Sequence[int] | np.ndarray) -> np.ndarray:
        """The stacked catalogue's rows of some episodes' targets.

        Args:
            episodes: episode indices in ``0..E-1``.

        Returns:
            ``[len(episodes) * N]`` int indices: the targets of each episode in turn.
        """
        n = self.num_targets
        return (np.asarray(episodes)[:, None] * n + np.arange(n)).ravel()

    def take(self, episodes: Sequence[int] | np.ndarray) -> WorldBatch:
        """A new batch of some of the episodes (copies; this batch is unchanged).

        Args:
            episodes: episode indices in ``0..E-1``, in the order the new batch keeps them.

        Returns:
            The :class:`WorldBatch` of those episodes.
        """
        episodes = np.asarray(episodes, dtype=np.int64)
        idx = self.targets(episodes)
        s = self.state
        cfg = s.config
        if cfg.truth_ephemeris is not None:
            cfg = dataclasses.replace(cfg, truth_ephemeris=cfg.truth_ephemeris[idx])
        fields = {name: getattr(s, name)[idx] for name in TARGET_FIELDS}
        fields.update({name: getattr(s, name)[episodes] for name in EPISODE_FIELDS})
        state = dataclasses.replace(s, config=cfg, bank=s.bank.take(idx), **fields)
        return WorldBatch(state, len(episodes))

    def episode(self, e: int) -> WorldState:
        """One episode as a single world (copies; counters as ints).

        Args:
            e: the episode's index in ``0..E-1``.

        Returns:
            The :class:`~ssa_marl.sim.state.WorldState` of episode ``e``: equal to the single
            world built (and stepped) with the same random stream.
        """
        single = self.take([e]).state
        fields = {name: np.asarray(getattr(single, name))[0] for name in EPISODE_FIELDS}
        fields["failed_observations"] = int(fields["failed_observations"])
        fields["duplicate_taskings"] = int(fields["duplicate_taskings"])
        return dataclasses.replace(single, **fields)


def stack(worlds: Sequence[WorldState | WorldBatch]) -> WorldBatch:
    """One batch of single worlds and batches of one scenario at the same step.

    Args:
        worlds: single worlds and batches; their episodes follow each other in this order.

    Returns:
        The :class:`WorldBatch` of all their episodes.

    Raises:
        ValueError: the worlds are at different steps.

    Example:
        >>> import numpy as np
        >>> from ssa_marl.scenario import load_scenario
        >>> scenario = load_scenario("environment_encoding_study", {"targets.count": 4})
        >>> batch = initial_batch(scenario, [np.random.default_rng(s) for s in (0, 1, 2)])
        >>> merged = stack([batch.take([2, 0]), batch.episode(1)])
        >>> merged.episodes, merged.num_targets, merged.state.truth.shape
        (3, 4, (12, 6))
        >>> bool((merged.state.truth[8:] == batch.state.truth[4:8]).all())  # episode 1 last
        True
    """
    states = [w.state if isinstance(w, WorldBatch) else w for w in worlds]
    counts = [w.episodes if isinstance(w, WorldBatch) else 1 for w in worlds]
    first = states[0]
    if any(s.step != first.step for s in states):
        raise ValueError(f"worlds at different steps: {sorted({s.step for s in states})}")
    cfg = first.config
    if cfg.truth_ephemeris is not None:
        table = np.concatenate([s.config.truth_ephemeris for s in states])
        cfg = dataclasses.replace(cfg, truth_ephemeris=table)
    fields: dict[str, Any] = {
        name: np.concatenate([getattr(s, name) for s in states]) for name in TARGET_FIELDS
    }
    fields["windows_remaining"], fields["time_to_window_s"] = freeze(
        fields["windows_remaining"], fields["time_to_window_s"]
    )
    fields.update(  # a single world's fields gain the episode axis
        {name: np.concatenate([np.asarray(getattr(s, name))[None] if isinstance(w, WorldState)
                               else getattr(s, name) for s, w in zip(states, worlds, strict=True)])
         for name in EPISODE_FIELDS}
    )  # fmt: skip
    state = dataclasses.replace(
        first, config=cfg, bank=UKFBank.stack([s.bank for s in states]), **fields
    )
    return WorldBatch(state, sum(counts))


def initial_batch(scenario: Scenario, rngs: Sequence[np.random.Generator]) -> WorldBatch:
    """A batch of ``E = len(rngs)`` new episodes at step 0 (the filters, visibility and
    forecasts of all of them built at once).

    Args:
        scenario: the validated :class:`~ssa_marl.scenario.Scenario`.
        rngs: one random stream per episode; episode ``e`` is sampled with ``rngs[e]``
            exactly as :func:`~ssa_marl.sim.world.initial_world` samples it.

    Returns:
        The :class:`WorldBatch`.

    Example:
        >>> import numpy as np
        >>> from ssa_marl.scenario import load_scenario
        >>> scenario = load_scenario("environment_encoding_study", {"targets.count": 4})
        >>> batch = initial_batch(scenario, [np.random.default_rng(s) for s in (0, 1)])
        >>> batch.episodes, batch.num_targets, batch.step, batch.state.covariances.shape
        (2, 4, 0, (8, 6, 6))
    """
    return WorldBatch(initial_worlds(scenario, rngs), len(rngs))


def transition_batch(
    batch: WorldBatch, assignments: np.ndarray, rngs: Sequence[np.random.Generator]
) -> tuple[WorldBatch, StepEvents]:
    """Advance every episode of a batch by one step, as
    :func:`~ssa_marl.sim.world.transition` advances a single world.

    Args:
        batch: the batch now; it is not modified.
        assignments: ``[E, M]`` one action per episode and sensor: 0 the null action,
            ``n + 1`` the episode's target ``n``.
        rngs: the episodes' random streams, one per episode.

    Returns:
        ``(new_batch, events)``: the batch one step later and the
        :class:`~ssa_marl.sim.state.StepEvents`, with arrays by sensor ``[E, M]``, by target
        ``[E * N, ...]`` (stacked) and ``degenerate_propagations`` ``[E]``.

    Raises:
        ValueError: not one generator per episode, or the episodes are over.
        ActionError: ``assignments`` is not one integer in ``0..N`` per episode and sensor.

    Example:
        >>> import numpy as np
        >>> from ssa_marl.scenario import load_scenario
        >>> scenario = load_scenario("environment_encoding_study", {"targets.count": 4})
        >>> rngs = [np.random.default_rng(s) for s in (0, 1)]
        >>> batch = initial_batch(scenario, rngs)
        >>> batch, events = transition_batch(batch, np.array([[1], [0]]), rngs)
        >>> batch.step, events.assignment.tolist(), batch.state.measurements.tolist()
        (1, [[1], [0]], [1, 0, 0, 0, 0, 0, 0, 0])
    """
    cfg = batch.state.config
    if len(rngs) != batch.episodes:
        raise ValueError(f"one random generator per episode: {batch.episodes}, got {len(rngs)}")
    a = validate_assignment(assignments, cfg.num_sensors, batch.num_targets, batch.episodes)
    state, events = step_world(batch.state, a, rngs)
    return WorldBatch(state, batch.episodes), events
