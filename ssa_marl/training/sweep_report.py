"""The report of a sweep, ``DIR/report.md``: its trials, the mean return by swept value and
each group's validation against the baselines, as the dissertation's result tables (cf. Tables
6.3-6.6).
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ssa_marl.training.sweep_spec import REPORT_FILE, Trial


def write_sweep_report(
    out: Path,
    spec: Mapping[str, Any],
    rows: list[dict[str, Any]],
    best: Mapping[str, Trial],
    validations: Mapping[str, Path],
    command: Sequence[str],
) -> Path:
    """Write ``out/report.md``: the trials (cf. the dissertation's trial table, Table 6.4), the
    mean return by swept value (cf. Table 6.3) and each group's validation against the
    baselines: median and quartiles of the return, final custody, final mean trace and time to
    custody 0.7 (cf. Tables 6.5-6.6).

    Args:
        out: the sweep directory.
        spec: the checked sweep.
        rows: the trials' rows, as in ``trials.csv``.
        best: the best trial of each group (:func:`best_trials`).
        validations: each validated group's ``compare`` run directory.
        command: the command line to record (``()``: none).

    Returns:
        The report's path.

    Example:
        >>> import tempfile
        >>> from ssa_marl.training.sweep_spec import check_sweep
        >>> spec = check_sweep({"name": "demo", "train": {"scenario": "x", "scheme": "centralised"},
        ...                     "grid": {"seed": [0]}})
        >>> rows = [{"id": "0000_a", "seed": "0", "status": "finished", "env_steps": 32,
        ...          "return": 1.0, "return_change": 0.0, "custody": None}]
        >>> path = write_sweep_report(Path(tempfile.mkdtemp()), spec, rows, {}, {}, ())
        >>> path.read_text().splitlines()[0]
        '# Sweep `demo`'
    """
    from ssa_marl.experiments.report import load_episodes
    from ssa_marl.experiments.report.statistics import format_number

    keys = list(dict.fromkeys(k for r in rows for k in r if k not in _STAT_COLUMNS))[1:]
    best_ids = {t.id for t in best.values()}
    finished = [r for r in rows if r["status"] == "finished"]
    lines = [f"# Sweep `{spec['name']}`", ""]
    if command:
        lines += [f"Command: `{' '.join(command)}`", ""]
    lines += [
        f"{len(finished)} of {len(rows)} trials finished; base settings: "
        f"`{json.dumps(spec['train'], default=str)}`. R̄: the last mean episode return in "
        "training; ΔR̄: its change since the first update; ★: the best of its group by "
        f"{spec['select']['metric']} (grouped by {', '.join(spec['select']['group_by']) or '—'}).",
        "",
        "## Trials",
        "",
        "| trial | " + " | ".join(keys) + " | status | env steps | R̄ | ΔR̄ | C̄ (training) |",
        "|---|" + "---|" * len(keys) + "---|---:|---:|---:|---:|",
    ]
    for r in rows:
        mark = " ★" if r["id"] in best_ids else ""
        lines.append(
            f"| {r['id']}{mark} | "
            + " | ".join(str(r.get(k, "")) for k in keys)
            + f" | {r['status']} | {r['env_steps']} | {format_number(r['return'])} | "
            f"{format_number(r['return_change'])} | {format_number(r['custody'])} |"
        )
    lines += ["", "## Return by swept value", "", "| key | value | trials | mean R̄ | std R̄ |",
              "|---|---|---:|---:|---:|"]  # fmt: skip
    for key in keys:
        for value in dict.fromkeys(r.get(key) for r in finished):
            returns = [r["return"] for r in finished if r.get(key) == value and r["return"]]
            if returns:
                lines.append(f"| {key} | {value} | {len(returns)} | "
                             f"{format_number(float(np.mean(returns)))} | "
                             f"{format_number(float(np.std(returns)))} |")  # fmt: skip
    lines += ["", "## Validation", ""]
    if not validations:
        lines.append("No validation was run.")
    metrics = ("return", "custody_fraction_final", "mean_trace_pos_final_km2", "t_custody_0_7")
    for group, folder in validations.items():
        episodes = load_episodes(folder)
        lines += [f"### {group or 'all trials'}: trial {best[group].id}", "",
                  f"Paired Monte Carlo in [`{folder.relative_to(out)}`]"
                  f"({folder.relative_to(out)}/report.md): median [q25, q75].", "",
                  "| policy | episodes | " + " | ".join(metrics) + " |",
                  "|---|---:|" + "---:|" * len(metrics)]  # fmt: skip
        for policy in dict.fromkeys(e["policy"] for e in episodes):
            mine = [e for e in episodes if e["policy"] == policy]
            cells = [_quartiles([e.get(m) for e in mine], format_number) for m in metrics]
            name = "trained" if policy.startswith("sb3:") else policy
            lines.append(f"| {name} | {len(mine)} | " + " | ".join(cells) + " |")
        lines.append("")
    path = out / REPORT_FILE
    path.write_text("\n".join(lines) + "\n")
    return path


_STAT_COLUMNS = ("status", "env_steps", "return", "return_change", "custody")


def _quartiles(values: list[Any], fmt) -> str:
    data = [float(v) for v in values if v is not None]
    if not data:
        return "—"
    q25, q50, q75 = np.percentile(data, [25, 50, 75])
    return f"{fmt(float(q50))} [{fmt(float(q25))}, {fmt(float(q75))}]"
