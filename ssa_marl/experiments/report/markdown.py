"""``report.md`` of a comparison run: run description, results table, figures and a reading
generated from the data; :func:`write_report` writes it with ``summary.csv`` and the figures.
"""

from __future__ import annotations

import math
import shlex
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ssa_marl.experiments.report.figures import _custody_tracked, make_figures
from ssa_marl.experiments.report.statistics import (
    CUSTODY_METRICS,
    KEY_METRICS,
    METRICS,
    PRIMARY,
    Group,
    _by_group,
    _label,
    _metric_keys,
    _number,
    _values,
    format_number,
    summarise,
    write_summary_csv,
)
from ssa_marl.experiments.rundir import read_episodes, read_run_config
from ssa_marl.types import SCHEMES

# --------------------------------------------------------------------------------------------
# Report


def _get(mapping: Any, dotted: str) -> Any:
    for part in dotted.split("."):
        if not isinstance(mapping, dict):
            return None
        mapping = mapping.get(part)
    return mapping


def _schemes_of(config: dict[str, Any]) -> list[str]:
    schemes = config.get("schemes")
    if isinstance(schemes, list) and all(isinstance(s, str) for s in schemes):
        return schemes
    scheme = config.get("scheme")
    if scheme == "both":
        return list(SCHEMES)
    return [scheme] if isinstance(scheme, str) else []


def _md(text: str) -> str:
    """Escape a table cell."""
    return str(text).replace("|", r"\|").replace("\n", " ")


def _code(text: str) -> str:
    fence = "``" if "`" in text else "`"
    return f"{fence}{text}{fence}" if fence == "`" else f"{fence} {text} {fence}"


def _run_section(
    config: dict[str, Any], by_group: dict[Group, list[dict[str, Any]]], skipped: int
) -> list[str]:
    scenario = config.get("scenario")
    if not isinstance(scenario, dict):
        scenario = {}
    command = config.get("command")
    if isinstance(command, (list, tuple)):
        command = shlex.join(str(c) for c in command)
    sites = _get(scenario, "sensors.sites")
    n_targets = _get(scenario, "targets.count")
    rho = scenario.get("custody_threshold_km2")

    def show(x: Any) -> str:  # configuration values in full
        return "?" if x is None else (f"{x:g}" if _number(x) is not None else str(x))

    def count(x: Any, noun: str) -> str:
        return f"{show(x)} {noun}" + ("" if x == 1 else "s")

    custody = f"rho = {show(rho)} km² (Eq. 5.1)" if rho is not None else "not tracked"
    policies = config.get("policies") or list(dict.fromkeys(p for p, _ in by_group))
    schemes = _schemes_of(config) or list(dict.fromkeys(s for _, s in by_group))
    lines = [
        "## Run",
        "",
        f"- Command: {_code(str(command)) if command else '?'}",
        f"- Scenario: `{scenario.get('name', '?')}`: N = {count(n_targets, 'target')}, "
        f"M = {count(len(sites) if isinstance(sites, list) else None, 'sensor')}, "
        f"T = {count(scenario.get('horizon_steps'), 'step')}, "
        f"dt = {show(scenario.get('time_step_s'))} s, "
        f"filter.square_root = {show(_get(scenario, 'filter.square_root'))}, custody {custody}",
        f"- Policies: {', '.join(map(str, policies)) or '?'}",
        f"- Schemes: {', '.join(schemes) or '?'}",
        f"- Episodes: {show(config.get('episodes'))} per policy x scheme, "
        f"seed {show(config.get('seed'))}",
    ]
    left_out = config.get("left_out_element_sets")
    if left_out:
        lines.append(
            f"- Left out of the catalogue ({len(left_out)}: SGP4 cannot propagate them over "
            f"the horizon): {'; '.join(map(str, left_out[:10]))}"
            + (f"; and {len(left_out) - 10} more (config.yaml)" if len(left_out) > 10 else "")
        )
    if skipped:
        lines.append(f"- Skipped {skipped} unreadable line(s) of episodes.jsonl")
    requested = _number(config.get("episodes"))
    expected = [(str(p), s) for p in policies for s in schemes]
    rows = list(dict.fromkeys([*expected, *by_group]))
    unsupported = {tuple(pair) for pair in config.get("unsupported") or []}
    lines += ["", "| policy | scheme | episodes completed |", "|---|---|---|"]
    for group in rows:
        records = by_group.get(group, [])
        done = len({r.get("episode", i) for i, r in enumerate(records)})
        total = f" of {int(requested)}" if requested is not None else ""
        cell = (
            "n/a (centralised only)" if group in unsupported and not records else f"{done}{total}"
        )
        lines.append(f"| {_md(group[0])} | {_md(group[1])} | {cell} |")
    return lines


def _results_section(
    episodes: Sequence[dict[str, Any]],
    by_group: dict[Group, list[dict[str, Any]]],
    stats: dict[tuple[str, str, str], dict[str, Any]],
    custody: bool,
) -> list[str]:
    present = {k for k in _metric_keys(episodes)  # a metric of a model the scenario lacks: None
               if any(e.get(k) is not None for e in episodes)}  # fmt: skip
    columns = [m for m in KEY_METRICS if m in present and (custody or m not in CUSTODY_METRICS)]
    lines = ["## Results", ""]
    if not columns:
        return [*lines, "No metric values were recorded."]
    table = {}
    for group, records in by_group.items():
        cells = []
        for metric in columns:
            key = (*group, metric)  # (a star inside the brackets reads as 3.11 syntax to mypy)
            row = stats[key]
            cell = "n/a"
            if row["n"]:
                cell = (
                    f"{format_number(row['median'])} "
                    f"[{format_number(row['q25'])}, {format_number(row['q75'])}]"
                )
            never = len(records) - row["n"]
            if metric.startswith("t_custody") and never:
                cell = f"never in {never}" if not row["n"] else f"{cell}; never in {never}"
            cells.append(cell)
        table[group] = cells
    # A column the same for every policy says nothing about them: a note instead.
    constant = [] if len(table) < 2 else [
        i for i in range(len(columns)) if len({cells[i] for cells in table.values()}) == 1
    ]  # fmt: skip
    shown = [i for i in range(len(columns)) if i not in constant] or list(range(len(columns)))
    lines += [
        "Median [25 %, 75 %] over episodes (numpy linear-interpolation percentiles).",
        "",
        "| policy (scheme) | " + " | ".join(_metric_link(columns[i]) for i in shown) + " |",
        "|---|" + "---|" * len(shown),
    ]
    for group, cells in table.items():
        lines.append(f"| {_md(_label(group))} | " + " | ".join(cells[i] for i in shown) + " |")
    lines += [""]
    if constant and len(shown) < len(columns):
        first = next(iter(table.values()))
        lines += ["The same for every policy and scheme: " + ", ".join(
            f"{_metric_link(columns[i])} {first[i]}" for i in constant) + ".", ""]  # fmt: skip
    lines += [  # each column's definition, the target of its header's link
        f'- <a id="{_anchor(m)}"></a>{METRICS[m].symbol}: {METRICS[m].description}'
        + (f", {METRICS[m].unit}" if METRICS[m].unit else "")
        + (f" ({METRICS[m].equation})" if METRICS[m].equation else "")
        for m in columns
    ]
    if custody and any(m.startswith("t_custody") for m in columns):
        lines.append(
            "- t_x cells are over the episodes that fell to C = x; 'never in k': k episodes "
            "stayed above x for the whole episode."
        )
    return lines


def _anchor(metric: str) -> str:
    """The id of a metric's definition in the report."""
    return f"metric-{metric}"


def _metric_link(metric: str) -> str:
    """A results column's header: the metric's symbol, linked to its definition below."""
    return f"[{METRICS[metric].symbol}](#{_anchor(metric)})"


def _times(ratio: float) -> str:
    """A ratio to 3 significant figures, trailing zeros kept (``"1.17 times"``); one more
    where three would read 1.00 for a ratio that is not 1 (``"1.003 times"``)."""
    text = f"{ratio:#.3g}".rstrip(".")
    if text == "1.00" and ratio != 1.0:
        text = f"{ratio:#.4g}"
    return text + " times"


def _tied(a: float, b: float) -> bool:
    """Whether two medians read the same as the report writes them (three significant
    figures): a tie, said as one."""
    return format_number(a) == format_number(b)


DIVERGED_KM2 = 1.0e10
"""Median P̄(T) above which the report warns that the catalogue diverged (sigma > 50,000 km)."""


def _reading_section(
    config: dict[str, Any],
    by_group: dict[Group, list[dict[str, Any]]],
    stats: dict[tuple[str, str, str], dict[str, Any]],
    custody: bool,
) -> list[str]:
    lines = ["## Reading", ""]
    unit = METRICS[PRIMARY].unit
    rows = {g: stats.get((*g, PRIMARY)) for g in by_group}
    medians = {g: row["median"] for g, row in rows.items() if row and row["median"] is not None}
    if not medians:
        return [*lines, "No episode recorded a final mean trace P̄(T), so there is nothing to rank."]
    sentences = []
    missing = [g for g in by_group if g not in medians]
    ranked = sorted(medians, key=lambda g: medians[g])  # stable: ties keep table order
    best_value = medians[ranked[0]]
    best = [g for g in ranked if medians[g] == best_value]
    others = [g for g in ranked if medians[g] != best_value]
    best_names = " and ".join(_label(g) for g in best)
    if len(medians) == 1:
        sentences.append(
            f"Only {best_names} has final mean trace values: median P̄(T) = "
            f"{format_number(best_value)} {unit}."
        )
    elif not others:
        sentences.append(
            f"All {len(best)} policy x scheme combinations have the same median P̄(T), "
            f"{format_number(best_value)} {unit}."
        )
    else:
        verb = "has" if len(best) == 1 else "share"
        text = f"{best_names} {verb} the lowest median P̄(T), {format_number(best_value)} {unit}"
        nxt, worst = others[0], others[-1]

        def compare(group: Group, role: str) -> str:
            value = f"{format_number(medians[group])} {unit}"
            if _tied(medians[group], best_value):
                return (
                    f"{role}, {_label(group)}, ties with it to three significant figures ({value})"
                )
            if best_value <= 0:
                return f"{role}, {_label(group)}, has {value}"
            ratio = _times(medians[group] / best_value)
            return f"{role}, {_label(group)}, has {ratio} as much ({value})"

        if nxt == worst:
            text += f"; the {compare(nxt, 'other')}."
        else:
            text += f"; the {compare(nxt, 'next lowest')} and the {compare(worst, 'highest')}."
        if best_value <= 0:
            text += " (Ratios are undefined because the lowest median is 0.)"
        sentences.append(text)
    if missing:
        sentences.append("No P̄(T) values for " + ", ".join(_label(g) for g in missing) + ".")

    for policy in dict.fromkeys(p for p, _ in by_group):
        dec, cen = medians.get((policy, "decentralised")), medians.get((policy, "centralised"))
        if dec is None or cen is None:
            continue
        if _tied(cen, dec):
            exactly = "" if cen == dec else " to three significant figures"
            sentences.append(
                f"For {policy}, the two schemes tie{exactly}: median P̄(T) "
                f"{format_number(cen)} {unit} in both."
            )
        elif dec > 0:
            word = "lower" if cen < dec else "higher"
            sentences.append(
                f"For {policy}, the centralised median P̄(T) is {_times(cen / dec)} the "
                f"decentralised one ({format_number(cen)} vs {format_number(dec)} {unit}; "
                f"centralised {word})."
            )
        else:
            sentences.append(
                f"For {policy}, the decentralised median P̄(T) is 0 and the centralised one "
                f"{format_number(cen)} {unit}, so their ratio is undefined."
            )

    if custody:
        sentences.extend(_custody_sentences(config, by_group))
    lines.append(" ".join(sentences))

    diverged = [g for g in ranked if medians[g] > DIVERGED_KM2]
    if diverged:
        lines += [
            "",
            f"**Warning: the catalogue diverged** for {', '.join(_label(g) for g in diverged)}: "
            f"a median P̄(T) above {format_number(DIVERGED_KM2)} {unit} means position sigmas "
            "larger than the orbits themselves, so the estimates no longer locate the targets "
            "and the trace is not a meaningful performance measure. With the dissertation's "
            "filter parameters this is what a correct filter does; see docs/reproduction.md "
            "and the `*_corrected` scenarios, or `filter.square_root: dissertation`.",
        ]

    paired = _paired_sentences(ranked[0], by_group)
    if paired:
        lines += [
            "",
            "Paired by episode (episode k of every policy starts from the same initial "
            f"conditions), each policy x scheme against {_label(ranked[0])}, the lowest median, "
            "and against greedy in its scheme (a lower P̄(T) wins):",
            "",
            *[f"- {s}" for s in paired],
        ]
    return lines


def _custody_sentences(
    config: dict[str, Any], by_group: dict[Group, list[dict[str, Any]]]
) -> list[str]:
    """Who keeps custody longest by median t_0.9, never-reached episodes counted as longest."""
    import numpy as np

    metric = "t_custody_0_9"
    if not any(metric in r for records in by_group.values() for r in records):
        return []
    horizon = _number(_get(config, "scenario.horizon_steps"))
    censored = {}
    for group, records in by_group.items():
        values = _values(records, metric)
        never = len(records) - len(values)
        censored[group] = (float(np.median([*values, *[math.inf] * never])), never, len(records))
    ranked = sorted(censored, key=lambda g: -censored[g][0])

    def describe(group: Group, note: bool = True) -> str:
        median, never, total = censored[group]
        if math.isinf(median):
            bound = f"T = {format_number(horizon)}" if horizon is not None else "the horizon"
            text = f"more than {bound} steps"
        else:
            text = f"{format_number(median)} steps"
        if note and never:
            text += f" ({never} of {total} episodes never fell to C = 0.9)"
        return text

    top = censored[ranked[0]][0]
    leaders = [g for g in ranked if censored[g][0] == top]
    rest = [g for g in ranked if g not in leaders]
    if len(ranked) == 1:
        text = f"{_label(ranked[0])} has a median t_0.9 of {describe(ranked[0])}"
    elif not rest:
        common = describe(ranked[0], note=False)
        text = f"All policy x scheme combinations have the same median t_0.9, {common}"
    else:
        names = " and ".join(_label(g) for g in leaders)
        text = f"Custody is kept longest by {names}: median t_0.9 = {describe(leaders[0])}"
        text += f", against {describe(rest[0])} for the next, {_label(rest[0])}"
    if any(censored[g][1] for g in ranked):
        text += " (episodes that never fell to 0.9 count as longer than any that did)"
    return [text + "."]


def _keyed(records: list[dict[str, Any]]) -> dict[int, tuple[float, Any]]:
    """``{episode: (P̄(T), seed)}`` of one group's records with a value."""
    out = {}
    for r in records:
        value, episode = _number(r.get(PRIMARY)), r.get("episode")
        if value is not None and isinstance(episode, int) and not isinstance(episode, bool):
            out[episode] = (value, r.get("seed"))
    return out


def _wins_section(by_group: dict[Group, list[dict[str, Any]]]) -> list[str]:
    """The paired wins of every policy x scheme against every other: row beat column (a lower
    P̄(T)) in k of n paired episodes."""
    groups = [g for g in by_group if _keyed(by_group[g])]
    if len(groups) < 2:
        return []
    keyed = {g: _keyed(by_group[g]) for g in groups}
    lines = ["## Paired wins", "",
             "Episodes in which the row's P̄(T) was lower than the column's, of the paired "
             "episodes (same seed) both finished.", "",
             "| beat → | " + " | ".join(_label(g) for g in groups) + " |",
             "|---|" + "---|" * len(groups)]  # fmt: skip
    for row in groups:
        cells = []
        for column in groups:
            if row == column:
                cells.append("")
                continue
            shared = [k for k in set(keyed[row]) & set(keyed[column])
                      if keyed[row][k][1] == keyed[column][k][1]]  # fmt: skip
            wins = sum(keyed[row][k][0] < keyed[column][k][0] for k in shared)
            cells.append(f"{wins} of {len(shared)}" if shared else "n/a")
        lines.append(f"| {_label(row)} | " + " | ".join(cells) + " |")
    return [*lines, ""]


def _paired(ours: dict[int, tuple[float, Any]], theirs: dict[int, tuple[float, Any]]):
    """``(wins, losses, ties, mismatched)`` of ``ours`` against ``theirs`` over the episodes both
    finished from the same seed (a lower P̄(T) wins); ``mismatched``: shared episodes of
    different seeds, not paired."""
    shared = sorted(set(ours) & set(theirs))
    mismatched = [k for k in shared if ours[k][1] is not None and theirs[k][1] is not None
                  and ours[k][1] != theirs[k][1]]  # fmt: skip
    paired = [k for k in shared if k not in mismatched]
    wins = sum(ours[k][0] < theirs[k][0] for k in paired)
    ties = sum(ours[k][0] == theirs[k][0] for k in paired)
    return wins, len(paired) - wins - ties, ties, len(mismatched)


def _pair_text(group: Group, other: Group, counts: tuple[int, int, int, int]) -> str:
    wins, losses, ties, mismatched = counts
    if wins + losses + ties == 0:
        text = f"{_label(group)} and {_label(other)} have no paired episodes with P̄(T)"
    else:
        text = (f"{_label(group)} beat {_label(other)} in {wins} of {wins + losses + ties} paired "
                f"episodes and lost {losses}")  # fmt: skip
        if ties:
            text += f" (tied in {ties})"
    if mismatched:
        text += f"; {mismatched} episode(s) with different seeds were not paired"
    return text


def _paired_sentences(best: Group, by_group: dict[Group, list[dict[str, Any]]]) -> list[str]:
    """Each group's paired record against ``best`` and against greedy in its scheme: the wins
    of a policy that loses on the median but wins most episodes are named, not hidden."""
    keyed = {g: _keyed(records) for g, records in by_group.items()}
    sentences = []
    for group in [best, *[g for g in by_group if g != best]]:
        parts = []
        if group != best:
            counts = _paired(keyed[group], keyed[best])
            parts.append(_pair_text(group, best, counts))
            if counts[0] > counts[1]:
                parts.append(
                    f"it wins most paired episodes against {_label(best)} despite the higher median"
                )
        greedy = ("greedy", group[1])
        if greedy in by_group and greedy not in (group, best):
            counts = _paired(keyed[group], keyed[greedy])
            text = _pair_text(group, greedy, counts)
            parts.append(
                text if group == best else text.replace(f"{_label(group)} beat", "it beat", 1)
            )
        if parts:
            sentences.append("; ".join(parts) + ".")
    return sentences


_FIGURE_CAPTIONS = {
    "final_mean_trace_box.png": "Final mean trace P̄(T) per policy x scheme (cf. Fig. 4.5; "
    "box: quartiles, whiskers: 1.5 IQR, outliers hidden).",
    "action_fractions_box.png": "Null-action, wasted-opportunity and failed-observation "
    "fractions per episode.",
    "trace_timeseries.png": "Mean and median over targets of tr(P_pos) vs time step: median "
    "over episodes, IQR shaded (cf. Fig. 6.7).",
    "custody_timeseries.png": "Custody fraction: mean over episodes C̄(t) (Eq. 5.27), IQR "
    "shaded (cf. Fig. 6.10).",
    "custody_time_box.png": "Steps until the custody fraction falls to 0.9 and 0.7 (cf. Fig. "
    "6.11; greater is better; 'never' counts episodes that stayed above the threshold).",
}


def write_report(out_dir: str | Path) -> Path:
    """Write the report of a comparison run: ``DIR/summary.csv``, ``DIR/figures/*.png`` and
    ``DIR/report.md``.

    It reads ``DIR/config.yaml`` (the command, scenario, policies, schemes, episodes and
    seed) and ``DIR/episodes.jsonl`` (one record per finished episode; lines that are not a
    record are skipped and counted in the report). ``report.md`` holds the run description
    with the episodes completed per policy x scheme, the results table (median and
    quartiles of the key metrics), the figures and a reading generated from the data: the
    ranking by median final mean trace P̄(T), centralised against decentralised, custody,
    a warning when the catalogue diverged, and paired episode-by-episode wins. Without
    matplotlib the figures are skipped with a warning and the report says so.

    Args:
        out_dir: the run directory ``DIR`` of ``ssa-marl compare``.

    Returns:
        The path of ``DIR/report.md``.

    Raises:
        FileNotFoundError: ``DIR/episodes.jsonl`` does not exist.

    Example:
        >>> import tempfile
        >>> from ssa_marl.experiments import run_episode
        >>> from ssa_marl.experiments.rundir import EpisodeWriter, write_config
        >>> from ssa_marl.scenario import load_scenario
        >>> scenario = load_scenario("environment_encoding_study_corrected",
        ...                          {"targets.count": 4, "horizon_steps": 5})
        >>> out = tempfile.mkdtemp()
        >>> _ = write_config(out, {"scenario": scenario.to_dict(), "seed": 0, "episodes": 1,
        ...                        "policies": ["greedy"], "schemes": ["centralised"]})
        >>> with EpisodeWriter(out) as writer:
        ...     metrics, series = run_episode(scenario, "greedy", "centralised", 0)
        ...     writer.write("greedy", "centralised", 0, 0, metrics, series)
        >>> report = write_report(out)
        >>> report.read_text().splitlines()[0]
        '# Comparison report: environment_encoding_study_corrected'
        >>> sorted(p.name for p in Path(out).iterdir())
        ['config.yaml', 'episodes.jsonl', 'figures', 'report.md', 'summary.csv', 'timeseries']
    """
    out_dir = Path(out_dir)
    config = read_run_config(out_dir)
    episodes, skipped = read_episodes(out_dir)
    rows = summarise(episodes)
    write_summary_csv(rows, out_dir / "summary.csv")
    stats = {(r["policy"], r["scheme"], r["metric"]): r for r in rows}
    by_group = _by_group(episodes)
    custody = _custody_tracked(config, episodes)
    try:
        figures = make_figures(out_dir, episodes, config)
        figure_note = ""
    except ImportError as exc:  # pragma: no cover - depends on the installed extras
        warnings.warn(f"figures skipped: {exc}", RuntimeWarning, stacklevel=2)
        figures, figure_note = [], f"Figures skipped: {exc}."

    name = _get(config, "scenario.name") or out_dir.name
    lines = [f"# Comparison report: {name}", ""]
    lines += _run_section(config, by_group, skipped)
    lines += ["", *_results_section(episodes, by_group, stats, custody)]
    lines += ["", "Full statistics of every metric: [summary.csv](summary.csv).", ""]
    lines += ["## Figures", ""]
    if figure_note:
        lines += [figure_note, ""]
    for path in figures:
        caption = _FIGURE_CAPTIONS.get(path.name, path.stem)
        lines += [f"![{path.stem}](figures/{path.name})", "", caption, ""]
    lines += _reading_section(config, by_group, stats, custody)
    lines += ["", *_wins_section(by_group)]
    report = out_dir / "report.md"
    report.write_text("\n".join(lines).rstrip() + "\n", encoding="utf-8")
    return report
