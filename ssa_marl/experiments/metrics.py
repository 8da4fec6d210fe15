"""Episode metrics (dissertation Sec. 3.9, 5.9) from the environment's events.

An :class:`EpisodeRecorder` accumulates, step by step, the quantities the metrics need — the
mask each sensor acted under, the executed actions and the step's events — and the per-step
time series; :meth:`EpisodeRecorder.metrics` returns the per-episode values whose names are the
contract of ``episodes.jsonl`` and ``summary.csv`` (see ``docs/metrics.md`` for the equations).
Undefined values (no attempts, threshold never reached, custody not tracked) are ``None``.
"""

from __future__ import annotations

import numpy as np

from ssa_marl.sim.world import StepEvents, WorldState, median

METRICS = (
    "mean_trace_pos_final_km2",
    "median_trace_pos_final_km2",
    "mean_trace_pos_avg_km2",
    "median_trace_pos_avg_km2",
    "null_action_fraction",
    "invalid_action_fraction",
    "nontrivial_opportunities",
    "nontrivial_opportunity_fraction",
    "wasted_opportunity_fraction",
    "failed_observation_fraction",
    "custody_fraction_final",
    "t_custody_0_9",
    "t_custody_0_7",
    "return",
    "duplicate_tasking_fraction",
    "unique_targets_measured",
    "measurements",
    "sqrt_fallbacks",
    "psd_repairs",
    "reinitialisations",
    "rejected_updates",
    "steps",
)
"""Per-episode metric names, in report order."""


def custody_threshold_time(custody: np.ndarray, level: float) -> int | None:
    """Eq. 5.33, the step at which ``C(t)`` reaches ``x``: the first ``t`` with ``C(t) <= x``;
    ``None`` if never. This equals ``argmin_t |C(t) - x|`` whenever ``C`` takes the value ``x``;
    for a catalogue too small for that (N = 2: C in {1, 0.5, 0}) the argmin would return t = 0
    for x = 0.9, while the dissertation's Tables C.5 and 6.6 give t_0.9 = t_0.7 for N = 2, i.e.
    the first step at or below the threshold."""
    below = np.flatnonzero(np.asarray(custody, dtype=float) <= level + 1e-12)
    return int(below[0]) if below.size else None


def _ratio(num: float, den: float) -> float | None:
    return float(num) / float(den) if den else None


class EpisodeRecorder:
    """Accumulates one episode; call :meth:`start` after reset and :meth:`record` after a step."""

    def __init__(self, custody_tracked: bool) -> None:
        self.custody_tracked = custody_tracked
        self.mean_trace: list[float] = []
        self.median_trace: list[float] = []
        self.custody: list[float] = []
        self.rewards: list[float] = []
        self.actions = self.nulls = self.invalid = 0
        self.nontrivial = self.wasted = 0
        self.attempts = self.failed = self.duplicates = self.measurements = 0
        self.measured_ever: np.ndarray | None = None
        self.final: WorldState | None = None

    def _snapshot(self, world: WorldState) -> None:
        tr = world.trace_pos_km2
        self.mean_trace.append(float(tr.mean()))
        self.median_trace.append(float(median(tr)))
        self.custody.append(float(world.custody.mean()))
        self.final = world

    def start(self, world: WorldState) -> None:
        self.measured_ever = np.zeros(world.num_targets, dtype=bool)
        self._snapshot(world)

    def record(
        self,
        mask: np.ndarray,
        events: StepEvents,
        invalid: np.ndarray,
        world: WorldState,
        reward: float,
    ) -> None:
        """One step: ``mask [(N+1), M]`` acted under, its events, ``invalid [M]`` requests, the
        world after the step and the network reward."""
        executed = events.assignment
        null = executed == 0
        nontrivial = mask.sum(axis=0) > 1  # Eq. 3.16b: more than one allowed action
        self.actions += executed.size
        self.nulls += int(null.sum())
        self.invalid += int(np.sum(invalid))
        self.nontrivial += int(nontrivial.sum())
        self.wasted += int((nontrivial & null).sum())
        self.attempts += int(events.active.sum())
        self.failed += int(events.failed.sum())
        self.duplicates += int(events.duplicate.sum())
        self.measurements += int(events.measured.sum())
        self.measured_ever |= events.measured
        self.rewards.append(float(reward))
        self._snapshot(world)

    def timeseries(self) -> dict[str, np.ndarray]:
        """Per-step series: ``step [T+1]``, traces and custody ``[T+1]``, ``reward [T]``."""
        return {
            "step": np.arange(len(self.mean_trace)),
            "mean_trace_pos_km2": np.array(self.mean_trace),
            "median_trace_pos_km2": np.array(self.median_trace),
            "custody_fraction": np.array(self.custody),
            "reward": np.array(self.rewards),
        }

    def metrics(self) -> dict[str, float | int | None]:
        bank = self.final.bank
        custody = self.custody if self.custody_tracked else None
        return {
            "mean_trace_pos_final_km2": self.mean_trace[-1],
            "median_trace_pos_final_km2": self.median_trace[-1],
            "mean_trace_pos_avg_km2": float(np.mean(self.mean_trace)),
            "median_trace_pos_avg_km2": float(np.mean(self.median_trace)),
            "null_action_fraction": _ratio(self.nulls, self.actions),  # Eq. 3.14
            "invalid_action_fraction": _ratio(self.invalid, self.actions),  # Eq. 3.15
            "nontrivial_opportunities": self.nontrivial,  # Eq. 3.16
            "nontrivial_opportunity_fraction": _ratio(self.nontrivial, self.actions),  # Eq. 5.31
            "wasted_opportunity_fraction": _ratio(self.wasted, self.nontrivial),  # Eq. 3.17
            "failed_observation_fraction": _ratio(self.failed, self.attempts),  # Eq. 5.30
            "custody_fraction_final": custody[-1] if custody else None,  # Eq. 5.26
            "t_custody_0_9": custody_threshold_time(custody, 0.9) if custody else None,  # 5.33
            "t_custody_0_7": custody_threshold_time(custody, 0.7) if custody else None,
            "return": float(np.sum(self.rewards)),  # Eq. 5.25
            "duplicate_tasking_fraction": _ratio(self.duplicates, self.attempts),
            "unique_targets_measured": int(self.measured_ever.sum()),
            "measurements": self.measurements,
            "sqrt_fallbacks": int(bank.sqrt_fallbacks.sum()),
            "psd_repairs": int(bank.psd_repairs.sum()),
            "reinitialisations": int(bank.reinitialisations.sum()),
            "rejected_updates": int(bank.rejected_updates.sum()),
            "steps": len(self.rewards),
        }
