"""The benchmark: versioned tasks (a scenario, a metric, evaluation seeds, schemes and held-out
splits), run as paired comparisons and gathered in a leaderboard (``ssa-marl benchmark``).

A task's name ends in its version (``coordination-v1``); a version never changes what it
measures, so results under one name stay comparable. :data:`TASKS` holds them:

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
another regime mix) on which a policy trained on the task is evaluated zero-shot
(``--splits``).

:func:`benchmark` runs ``compare`` for every task (and split) into ``DIR/<task>[/<split>]`` (each
resumable as ``compare`` is) and writes ``DIR/leaderboard.md``, ``DIR/leaderboard.csv`` and
``DIR/leaderboard.png`` (:func:`leaderboard_rows`): per task, policy and scheme the median of the
task's metric, a normalised score (0 = random, 1 = the best planner of the run), and the paired
difference from the best planner with its bootstrap 95 % interval; and per task the best
centralised policy against the best decentralised one, paired.
"""

from __future__ import annotations

import csv
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ssa_marl.errors import ExperimentError
from ssa_marl.experiments import rundir
from ssa_marl.experiments.compare import compare
from ssa_marl.experiments.report.statistics import METRICS, format_number, paired_bootstrap
from ssa_marl.scenario import Scenario, load_scenario
from ssa_marl.types import SCHEMES

PLANNERS = ("greedy", "coordinated_greedy", "forecast_greedy", "assignment", "rollout")
"""The non-learned planners a normalised score of 1 refers to (the best of them in the run)."""
BASELINE = "random"
"""The policy a normalised score of 0 refers to."""
LEADERBOARD_COLUMNS = ("task", "split", "policy", "scheme", "metric", "episodes", "median",
                       "score", "vs_best_planner", "vs_best_low", "vs_best_high",
                       "wins_vs_best_planner")  # fmt: skip
"""The columns of ``leaderboard.csv``."""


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
            splits = {s.name: s for s in self.splits}
            if split not in splits:
                raise ExperimentError(f"{self.name} has no split {split!r}; allowed: "
                                      f"{', '.join(splits) or 'none'}")  # fmt: skip
            overrides.update(splits[split].overrides)
        return load_scenario(self.scenario, overrides or None)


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


def _entries(tasks: Sequence[str], splits: bool) -> list[tuple[BenchmarkTask, str | None]]:
    unknown = [t for t in tasks if t not in TASKS]
    if unknown:
        raise ExperimentError(f"unknown task(s) {', '.join(map(repr, unknown))}; allowed: "
                              f"{', '.join(TASKS)}")  # fmt: skip
    if not tasks:
        raise ExperimentError("--tasks needs at least one task")
    out: list[tuple[BenchmarkTask, str | None]] = []
    for name in tasks:
        task = TASKS[name]
        out.append((task, None))
        if splits:
            out += [(task, s.name) for s in task.splits]
    return out


def entry_dir(out_dir: str | Path, task: str, split: str | None = None) -> Path:
    """Where a task's (or split's) comparison run lives: ``DIR/<task>[/<split>]``.

    Args:
        out_dir: the benchmark's ``DIR``.
        task: the task's name.
        split: a split's name, or ``None``.

    Returns:
        The run directory's path.

    Example:
        >>> entry_dir("runs/b", "masking-v1", "n50").as_posix()
        'runs/b/masking-v1/n50'
    """
    path = Path(out_dir) / task
    return path / split if split else path


def benchmark(
    tasks: Sequence[str],
    policies: Sequence[str],
    episodes: int,
    out_dir: str | Path,
    *,
    splits: bool = False,
    workers: int = 1,
    backend: str = "local",
    address: str | None = None,
    batch: int = 1,
    progress: bool = True,
    command: Sequence[str] = (),
) -> dict[str, Any]:
    """Run the benchmark: a paired comparison per task (and split) and the leaderboard.

    Args:
        tasks: names of :data:`TASKS`.
        policies: policy specs (as ``compare``'s: names, ``sb3:DIR``, ``benchmarl:DIR``, ...).
        episodes: paired episodes per task, policy and scheme (seeds ``task.seed + k``).
        out_dir: ``DIR``; each task's run in ``DIR/<task>[/<split>]``, resumable.
        splits: also the tasks' held-out splits.
        workers: processes (local) or Ray CPUs.
        backend: ``"local"`` or ``"ray"``.
        address: ``ray`` only: the cluster to join.
        batch: episodes of a policy stepped at once in one batched world (same results).
        progress: show a progress bar per task.
        command: the command line, recorded in each run's ``config.yaml``.

    Returns:
        ``{"leaderboard": Path of leaderboard.md, "ran": episodes run now, "skipped_finished":
        episodes already in DIR, "rows": the leaderboard rows}``.

    Raises:
        ExperimentError: an unknown task, a bad count or backend, a policy that cannot run, or
            a ``DIR/<task>`` holding another run.
        EpisodeError: an episode failed (the finished ones are kept).

    Example:
        >>> import tempfile
        >>> out = tempfile.mkdtemp()
        >>> result = benchmark(["custody-v1"], ["random", "greedy"], 2, out, progress=False)
        >>> result["ran"], result["leaderboard"].name
        (8, 'leaderboard.md')
    """
    entries = _entries(list(tasks), splits)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ran = skipped = 0
    for task, split in entries:
        result = compare(task.load(split), list(policies), list(SCHEMES), episodes, task.seed,
                         entry_dir(out, task.name, split), workers=workers, command=command,
                         progress=progress, backend=backend, address=address,
                         batch=batch)  # fmt: skip
        ran += result["ran"]
        skipped += result["skipped_finished"]
    rows = leaderboard_rows(out, entries)
    (out / "benchmark.yaml").write_text(yaml.safe_dump({
        "command": list(command), "tasks": list(tasks), "splits": splits,
        "policies": list(policies), "episodes": episodes}, sort_keys=False))  # fmt: skip
    return {"leaderboard": write_leaderboard(out, rows, entries), "ran": ran,
            "skipped_finished": skipped, "rows": rows}  # fmt: skip


def _paired(records: list[dict[str, Any]], metric: str) -> dict[int, float]:
    """``{episode: value}`` of one group's finite values of ``metric``."""
    out = {}
    for r in records:
        value = r.get(metric)
        if isinstance(value, (int, float)) and not isinstance(value, bool) and np.isfinite(value):
            out[int(r["episode"])] = float(value)
    return out


def leaderboard_rows(
    out_dir: str | Path, entries: Sequence[tuple[BenchmarkTask, str | None]]
) -> list[dict[str, Any]]:
    """The leaderboard of finished runs: one row per task (split), policy and scheme.

    For each group: ``median`` of the task's metric over its episodes; ``score``, the
    normalised score ``(median - random) / (best planner - random)`` (0 = random's median over
    its schemes, 1 = the best median among the :data:`PLANNERS` run; ``None`` without either);
    ``vs_best_planner``, the mean paired difference from the best planner's group (positive:
    better, in the metric's units), with its bootstrap 95 % interval (``vs_best_low``,
    ``vs_best_high``) and ``wins_vs_best_planner`` (``"k/n"`` episodes better).

    Args:
        out_dir: the benchmark's ``DIR``.
        entries: the (task, split) pairs, as :func:`benchmark` runs them.

    Returns:
        The rows, with the keys of :data:`LEADERBOARD_COLUMNS`, best score first per task.

    Example:
        >>> import json, tempfile
        >>> out = tempfile.mkdtemp()
        >>> task = TASKS["custody-v1"]
        >>> (entry_dir(out, task.name)).mkdir()
        >>> custody = {("random", 0): 0.4, ("random", 1): 0.5, ("greedy", 0): 0.6,
        ...            ("greedy", 1): 0.55}
        >>> with open(entry_dir(out, task.name) / "episodes.jsonl", "w") as f:
        ...     for (policy, k), c in custody.items():
        ...         print(json.dumps({"policy": policy, "scheme": "decentralised", "episode": k,
        ...                           "custody_fraction_final": c}), file=f)
        >>> rows = leaderboard_rows(out, [(task, None)])
        >>> [(r["policy"], r["median"], r["score"], r["wins_vs_best_planner"]) for r in rows]
        [('greedy', 0.575, 1.0, '0/2'), ('random', 0.45, 0.0, '0/2')]
    """
    rows: list[dict[str, Any]] = []
    for task, split in entries:
        records, _ = rundir.read_episodes(entry_dir(out_dir, task.name, split))
        groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
        for r in records:
            groups.setdefault((r["policy"], r["scheme"]), []).append(r)
        sign = 1.0 if task.higher_is_better else -1.0
        values = {g: _paired(rs, task.metric) for g, rs in groups.items()}
        medians = {g: float(np.median(list(v.values()))) for g, v in values.items() if v}
        random = [m for (p, _), m in medians.items() if p == BASELINE]
        planners = {g: m for g, m in medians.items() if g[0] in PLANNERS}
        best = max(planners, key=lambda g: sign * planners[g]) if planners else None
        floor = float(np.mean(random)) if random else None
        entry_rows = []
        for group, median in medians.items():
            score = None
            if floor is not None and best is not None and medians[best] != floor:
                score = (median - floor) / (medians[best] - floor)
            row: dict[str, Any] = {"task": task.name, "split": split or "", "policy": group[0],
                                   "scheme": group[1], "metric": task.metric,
                                   "episodes": len(values[group]), "median": median,
                                   "score": score}  # fmt: skip
            row.update(dict.fromkeys(LEADERBOARD_COLUMNS[8:]))
            if best is not None:
                shared = sorted(set(values[group]) & set(values[best]))
                if shared:
                    ours = np.array([values[group][k] for k in shared])
                    theirs = np.array([values[best][k] for k in shared])
                    mean, low, high = paired_bootstrap(sign * ours, sign * theirs)
                    wins = int(np.sum(sign * ours > sign * theirs))
                    row.update(vs_best_planner=mean, vs_best_low=low, vs_best_high=high,
                               wins_vs_best_planner=f"{wins}/{len(shared)}")  # fmt: skip
            entry_rows.append(row)
        entry_rows.sort(key=lambda r: -np.inf if r["score"] is None else -r["score"])
        rows += entry_rows
    return rows


def scheme_gaps(
    out_dir: str | Path, entries: Sequence[tuple[BenchmarkTask, str | None]]
) -> list[dict[str, Any]]:
    """Per task (split): the best centralised group against the best decentralised one, by
    median, paired episode by episode.

    Args:
        out_dir: the benchmark's ``DIR``.
        entries: the (task, split) pairs.

    Returns:
        One mapping per entry with ``task``, ``split``, ``centralised`` and ``decentralised``
        (the best policies), ``gain`` (the mean paired difference, positive when centralised is
        better, in the metric's units) with ``low`` and ``high`` (its bootstrap 95 % interval),
        and ``wins`` (``"k/n"``); ``None`` values where a scheme has no episodes.

    Example:
        >>> import json, tempfile
        >>> out = tempfile.mkdtemp()
        >>> task = TASKS["coordination-v1"]
        >>> (entry_dir(out, task.name)).mkdir()
        >>> runs = {("greedy", "decentralised"): [1.0, 1.2], ("assignment", "centralised"):
        ...         [0.3, 0.2]}
        >>> with open(entry_dir(out, task.name) / "episodes.jsonl", "w") as f:
        ...     for (policy, scheme), values in runs.items():
        ...         for k, v in enumerate(values):
        ...             print(json.dumps({"policy": policy, "scheme": scheme, "episode": k,
        ...                               "mean_trace_pos_avg_km2": v}), file=f)
        >>> gap = scheme_gaps(out, [(task, None)])[0]
        >>> gap["centralised"], gap["decentralised"], round(gap["gain"], 6), gap["wins"]
        ('assignment', 'greedy', 0.85, '2/2')
    """
    out = []
    for task, split in entries:
        rows = leaderboard_rows(out_dir, [(task, split)])
        sign = 1.0 if task.higher_is_better else -1.0
        best = {}
        for scheme in SCHEMES:
            mine = [r for r in rows if r["scheme"] == scheme]
            if mine:
                best[scheme] = max(mine, key=lambda r: sign * r["median"])["policy"]
        gap: dict[str, Any] = {"task": task.name, "split": split or "",
                               "centralised": best.get("centralised"),
                               "decentralised": best.get("decentralised"),
                               "gain": None, "low": None, "high": None, "wins": None}  # fmt: skip
        if len(best) == 2:
            records, _ = rundir.read_episodes(entry_dir(out_dir, task.name, split))
            c = _paired([r for r in records if (r["policy"], r["scheme"])
                         == (best["centralised"], "centralised")], task.metric)  # fmt: skip
            d = _paired([r for r in records if (r["policy"], r["scheme"])
                         == (best["decentralised"], "decentralised")], task.metric)  # fmt: skip
            shared = sorted(set(c) & set(d))
            if shared:
                a = sign * np.array([c[k] for k in shared])
                b = sign * np.array([d[k] for k in shared])
                gap["gain"], gap["low"], gap["high"] = paired_bootstrap(a, b)
                gap["wins"] = f"{int(np.sum(a > b))}/{len(shared)}"
        out.append(gap)
    return out


def write_leaderboard(
    out_dir: str | Path,
    rows: Sequence[dict[str, Any]],
    entries: Sequence[tuple[BenchmarkTask, str | None]],
) -> Path:
    """Write ``leaderboard.csv``, ``leaderboard.md`` (and ``leaderboard.png`` with the ``plot``
    extra) into ``out_dir``.

    Args:
        out_dir: the benchmark's ``DIR``.
        rows: :func:`leaderboard_rows`.
        entries: the (task, split) pairs.

    Returns:
        The path of ``leaderboard.md``.

    Example:
        >>> import json, tempfile
        >>> out = tempfile.mkdtemp()
        >>> task = TASKS["custody-v1"]
        >>> (entry_dir(out, task.name)).mkdir()
        >>> with open(entry_dir(out, task.name) / "episodes.jsonl", "w") as f:
        ...     for policy, c in (("random", 0.4), ("greedy", 0.6)):
        ...         print(json.dumps({"policy": policy, "scheme": "decentralised", "episode": 0,
        ...                           "custody_fraction_final": c}), file=f)
        >>> entries = [(task, None)]
        >>> path = write_leaderboard(out, leaderboard_rows(out, entries), entries)
        >>> path.name, "| greedy (decentralised) | 1 | 0.6 | 1 |" in path.read_text()
        ('leaderboard.md', True)
    """
    out = Path(out_dir)
    with (out / "leaderboard.csv").open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=LEADERBOARD_COLUMNS)
        writer.writeheader()
        writer.writerows([{k: r.get(k) for k in LEADERBOARD_COLUMNS} for r in rows])
    lines = ["# Benchmark leaderboard", "",
             "Score: 0 = random, 1 = the best planner of the run (of "
             f"{', '.join(PLANNERS)}). Against the best planner: the mean paired difference "
             "(positive = better; the metric's units) with its bootstrap 95 % interval, and the "
             "paired episodes won.", ""]  # fmt: skip
    gaps = {(g["task"], g["split"]): g for g in scheme_gaps(out, entries)}
    for task, split in entries:
        title = task.name + (f" / {split}" if split else "")
        info = METRICS.get(task.metric)
        label = info.symbol if info else task.metric
        better = "higher" if task.higher_is_better else "lower"
        lines += [f"## {title}", "", f"{task.description}. Metric: {label} "
                  f"(`{task.metric}`, {better} is better).", "",
                  f"| policy (scheme) | episodes | median {label} | score | vs best planner "
                  "[95 % CI] | wins vs best planner |", "|---|---|---|---|---|---|"]  # fmt: skip
        for r in rows:
            if (r["task"], r["split"]) != (task.name, split or ""):
                continue
            vs = ("n/a" if r["vs_best_planner"] is None else
                  f"{format_number(r['vs_best_planner'])} [{format_number(r['vs_best_low'])}, "
                  f"{format_number(r['vs_best_high'])}]")  # fmt: skip
            lines.append(f"| {r['policy']} ({r['scheme']}) | {r['episodes']} | "
                         f"{format_number(r['median'])} | {format_number(r['score'])} | {vs} | "
                         f"{r['wins_vs_best_planner'] or 'n/a'} |")  # fmt: skip
        g = gaps.get((task.name, split or ""))
        if g and g["gain"] is not None:
            verdict = ("centralised is better" if g["low"] > 0 else
                       "decentralised is better" if g["high"] < 0 else
                       "no difference outside the interval")  # fmt: skip
            lines += ["", f"Best centralised ({g['centralised']}) against best decentralised "
                      f"({g['decentralised']}): {format_number(g['gain'])} "
                      f"[{format_number(g['low'])}, {format_number(g['high'])}], centralised "
                      f"better in {g['wins']} paired episodes: {verdict}."]  # fmt: skip
        lines += ["", f"Report: [{entry_dir('.', task.name, split).as_posix()}/report.md]"
                  f"({entry_dir('.', task.name, split).as_posix()}/report.md)", ""]  # fmt: skip
    path = out / "leaderboard.md"
    path.write_text("\n".join(lines))
    _figure(out / "leaderboard.png", rows, entries)
    return path


def _figure(path: Path, rows: Sequence[dict[str, Any]], entries) -> None:
    """The normalised scores as grouped bars, one group per task (the ``plot`` extra)."""
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError:
        return
    labels = [t.name + (f"/{s}" if s else "") for t, s in entries]
    groups = list(dict.fromkeys(f"{r['policy']} ({r['scheme']})" for r in rows))
    fig = Figure(figsize=(max(6.0, 1.6 * len(labels)), 4.0))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    width = 0.8 / max(len(groups), 1)
    for i, group in enumerate(groups):
        heights = []
        for label in labels:
            match = [
                r["score"]
                for r in rows
                if f"{r['policy']} ({r['scheme']})" == group
                and r["task"] + (f"/{r['split']}" if r["split"] else "") == label
            ]
            heights.append(match[0] if match and match[0] is not None else np.nan)
        ax.bar(np.arange(len(labels)) + i * width, heights, width, label=group)
    ax.set_xticks(np.arange(len(labels)) + 0.4 - width / 2, labels)
    ax.axhline(0.0, color="grey", lw=0.8)
    ax.axhline(1.0, color="grey", lw=0.8, ls="--")
    ax.set_ylabel("normalised score (0 random, 1 best planner)")
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=100)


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


__all__ = [
    "BASELINE",
    "LEADERBOARD_COLUMNS",
    "PLANNERS",
    "TASKS",
    "BenchmarkTask",
    "Split",
    "benchmark",
    "entry_dir",
    "leaderboard_rows",
    "scheme_gaps",
    "task_table",
    "write_leaderboard",
]
