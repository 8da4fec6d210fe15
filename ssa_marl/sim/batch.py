"""Batched worlds: ``E`` synchronous episodes of one scenario stepped by one vectorised transition.

A :class:`WorldBatch` stacks the ``E`` worlds' catalogues into one
:class:`~ssa_marl.sim.world.WorldState` over ``E * N`` targets (episode ``e`` owns targets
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

import numpy as np

from ssa_marl.estimation.ukf import UKFBank
from ssa_marl.scenario import Scenario
from ssa_marl.sim.world import (
    StepEvents,
    WorldState,
    initial_worlds,
    step_world,
    validate_assignment,
)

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
EPISODE_FIELDS = ("failed_observations", "duplicate_taskings")


@dataclass(frozen=True)
class WorldBatch:
    """``episodes`` synchronous worlds of ``num_targets`` targets each (module docstring)."""

    state: WorldState  # stacked: per-target arrays [E * N, ...], counters [E]
    episodes: int  # E

    @property
    def num_targets(self) -> int:
        """Targets per episode (N)."""
        return self.state.num_targets // self.episodes

    @property
    def step(self) -> int:
        return self.state.step

    @property
    def done(self) -> bool:
        return self.state.done

    def targets(self, episodes: Sequence[int] | np.ndarray) -> np.ndarray:
        """Indices into the stacked catalogue of the targets of ``episodes``, in order."""
        n = self.num_targets
        return (np.asarray(episodes)[:, None] * n + np.arange(n)).ravel()

    def take(self, episodes: Sequence[int] | np.ndarray) -> WorldBatch:
        """The batch of the given episodes (in that order)."""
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
        """Episode ``e`` as a single world (copies): equal to the world it was built from."""
        single = self.take([e]).state
        return dataclasses.replace(
            single,
            failed_observations=int(single.failed_observations[0]),
            duplicate_taskings=int(single.duplicate_taskings[0]),
        )


def stack(worlds: Sequence[WorldState | WorldBatch]) -> WorldBatch:
    """One batch of single worlds and batches at the same step (in order)."""
    states = [w.state if isinstance(w, WorldBatch) else w for w in worlds]
    counts = [w.episodes if isinstance(w, WorldBatch) else 1 for w in worlds]
    first = states[0]
    if any(s.step != first.step for s in states):
        raise ValueError(f"worlds at different steps: {sorted({s.step for s in states})}")
    cfg = first.config
    if cfg.truth_ephemeris is not None:
        table = np.concatenate([s.config.truth_ephemeris for s in states])
        cfg = dataclasses.replace(cfg, truth_ephemeris=table)
    fields = {name: np.concatenate([getattr(s, name) for s in states]) for name in TARGET_FIELDS}
    fields.update(
        {name: np.concatenate([np.atleast_1d(getattr(s, name)) for s in states])
         for name in EPISODE_FIELDS}
    )  # fmt: skip
    state = dataclasses.replace(
        first, config=cfg, bank=UKFBank.stack([s.bank for s in states]), **fields
    )
    return WorldBatch(state, sum(counts))


def initial_batch(scenario: Scenario, rngs: Sequence[np.random.Generator]) -> WorldBatch:
    """A batch of ``len(rngs)`` new episodes, episode ``e`` sampled with ``rngs[e]`` (the
    filters, visibility and forecasts of all built at once)."""
    return WorldBatch(initial_worlds(scenario, rngs), len(rngs))


def transition_batch(
    batch: WorldBatch, assignments: np.ndarray, rngs: Sequence[np.random.Generator]
) -> tuple[WorldBatch, StepEvents]:
    """Advance every episode one step: ``assignments [E, M]`` (0 = null, n + 1 = the episode's
    target n), ``rngs`` the episodes' streams. Events by sensor are ``[E, M]``, by target
    ``[E * N]`` (stacked), ``degenerate_propagations`` ``[E]``."""
    cfg = batch.state.config
    if len(rngs) != batch.episodes:
        raise ValueError(f"one random generator per episode: {batch.episodes}, got {len(rngs)}")
    a = validate_assignment(assignments, cfg.num_sensors, batch.num_targets, batch.episodes)
    state, events = step_world(batch.state, a, rngs)
    return WorldBatch(state, batch.episodes), events
