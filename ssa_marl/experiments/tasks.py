"""The benchmark tasks: versioned (a scenario, a metric, evaluation seeds, both schemes) with
held-out splits, by name in :data:`TASKS`; :mod:`ssa_marl.experiments.benchmark` runs them.

A task's name ends in its version (``coordination-v1``); a version never changes what it
measures, so results under one name stay comparable:

* ``masking-v1``: the corrected action masking study (Table 3.1 with a consistent filter), the
  final mean trace ``P̄(T)``;
* ``custody-v1``: the corrected encoding study at N = 20, where greedy loses targets: the final
  custody fraction ``C(T)`` (the times it falls to 0.9 and 0.7 are in each report);
* ``coordination-v1``: nine overlapping sites over an arc of the geostationary belt
  (``coordination_study``), where duplicate taskings waste sensors: the time-averaged mean
  trace;
* ``catalogue-v1``: a seeded 100-object subset of the real public catalogue on its 17
  constrained sites, 96 steps: ``P̄(T)``.

Each task has held-out variants (:class:`Split`: another sensor network, other target counts,
another regime mix) on which a policy trained on the task is evaluated zero-shot.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from ssa_marl.errors import ExperimentError
from ssa_marl.scenario import Scenario, load_scenario


@dataclass(frozen=True)
class Split:
    """A held-out variant of a task: its scenario overrides on top of the task's.

    Attributes:
        name: the split's name (``other_network``, ``n50``, ...).
        overrides: the scenario keys it changes (dotted keys, as ``--set``).
        description: what it holds out.
    """

    name: str
    overrides: Mapping[str, Any]
    description: str


@dataclass(frozen=True)
class BenchmarkTask:
    """A versioned benchmark task.

    Attributes:
        name: ``<name>-v<version>``.
        scenario: the bundled scenario.
        overrides: the scenario keys the task sets.
        metric: the episode metric it ranks by (a name of :data:`METRICS`).
        higher_is_better: whether a larger metric is better.
        seed: the evaluation seed base (episode ``k`` uses ``seed + k``; away from the training
            default 0, so training runs do not see the evaluation episodes).
        description: what it measures.
        splits: its held-out variants.
    """

    name: str
    scenario: str
    overrides: Mapping[str, Any]
    metric: str
    higher_is_better: bool
    seed: int
    description: str
    splits: tuple[Split, ...] = field(default=())

    def load(self, split: str | None = None) -> Scenario:
        """The task's scenario, or one split's.

        Args:
            split: a split's name, or ``None`` for the task itself.

        Returns:
            The validated :class:`~ssa_marl.scenario.Scenario`.

        Raises:
            ExperimentError: an unknown split.

        Example:
            >>> TASKS["masking-v1"].load("n50").targets.count
            50
        """
        overrides = dict(self.overrides)
        if split is not None:
            overrides.update(self.split(split).overrides)
        return load_scenario(self.scenario, overrides or None)

    def split(self, name: str) -> Split:
        """One of the task's held-out splits, by name.

        Args:
            name: the split's name.

        Returns:
            The :class:`Split`.

        Raises:
            ExperimentError: an unknown split, naming the allowed ones.

        Example:
            >>> TASKS["masking-v1"].split("n50").description
            '50 targets instead of 100'
        """
        splits = {s.name: s for s in self.splits}
        if name not in splits:
            raise ExperimentError(
                f"{self.name} has no split {name!r}; allowed: {', '.join(splits) or 'none'}"
            )
        return splits[name]


_WEST_NETWORK = [  # the masking study's three sites moved to other latitudes and longitudes
    {"name": "w0", "lat_deg": 20.0, "lon_deg": -100.0},
    {"name": "w1", "lat_deg": -30.0, "lon_deg": -70.0},
    {"name": "w2", "lat_deg": 50.0, "lon_deg": -120.0},
]

TASKS: dict[str, BenchmarkTask] = {
    t.name: t
    for t in (
        BenchmarkTask(
            "masking-v1", "action_masking_study_corrected", {}, "mean_trace_pos_final_km2",
            False, 10_000, "the corrected action masking study (N = 100, 3 sites): P̄(T)",
            (Split("other_network", {"sensors.sites": _WEST_NETWORK}, "three other sites"),
             Split("n50", {"targets.count": 50}, "50 targets instead of 100")),
        ),
        BenchmarkTask(
            "custody-v1", "environment_encoding_study_corrected", {"targets.count": 20},
            "custody_fraction_final", True, 10_000,
            "the corrected encoding study at N = 20, where greedy loses targets: C(T)",
            (Split("n30", {"targets.count": 30}, "30 targets instead of 20"),),
        ),
        BenchmarkTask(
            "coordination-v1", "coordination_study", {}, "mean_trace_pos_avg_km2", False,
            10_000,
            "nine overlapping sites over a GEO arc, where duplicates waste sensors: the "
            "time-averaged mean trace",
            (Split("n60", {"targets.count": 60}, "60 objects instead of 40"),
             Split("six_sites", {"sensors.sites": [
                 {"name": f"s{i}", "lat_deg": lat, "lon_deg": lon} for i, (lat, lon) in
                 enumerate([(25, -50), (45, -30), (25, -10), (45, 10), (25, 30), (45, 50)])]},
                 "six other sites")),
        ),
        BenchmarkTask(
            "catalogue-v1", "public_catalogue_study",
            {"targets.count": 100, "horizon_steps": 96}, "mean_trace_pos_final_km2", False,
            10_000,
            "100 objects of the real public catalogue on its 17 constrained sites, 96 steps: P̄(T)",
            (Split("geo", {"targets.regimes": ["geo"], "targets.count": 60},
                   "60 geostationary objects only"),),
        ),
    )
}  # fmt: skip
"""The benchmark tasks by name."""


def task_entries(tasks: Sequence[str], splits: bool) -> list[tuple[BenchmarkTask, str | None]]:
    """The (task, split) pairs a benchmark of ``tasks`` runs: each task, then (with ``splits``)
    its held-out splits.

    Args:
        tasks: names of :data:`TASKS`.
        splits: add each task's splits.

    Returns:
        ``[(task, None), (task, split name), ...]`` in that order.

    Raises:
        ExperimentError: an unknown task, or none.

    Example:
        >>> [(t.name, s) for t, s in task_entries(["custody-v1"], splits=True)]
        [('custody-v1', None), ('custody-v1', 'n30')]
    """
    unknown = [t for t in tasks if t not in TASKS]
    if unknown:
        raise ExperimentError(
            f"unknown task(s) {', '.join(map(repr, unknown))}; allowed: {', '.join(TASKS)}"
        )
    if not tasks:
        raise ExperimentError("--tasks needs at least one task")
    out: list[tuple[BenchmarkTask, str | None]] = []
    for name in tasks:
        task = TASKS[name]
        out.append((task, None))
        if splits:
            out += [(task, s.name) for s in task.splits]
    return out


def task_table() -> list[dict[str, Any]]:
    """The tasks and their splits as rows (``ssa-marl benchmark --list``).

    Returns:
        One mapping per task and split: ``task`` (``name`` or ``name/split``), ``scenario``,
        ``metric`` and ``description``.

    Example:
        >>> [r["task"] for r in task_table()][:2]
        ['masking-v1', 'masking-v1/other_network']
    """
    out = []
    for task in TASKS.values():
        out.append({"task": task.name, "scenario": task.scenario, "metric": task.metric,
                    "description": task.description})  # fmt: skip
        out += [{"task": f"{task.name}/{s.name}", "scenario": task.scenario,
                 "metric": task.metric, "description": s.description}
                for s in task.splits]  # fmt: skip
    return out
