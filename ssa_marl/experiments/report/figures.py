"""Figures of a comparison run: box plots per policy x scheme (in the style of the
dissertation's Fig. 4.5, its box plots of the final mean trace, and Fig. 6.11, of the custody
times) and time series over the episode (in the style of Fig. 6.7 and 6.10, the trace and the
custody fraction against time). matplotlib (the ``plot`` extra) is imported inside
:func:`make_figures`, which drives the Agg canvas directly, leaving pyplot's backend alone.
"""

from __future__ import annotations

import importlib
import warnings
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from ssa_marl.experiments.report.statistics import (
    METRICS,
    PRIMARY,
    Group,
    MetricInfo,
    _by_group,
    _episode_ids,
    _label,
    _number,
    _values,
    format_number,
)
from ssa_marl.experiments.rundir import load_timeseries, read_run_config

_DPI = 110
# tab10, so colours stay put whatever matplotlib's style
_COLOURS = (
    "#1f77b4",
    "#ff7f0e",
    "#2ca02c",
    "#d62728",
    "#9467bd",
    "#8c564b",
    "#e377c2",
    "#7f7f7f",
    "#bcbd22",
    "#17becf",
)


# --------------------------------------------------------------------------------------------
# Figures


def _custody_tracked(config: dict[str, Any], episodes: Sequence[dict[str, Any]]) -> bool:
    scenario = config.get("scenario")
    if isinstance(scenario, dict) and "custody_threshold_km2" in scenario:
        return scenario["custody_threshold_km2"] is not None
    return any(_number(e.get("custody_fraction_final")) is not None for e in episodes)


def _style(groups: Sequence[Group]) -> dict[Group, tuple[str, str, str]]:
    """(colour, line style, hatch) per group: colour by policy, line and hatch by scheme."""
    policies = list(dict.fromkeys(p for p, _ in groups))
    out = {}
    for policy, scheme in groups:
        colour = _COLOURS[policies.index(policy) % len(_COLOURS)]
        centralised = scheme != "decentralised"
        out[(policy, scheme)] = (colour, "--" if centralised else "-", "//" if centralised else "")
    return out


def _new_figure(nrows: int, ncols: int, size_in: tuple[float, float]) -> tuple[Any, Any]:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size_in, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, squeeze=False)
    return fig, axes.ravel()


def _save(fig: Any, path: Path) -> Path:
    fig.savefig(path, dpi=_DPI)
    return path


def _log_floor(arrays: Iterable[Any]) -> float:
    """Stand-in for values <= 0 on a log axis: a tenth of the smallest positive value."""
    import numpy as np

    positives = [a[a > 0] for a in (np.asarray(x, dtype=float) for x in arrays)]
    positives = [p for p in positives if p.size]
    if not positives:
        return 1e-6
    return float(min(p.min() for p in positives)) / 10.0


def _no_data(ax: Any, text: str = "no data") -> None:
    ax.text(0.5, 0.5, text, transform=ax.transAxes, ha="center", va="center", color="0.4")


def _box_panel(
    ax: Any,
    groups: Sequence[Group],
    data: Sequence[Sequence[float]],
    style: dict[Group, tuple[str, str, str]],
    *,
    ylabel: str,
    log: bool = False,
    notes: Sequence[str] | None = None,
) -> None:
    """Box plots in the style of Fig. 4.5: box Q1-Q3, whiskers 1.5 IQR, no fliers, medians."""
    import numpy as np

    arrays = [np.asarray(d, dtype=float) for d in data]
    positions = np.arange(1, len(groups) + 1)
    if log:
        floor = _log_floor(arrays)
        if any((a <= 0).any() for a in arrays):
            arrays = [np.maximum(a, floor) for a in arrays]
            ylabel += f"\n(values ≤ 0 shown at {format_number(floor)})"
    filled = [i for i, a in enumerate(arrays) if a.size]
    if filled:
        boxes = ax.boxplot(
            [arrays[i] for i in filled],
            positions=positions[filled],
            whis=1.5,
            showfliers=False,
            patch_artist=True,
            widths=0.6,
            medianprops={"color": "black", "linewidth": 1.5},
        )
        for patch, i in zip(boxes["boxes"], filled, strict=True):
            colour, _, hatch = style[groups[i]]
            patch.set(facecolor=colour, alpha=0.6, hatch=hatch, edgecolor="black")
        if log:
            ax.set_yscale("log")
    for i, a in enumerate(arrays):
        if not a.size:
            ax.text(
                positions[i],
                0.5,
                "no data",
                transform=ax.get_xaxis_transform(),
                ha="center",
                va="center",
                rotation=90,
                color="0.4",
            )
    if notes:
        lo, hi = ax.get_ylim()
        ax.set_ylim(lo, hi + 0.18 * (hi - lo))  # headroom for the notes
        for pos, note in zip(positions, notes, strict=True):
            if note:
                ax.text(
                    pos,
                    0.98,
                    note,
                    transform=ax.get_xaxis_transform(),
                    ha="center",
                    va="top",
                    fontsize=7,
                    color="0.25",
                )
    ax.set_xlim(0.4, len(groups) + 0.6)
    ticks = _short_labels(groups)
    ax.set_xticks(positions, [ticks[g] for g in groups], rotation=30, ha="right", fontsize=8)
    ax.set_ylabel(ylabel)
    ax.grid(axis="y", alpha=0.3)


def _legend_height(entries: int) -> float:
    """A figure's height (inches) that leaves its axes room beside a legend of ``entries``."""
    return max(4.2, 1.6 + 0.16 * entries)


TICK_CHARS = 48
"""The longest policy label in a figure (a longer one keeps its start and end)."""


def _short_labels(groups: Sequence[Group]) -> dict[Group, str]:
    """The groups' labels for ticks and legends: the directory that every path-like spec
    (``sb3:runs/a/b``) shares becomes ``…/``, and a label still longer than
    :data:`TICK_CHARS` keeps its start and end.

    Example:
        >>> labels = _short_labels([("greedy", "centralised"), ("sb3:runs/b/ar", "centralised"),
        ...                         ("sb3:runs/b/ppo?deterministic=false", "decentralised")])
        >>> for label in labels.values():
        ...     print(label)
        greedy (centralised)
        sb3:…/ar (centralised)
        sb3:…/ppo?deterministic=false (decentralised)
    """
    import os.path

    labels = {g: _label(g) for g in groups}
    paths = [text for text in labels.values() if "/" in text]
    # character by character, then cut back to the last "/": the shared directory
    common = os.path.commonprefix(paths) if len(paths) > 1 else ""  # noqa: RUF071
    common = common[: common.rfind("/") + 1]
    out = {}
    for group, text in labels.items():
        if common and text.startswith(common):
            head = common.split(":", 1)[0] + ":" if ":" in common else ""
            text = f"{head}…/{text[len(common) :]}"
        if len(text) > TICK_CHARS:
            half = (TICK_CHARS - 1) // 2
            text = text[:half] + "…" + text[-half:]
        out[group] = text
    return out


def _box_figure(
    path: Path,
    by_group: dict[Group, list[dict[str, Any]]],
    metrics: Sequence[str],
    *,
    title: str,
    log: bool = False,
    ylim: tuple[float, float] | None = None,
    never_notes: bool = False,
) -> Path:
    groups = list(by_group)
    style = _style(groups)
    width = max(4.0, 1.0 + 0.7 * len(groups)) * len(metrics) ** 0.8
    longest = max((len(t) for t in _short_labels(groups).values()), default=0)
    height = 4.2 + 0.04 * max(0, longest - 20)  # the rotated labels take their own room
    fig, axes = _new_figure(1, len(metrics), (min(width, 16.0), height))
    for ax, metric in zip(axes, metrics, strict=True):
        info = METRICS.get(metric, MetricInfo(metric, metric))
        data = [_values(by_group[g], metric) for g in groups]
        notes = None
        if never_notes:
            notes = [
                f"never\n{len(by_group[g]) - len(d)}/{len(by_group[g])}"
                for g, d in zip(groups, data, strict=True)
            ]
        _box_panel(ax, groups, data, style, ylabel=info.plot_label, log=log, notes=notes)
        if ylim is not None and any(data):
            ax.set_ylim(*ylim)
    fig.suptitle(title, fontsize=10)
    return _save(fig, path)


def _time_axis_label(config: dict[str, Any]) -> str:
    scenario = config.get("scenario")
    if not isinstance(scenario, dict):
        scenario = {}
    dt = _number(scenario.get("time_step_s"))
    return f"time step k (dt = {format_number(dt)} s)" if dt is not None else "time step k"


def _trace_figure(
    path: Path,
    series: dict[Group, dict[str, Any]],
    style: dict[Group, tuple[str, str, str]],
    config: dict[str, Any],
) -> Path:
    import numpy as np

    panels = (
        ("mean_trace_pos_km2", r"mean over targets of tr($P_\mathrm{pos}$), km² (Eq. 3.4)"),
        ("median_trace_pos_km2", r"median over targets of tr($P_\mathrm{pos}$), km²"),
    )
    names = _short_labels(list(series))
    fig, axes = _new_figure(1, 2, (11.0, _legend_height(len(series))))
    for ax, (key, ylabel) in zip(axes, panels, strict=True):
        curves = {g: s[key] for g, s in series.items() if key in s}
        if not curves:
            _no_data(ax, "no time series")
            ax.set_ylabel(ylabel)
            continue
        bands = {g: _quantile_band(a) for g, a in curves.items()}
        floor = _log_floor(b.ravel() for b in bands.values())
        clipped = any((np.nan_to_num(b, nan=1.0) <= 0).any() for b in bands.values())
        for group, (q25, q50, q75) in bands.items():
            colour, line, _ = style[group]
            steps = np.arange(q50.size)
            ax.fill_between(
                steps,
                np.maximum(q25, floor),
                np.maximum(q75, floor),
                color=colour,
                alpha=0.18,
                linewidth=0,
            )
            ax.plot(
                steps,
                np.maximum(q50, floor),
                color=colour,
                linestyle=line,
                linewidth=1.4,
                label=f"{names[group]}, n={curves[group].shape[0]}",
            )
        ax.set_yscale("log")
        if clipped:
            ylabel += f"\n(values ≤ 0 shown at {format_number(floor)})"
        ax.set_ylabel(ylabel)
        ax.set_xlabel(_time_axis_label(config))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle("Catalogue uncertainty: median over episodes, band = IQR (25-75 %)", fontsize=10)
    return _save(fig, path)


def _quantile_band(a: Any) -> Any:
    """[3, L] array of the 25th, 50th and 75th percentiles over episodes (rows) of ``a``."""
    import numpy as np

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN steps stay NaN
        return np.nanpercentile(a, [25.0, 50.0, 75.0], axis=0)


def _custody_figure(
    path: Path,
    series: dict[Group, dict[str, Any]],
    style: dict[Group, tuple[str, str, str]],
    config: dict[str, Any],
) -> Path:
    import numpy as np

    names = _short_labels(list(series))
    fig, axes = _new_figure(1, 1, (7.5, _legend_height(len(series))))
    ax = axes[0]
    curves = {g: s["custody_fraction"] for g, s in series.items() if "custody_fraction" in s}
    if not curves:
        _no_data(ax, "no time series")
    for group, a in curves.items():
        colour, line, _ = style[group]
        q25, _, q75 = _quantile_band(a)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            mean = np.nanmean(a, axis=0)
        steps = np.arange(mean.size)
        ax.fill_between(steps, q25, q75, color=colour, alpha=0.18, linewidth=0)
        ax.plot(
            steps,
            mean,
            color=colour,
            linestyle=line,
            linewidth=1.4,
            label=f"{names[group]}, n={a.shape[0]}",
        )
    for level in (0.9, 0.7):
        ax.axhline(level, color="0.5", linewidth=0.8, linestyle=":")
    ax.set_ylim(-0.03, 1.03)
    ax.set_xlabel(_time_axis_label(config))
    ax.set_ylabel(r"custody fraction $C(t)$ (Eq. 5.26)")
    ax.grid(alpha=0.3)
    if curves:
        ax.legend(fontsize=7)
    ax.set_title(r"$\bar{C}(t)$: mean over episodes (Eq. 5.27), band = IQR (25-75 %)", fontsize=10)
    return _save(fig, path)


def make_figures(
    out_dir: str | Path,
    episodes: Sequence[dict[str, Any]],
    config: dict[str, Any] | None = None,
) -> list[Path]:
    """Write the report's PNG figures to ``DIR/figures/``.

    * ``final_mean_trace_box.png``: the final mean trace P̄(T) per policy x scheme, log axis
      (in the style of Fig. 4.5);
    * ``action_fractions_box.png``: the null-action, wasted-opportunity and
      failed-observation fractions F_na, F_wo and F_fo;
    * ``trace_timeseries.png``: mean and median over targets of tr(P_pos) vs step, median
      over episodes with the IQR shaded, log axis;
    * ``custody_timeseries.png``: C̄(t), the custody fraction's mean over episodes
      (Eq. 5.27), with the IQR band, and ``custody_time_box.png``: the steps t_0.9 and t_0.7
      until custody falls to 0.9 and 0.7 (in the style of Fig. 6.11; each box notes how many
      episodes never fell to the threshold) - both only when the scenario tracks custody.

    Degenerate data (no values, one episode, all equal, zeros on a log axis, which are drawn
    at a small positive value named in the axis label) gives sparse figures, not errors.

    Args:
        out_dir: the run directory ``DIR`` (its time series are read from
            ``DIR/timeseries/``).
        episodes: the episode records (``episodes.jsonl``); only their episodes' time series
            are drawn.
        config: the run configuration (``config.yaml``: its scenario tells whether custody is
            tracked and the time step); ``None`` reads ``DIR/config.yaml``.

    Returns:
        The paths of the figures written, in the order above.

    Raises:
        ImportError: matplotlib is not installed (the ``plot`` extra).

    Example:
        >>> import tempfile
        >>> from ssa_marl.experiments import run_episode
        >>> from ssa_marl.experiments.rundir import EpisodeWriter, read_episodes
        >>> from ssa_marl.scenario import load_scenario
        >>> scenario = load_scenario("environment_encoding_study_corrected",
        ...                          {"targets.count": 4, "horizon_steps": 5})
        >>> out = tempfile.mkdtemp()
        >>> with EpisodeWriter(out) as writer:
        ...     for k in range(2):
        ...         metrics, series = run_episode(scenario, "greedy", "decentralised", k)
        ...         writer.write("greedy", "decentralised", k, k, metrics, series)
        >>> episodes, _ = read_episodes(out)
        >>> [p.name for p in make_figures(out, episodes, {"scenario": scenario.to_dict()})]
        ['final_mean_trace_box.png', 'action_fractions_box.png', 'trace_timeseries.png',
         'custody_timeseries.png', 'custody_time_box.png']
    """
    try:
        importlib.import_module("matplotlib")
    except ImportError as exc:  # pragma: no cover - depends on the installed extras
        raise ImportError("report figures need matplotlib: pip install 'ssa-marl[plot]'") from exc

    out_dir = Path(out_dir)
    if config is None:
        config = read_run_config(out_dir)
    fig_dir = out_dir / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    by_group = _by_group(episodes)
    style = _style(list(by_group))
    paths = [
        _box_figure(
            fig_dir / "final_mean_trace_box.png",
            by_group,
            [PRIMARY],
            title=r"Final mean trace $\bar{P}(T)$ (lower is better)",
            log=True,
        ),
        _box_figure(
            fig_dir / "action_fractions_box.png",
            by_group,
            ["null_action_fraction", "wasted_opportunity_fraction", "failed_observation_fraction"],
            title="Action fractions per episode",
            ylim=(-0.03, 1.03),
        ),
    ]
    # only episodes with a record: a killed run may leave the series of an unrecorded one
    series = {g: load_timeseries(out_dir, *g, _episode_ids(by_group[g]) or None) for g in by_group}
    paths.append(_trace_figure(fig_dir / "trace_timeseries.png", series, style, config))
    if _custody_tracked(config, episodes):
        paths.append(_custody_figure(fig_dir / "custody_timeseries.png", series, style, config))
        paths.append(
            _box_figure(
                fig_dir / "custody_time_box.png",
                by_group,
                ["t_custody_0_9", "t_custody_0_7"],
                title="Steps until the custody fraction falls to C (greater is better)",
                never_notes=True,
            )
        )
    return paths
