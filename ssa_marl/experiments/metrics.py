"""Episode metrics from the environment's events: the catalogue's uncertainty, the action
fractions, custody and the return (the dissertation's evaluation metrics, Sec. 3.9 and 5.9).

An :class:`EpisodeRecorder` accumulates, step by step, the quantities the metrics need — the
mask each sensor acted under, the executed actions and the step's events — and the per-step
time series; :meth:`EpisodeRecorder.metrics` returns the per-episode values whose names are the
contract of ``episodes.jsonl`` and ``summary.csv`` (see ``docs/metrics.md`` for the equations).
Undefined values (no attempts, threshold never reached, custody not tracked) are ``None``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ssa_marl.sim.state import StepEvents, WorldState, median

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
    "slewing",
    "slewing_fraction",
    "unique_targets_measured",
    "measurements",
    "sqrt_fallbacks",
    "psd_repairs",
    "reinitialisations",
    "rejected_updates",
    "steps",
)
"""Per-episode metric names, in report order."""


def custody_threshold_time(custody: Sequence[float] | np.ndarray, level: float) -> int | None:
    """``t_x``, the step at which the custody fraction ``C(t)`` first falls to ``x`` (Eq. 5.33):
    the first ``t`` with ``C(t) <= x``.

    This equals Eq. 5.33's ``argmin_t |C(t) - x|`` whenever ``C`` takes the value ``x``; for a
    catalogue too small for that (N = 2: C in {1, 0.5, 0}) the argmin would return t = 0 for
    x = 0.9, while the dissertation's tables of t_0.9 and t_0.7 (Tables C.5 and 6.6) give
    t_0.9 = t_0.7 for N = 2, i.e. the first step at or below the threshold.

    Args:
        custody: ``C(t)`` at steps ``0..T`` ``[T + 1]``, fractions in ``[0, 1]``.
        level: the threshold ``x`` (0.9, 0.7).

    Returns:
        The first step ``t`` with ``C(t) <= x`` (to within 1e-12), or ``None`` if ``C`` never
        falls to ``x``.

    Example:
        >>> custody_threshold_time([1.0, 0.95, 0.9, 0.5], 0.9)
        2
        >>> custody_threshold_time([1.0, 0.5, 0.5], 0.7), custody_threshold_time([1.0], 0.9)
        (1, None)
    """
    below = np.flatnonzero(np.asarray(custody, dtype=float) <= level + 1e-12)
    return int(below[0]) if below.size else None


def _ratio(num: float, den: float) -> float | None:
    return float(num) / float(den) if den else None


class EpisodeRecorder:
    """Accumulates the metrics and time series of one episode: call :meth:`start` after the
    reset and :meth:`record` after every step, then read :meth:`metrics` and
    :meth:`timeseries`.

    Args:
        custody_tracked: whether the scenario tracks custody (a custody threshold is set);
            without it the custody metrics are ``None``.

    Example:
        >>> from ssa_marl.envs.parallel import SSAParallelEnv
        >>> env = SSAParallelEnv("environment_encoding_study_corrected",
        ...                      overrides={"targets.count": 4, "horizon_steps": 5})
        >>> _ = env.reset(seed=0)
        >>> recorder = EpisodeRecorder(custody_tracked=True)
        >>> recorder.start(env.world)
        >>> while env.agents:  # every sensor always takes the null action
        ...     mask = env.mask
        ...     _, _, _, _, infos = env.step({agent: 0 for agent in env.agents})
        ...     invalid = np.array([infos[a]["invalid_action"] for a in env.possible_agents])
        ...     recorder.record(mask, env.last_events, invalid, env.world, env.last_team_reward)
        >>> metrics = recorder.metrics()
        >>> metrics["steps"], metrics["null_action_fraction"], metrics["measurements"]
        (5, 1.0, 0)
        >>> recorder.timeseries()["custody_fraction"].shape
        (6,)
    """

    def __init__(self, custody_tracked: bool) -> None:
        self.custody_tracked = custody_tracked
        self.mean_trace: list[float] = []
        self.median_trace: list[float] = []
        self.custody: list[float] = []
        self.rewards: list[float] = []
        self.actions = self.nulls = self.invalid = 0
        self.nontrivial = self.wasted = 0
        self.attempts = self.failed = self.duplicates = self.measurements = self.slewing = 0
        self.slew_tracked = False
        self.measured_ever: np.ndarray | None = None
        self.final: WorldState | None = None

    def _snapshot(self, world: WorldState) -> None:
        tr = world.trace_pos_km2
        self.mean_trace.append(float(tr.mean()))
        self.median_trace.append(float(median(tr)))
        self.custody.append(float(world.custody.mean()))
        self.final = world

    def start(self, world: WorldState) -> None:
        """Begin the episode at ``world``, the state after the reset (step 0 of the series)."""
        self.measured_ever = np.zeros(world.num_targets, dtype=bool)
        self.slew_tracked = world.config.slew is not None
        self._snapshot(world)

    def record(
        self,
        mask: np.ndarray,
        events: StepEvents,
        invalid: np.ndarray,
        world: WorldState,
        reward: float,
    ) -> None:
        """Add one step.

        Args:
            mask: ``[N + 1, M]`` the actions the sensors were allowed (row 0 the null action),
                as they acted.
            events: the step's :class:`~ssa_marl.sim.state.StepEvents`.
            invalid: ``[M]`` whether each sensor requested a masked action.
            world: the world after the step.
            reward: the network (team) reward of the step.

        Raises:
            RuntimeError: before :meth:`start`.
        """
        if self.measured_ever is None:
            raise RuntimeError("call start() before record()")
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
        self.slewing += int(events.slewing.sum())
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
        """The episode's metrics, keyed by the names of :data:`METRICS`, in that order;
        ``None`` where undefined (no attempts, a threshold never reached, custody not
        tracked). ``docs/metrics.md`` gives their equations.

        Raises:
            RuntimeError: before :meth:`start`.
        """
        if self.final is None or self.measured_ever is None:
            raise RuntimeError("call start() before metrics()")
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
            "slewing": self.slewing if self.slew_tracked else None,
            "slewing_fraction": _ratio(self.slewing, self.attempts) if self.slew_tracked else None,
            "unique_targets_measured": int(self.measured_ever.sum()),
            "measurements": self.measurements,
            "sqrt_fallbacks": int(bank.sqrt_fallbacks.sum()),
            "psd_repairs": int(bank.psd_repairs.sum()),
            "reinitialisations": int(bank.reinitialisations.sum()),
            "rejected_updates": int(bank.rejected_updates.sum()),
            "steps": len(self.rewards),
        }
