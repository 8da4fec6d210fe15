"""The benchmark: the versioned tasks of :mod:`ssa_marl.experiments.tasks` (with
``--splits`` their held-out variants), run as paired comparisons and gathered in a leaderboard
(``ssa-marl benchmark``).

:func:`benchmark` runs ``compare`` for every task (and split) into ``DIR/<task>[/<split>]`` (each
resumable as ``compare`` is) and writes ``DIR/leaderboard.md``, ``DIR/leaderboard.csv`` and
``DIR/leaderboard.png`` (:func:`leaderboard_rows`): per task, policy and scheme the median of the
task's metric, a normalised score (0 = random, 1 = the best planner of the run), and the paired
difference from the best planner with its bootstrap 95 % interval; and per task the best
centralised policy against the best decentralised one, paired.
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import yaml

from ssa_marl._compat import moved_names
from ssa_marl.errors import ExperimentError
from ssa_marl.experiments import rundir
from ssa_marl.experiments.bounds import custody_upper_bound
from ssa_marl.experiments.comparison import compare, plan
from ssa_marl.experiments.report.statistics import METRICS, _number, format_number, paired_bootstrap
from ssa_marl.experiments.tasks import BenchmarkTask, task_entries
from ssa_marl.types import SCHEMES

if not TYPE_CHECKING:  # the names of 0.5 that live elsewhere now (deprecated; not typed)
    __getattr__ = moved_names(__name__)

PLANNERS = ("greedy", "coordinated_greedy", "forecast_greedy", "assignment", "rollout", "endgame")
"""The non-learned planners a normalised score of 1 refers to (the best of them in the run)."""
BASELINE = "random"
"""The policy a normalised score of 0 refers to."""
LEADERBOARD_COLUMNS = ("task", "split", "policy", "scheme", "metric", "episodes", "median",
                       "score", "vs_best_planner", "vs_best_low", "vs_best_high",
                       "wins_vs_best_planner")  # fmt: skip
"""The columns of ``leaderboard.csv``."""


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
        episodes already in DIR, "rows": the leaderboard rows, "left_out": per
        ``"task/split"`` the policies that could not serve it and why}``.

    Raises:
        ExperimentError: an unknown task, a bad count or backend, a policy that cannot run the
            task (one that cannot serve a split is left out of it and named under its table), or
            a ``DIR/<task>`` holding another run.
        EpisodeError: an episode failed (the finished ones are kept).

    Example:
        >>> import tempfile
        >>> out = tempfile.mkdtemp()
        >>> result = benchmark(["custody-v1"], ["random", "greedy"], 2, out, progress=False)
        >>> result["ran"], result["leaderboard"].name
        (8, 'leaderboard.md')
    """
    entries = task_entries(list(tasks), splits)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ran = skipped = 0
    left_out: dict[str, dict[str, str]] = {}
    for task, split in entries:
        scenario, runnable = task.load(split), list(policies)
        if split is not None:  # zero-shot: a model that cannot serve a split is left out of it
            runnable, refused = servable(scenario, policies)
            if refused:
                left_out[f"{task.name}/{split}"] = refused
        result = compare(scenario, runnable, list(SCHEMES), episodes, task.seed,
                         entry_dir(out, task.name, split), workers=workers, command=command,
                         progress=progress, backend=backend, address=address,
                         batch=batch)  # fmt: skip
        ran += result["ran"]
        skipped += result["skipped_finished"]
    rows = leaderboard_rows(out, entries)
    (out / "benchmark.yaml").write_text(yaml.safe_dump({
        "command": list(command), "tasks": list(tasks), "splits": splits,
        "policies": list(policies), "episodes": episodes, "left_out": left_out},
        sort_keys=False, allow_unicode=True))  # fmt: skip
    return {"leaderboard": write_leaderboard(out, rows, entries, left_out), "ran": ran,
            "skipped_finished": skipped, "rows": rows, "left_out": left_out}  # fmt: skip


def servable(scenario, policies: Sequence[str]) -> tuple[list[str], dict[str, str]]:
    """The policies that can run ``scenario`` (in the schemes they run in), and why the others
    cannot: a split may change what a trained model's inputs depend on (the sensors of a
    centralised model, say).

    Args:
        scenario: the split's :class:`~ssa_marl.scenario.Scenario`.
        policies: policy specs.

    Returns:
        ``(runnable specs in order, {left-out spec: the reason}``).

    Example:
        >>> from ssa_marl.experiments.tasks import TASKS
        >>> scenario = TASKS["coordination-v1"].load("six_sites")
        >>> servable(scenario, ["greedy", "assignment"])
        (['greedy', 'assignment'], {})
    """
    runnable, refused = [], {}
    for spec in policies:
        try:
            plan(scenario, [spec], list(SCHEMES), 1, 0)
            runnable.append(spec)
        except ExperimentError as exc:
            refused[spec] = str(exc)
    return runnable, refused


Group = tuple[str, str]


def _entry_values(
    out_dir: str | Path, task: BenchmarkTask, split: str | None
) -> dict[Group, dict[int, float]]:
    """``{(policy, scheme): {episode: value}}``: each group's finite values of the task's metric
    in its run directory."""
    records, _ = rundir.read_episodes(entry_dir(out_dir, task.name, split))
    values: dict[Group, dict[int, float]] = {}
    for r in records:
        group = values.setdefault((r["policy"], r["scheme"]), {})
        value = _number(r.get(task.metric))
        if value is not None:
            group[int(r["episode"])] = value
    return values


def _medians(values: dict[Group, dict[int, float]]) -> dict[Group, float]:
    return {g: float(np.median(list(v.values()))) for g, v in values.items() if v}


def _paired_gain(
    ours: dict[int, float], theirs: dict[int, float], sign: float
) -> tuple[float, float, float, str] | None:
    """The mean paired difference ``ours - theirs`` (times ``sign``: positive = better) with its
    bootstrap 95 % interval and the wins (``"k/n"``); ``None`` without shared episodes."""
    shared = sorted(set(ours) & set(theirs))
    if not shared:
        return None
    a = sign * np.array([ours[k] for k in shared])
    b = sign * np.array([theirs[k] for k in shared])
    return (*paired_bootstrap(a, b), f"{int(np.sum(a > b))}/{len(shared)}")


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
        >>> from ssa_marl.experiments.tasks import TASKS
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
        sign = 1.0 if task.higher_is_better else -1.0
        values = _entry_values(out_dir, task, split)
        medians = _medians(values)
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
            gain = None if best is None else _paired_gain(values[group], values[best], sign)
            if gain is not None:
                row.update(zip(LEADERBOARD_COLUMNS[8:], gain, strict=True))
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
        >>> from ssa_marl.experiments.tasks import TASKS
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
        sign = 1.0 if task.higher_is_better else -1.0
        values = _entry_values(out_dir, task, split)
        medians = _medians(values)
        best = {}
        for scheme in SCHEMES:
            mine = [g for g in medians if g[1] == scheme]
            if mine:
                best[scheme] = max(mine, key=lambda g: sign * medians[g])
        gap: dict[str, Any] = {"task": task.name, "split": split or "",
                               "centralised": best["centralised"][0] if "centralised" in best
                               else None,
                               "decentralised": best["decentralised"][0] if "decentralised" in best
                               else None,
                               "gain": None, "low": None, "high": None, "wins": None}  # fmt: skip
        if len(best) == 2:
            gain = _paired_gain(values[best["centralised"]], values[best["decentralised"]], sign)
            if gain is not None:
                gap["gain"], gap["low"], gap["high"], gap["wins"] = gain
        out.append(gap)
    return out


def write_leaderboard(
    out_dir: str | Path,
    rows: Sequence[dict[str, Any]],
    entries: Sequence[tuple[BenchmarkTask, str | None]],
    left_out: dict[str, dict[str, str]] | None = None,
) -> Path:
    """Write ``leaderboard.csv``, ``leaderboard.md`` (and ``leaderboard.png`` with the ``plot``
    extra) into ``out_dir``.

    Args:
        out_dir: the benchmark's ``DIR``.
        rows: :func:`leaderboard_rows`.
        entries: the (task, split) pairs.
        left_out: per ``"task/split"``, the policies left out of it and why
            (:func:`servable`), listed under its table.

    Returns:
        The path of ``leaderboard.md``.

    Example:
        >>> from ssa_marl.experiments.tasks import TASKS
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
             "Score: the median's place between random's (0) and the best planner's of the run "
             f"(1; the planners: {', '.join(PLANNERS)}): a negative score is worse than random, "
             "above 1 better than every planner. Against the best planner: the mean paired "
             "difference (positive = better; the metric's units) with its bootstrap 95 % "
             "interval, and the paired episodes won.", ""]  # fmt: skip
    gaps = {(g["task"], g["split"]): g for g in scheme_gaps(out, entries)}
    for task, split in entries:
        title = task.name + (f" / {split}" if split else "")
        info = METRICS.get(task.metric)
        better = "higher" if task.higher_is_better else "lower"
        metric = (f"{info.description} ({info.symbol}" + (f", {info.unit}" if info.unit else "")
                  + f", `{task.metric}`)") if info else f"`{task.metric}`"  # fmt: skip
        what = (f"Held out, zero-shot: {task.name} with {task.split(split).description}, the "
                "policies run unchanged" if split else task.description)  # fmt: skip
        unit = f" ({info.unit})" if info and info.unit else ""
        lines += [f"## {title}", "", f"{what}. Metric: the {metric}; {better} is better.", "",
                  f"| policy (scheme) | episodes | median{unit} | score | vs best planner "
                  "[95 % CI] | wins vs best planner |", "|---|---|---|---|---|---|"]  # fmt: skip
        mine = [r for r in rows if (r["task"], r["split"]) == (task.name, split or "")]
        for r in mine:
            vs = ("n/a" if r["vs_best_planner"] is None else
                  f"{format_number(r['vs_best_planner'])} [{format_number(r['vs_best_low'])}, "
                  f"{format_number(r['vs_best_high'])}]")  # fmt: skip
            lines.append(f"| {r['policy']} ({r['scheme']}) | {r['episodes']} | "
                         f"{format_number(r['median'])} | {format_number(r['score'])} | {vs} | "
                         f"{r['wins_vs_best_planner'] or 'n/a'} |")  # fmt: skip
        schemes = {
            p: {r["scheme"] for r in mine if r["policy"] == p} for p in (r["policy"] for r in mine)
        }
        central = [p for p, found in schemes.items() if found == {"centralised"}]
        if central:
            lines += ["", f"Centralised only, so no decentralised row: {', '.join(central)} (each "
                      "decides every sensor's target at once, from all the sensors' options; a "
                      "sensor alone has no such decision)."]  # fmt: skip
        g = gaps.get((task.name, split or ""))
        if g and g["gain"] is not None and g["centralised"] == g["decentralised"]:
            lines += ["", f"{g['centralised']} is the best policy in both schemes: the schemes' "
                      "best are the same policy, so they are not compared here."]  # fmt: skip
        elif g and g["gain"] is not None:
            verdict = ("centralised is better" if g["low"] > 0 else
                       "decentralised is better" if g["high"] < 0 else
                       "no difference outside the interval")  # fmt: skip
            lines += ["", f"Best centralised ({g['centralised']}) against best decentralised "
                      f"({g['decentralised']}): {format_number(g['gain'])} "
                      f"[{format_number(g['low'])}, {format_number(g['high'])}], centralised "
                      f"better in {g['wins']} paired episodes: {verdict}."]  # fmt: skip
        lines += bound_lines(task, split, _entry_values(out, task, split))
        for spec, reason in (left_out or {}).get(f"{task.name}/{split}", {}).items():
            lines += ["", f"Left out of this split: `{spec}`, which cannot serve it ({reason})."]
        lines += ["", f"Report: [{entry_dir('.', task.name, split).as_posix()}/report.md]"
                  f"({entry_dir('.', task.name, split).as_posix()}/report.md)", ""]  # fmt: skip
    path = out / "leaderboard.md"
    path.write_text("\n".join(lines))
    _figure(out / "leaderboard.png", rows, entries)
    return path


def bound_lines(
    task: BenchmarkTask, split: str | None, values: dict[Group, dict[int, float]]
) -> list[str]:
    """The lines under a custody task's table: the upper bound on C(T) of its episodes
    (:func:`~ssa_marl.experiments.bounds.custody_upper_bound`) and how often each group
    reaches it; none for other metrics.

    Args:
        task: the task.
        split: its split, or ``None``.
        values: ``{(policy, scheme): {episode: C(T)}}`` of the task's run.

    Returns:
        Markdown lines (a blank one first), or ``[]``.

    Example:
        >>> from ssa_marl.experiments.tasks import TASKS
        >>> values = {("random", "centralised"): {0: 0.4}, ("greedy", "decentralised"): {0: 0.55}}
        >>> line = bound_lines(TASKS["custody-v1"], None, values)[1]
        >>> line[line.index("median"):]
        'median 0.55; at the bound: greedy (decentralised) in 1/1, random (centralised) in 0/1.'
    """
    episodes = sorted({k for v in values.values() for k in v})
    if task.metric != "custody_fraction_final" or not episodes:
        return []
    scenario = task.load(split)
    bound = {k: custody_upper_bound(scenario, task.seed + k).fraction for k in episodes}
    at = {g: sum(v[k] >= bound[k] for k in v) for g, v in values.items()}
    reached = [
        f"{p} ({s}) in {at[p, s]}/{len(values[p, s])}" for p, s in sorted(at, key=lambda g: -at[g])
    ]
    median = format_number(float(np.median(list(bound.values()))))
    return ["", "Upper bound on C(T) for any policy (the targets that can get a first fix while "
            f"in custody: ssa_marl.experiments.bounds): median {median}; at the bound: "
            f"{', '.join(reached)}."]  # fmt: skip


def _figure(path: Path, rows: Sequence[dict[str, Any]], entries) -> None:
    """The normalised scores as grouped bars, one group per task (the ``plot`` extra)."""
    try:
        import matplotlib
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
        colour = matplotlib.colormaps["tab20"](i % 20)  # 20 colours: more policies than tab10
        ax.bar(np.arange(len(labels)) + i * width, heights, width, label=group, color=colour)
    ax.set_xticks(np.arange(len(labels)) + 0.4 - width / 2, labels, rotation=15, ha="right")
    ax.axhline(0.0, color="grey", lw=0.8)
    ax.axhline(1.0, color="grey", lw=0.8, ls="--")
    ax.set_ylabel("normalised score (0 random, 1 best planner)")
    # beside the axes: long policy specs (sb3:DIR?...) would not fit inside them
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    fig.savefig(path, dpi=100, bbox_inches="tight")


__all__ = [
    "BASELINE",
    "LEADERBOARD_COLUMNS",
    "PLANNERS",
    "benchmark",
    "entry_dir",
    "leaderboard_rows",
    "scheme_gaps",
    "servable",
    "write_leaderboard",
]
