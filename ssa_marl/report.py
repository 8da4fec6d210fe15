"""Reports of comparison runs: summary table, figures and a Markdown report.

A comparison run (``ssa-marl compare``) leaves a directory ``DIR`` holding

* ``config.yaml``: ``command`` (argv), ``scenario`` (the resolved scenario mapping),
  ``policies``, ``scheme`` (``decentralised`` | ``centralised`` | ``both``), ``episodes``,
  ``seed``;
* ``episodes.jsonl``: one JSON object per (policy, scheme, episode) with the metric values
  (numbers, or null when undefined);
* ``timeseries/<policy>__<scheme>/episode_<k:05d>.npz``: per-step arrays ``step`` (T+1),
  ``mean_trace_pos_km2`` (T+1), ``median_trace_pos_km2`` (T+1), ``custody_fraction`` (T+1)
  and ``reward`` (T).

:func:`write_report` turns it into ``DIR/summary.csv`` (:func:`summarise`,
:func:`write_summary_csv`), ``DIR/figures/*.png`` (:func:`make_figures`: box plots in the
style of the dissertation's Fig. 4.5 and 6.11, time series in the style of Fig. 6.7/6.10) and
``DIR/report.md`` (run description, results table, figures and a reading generated from the
data). The metric names and the equations that define them are in :data:`METRICS`.

Statistics are taken over the non-null, finite values of a metric: quartiles and medians are
``numpy.percentile`` with its default linear interpolation, ``std`` is the population standard
deviation (``ddof=0``, numpy's default). A statistic of no values is ``None``.

>>> format_number(3314.2), format_number(0.25), format_number(None)
('3.31e+03', '0.25', 'n/a')

numpy is the only numerical dependency; matplotlib (the ``plot`` extra) is imported inside
:func:`make_figures` and drives the Agg canvas directly, leaving pyplot's backend alone.
"""

from __future__ import annotations

import csv
import json
import math
import re
import shlex
import warnings
import zlib
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

# --------------------------------------------------------------------------------------------
# Metric table


@dataclass(frozen=True)
class MetricInfo:
    """How a metric is named in tables and figures, and where the dissertation defines it."""

    symbol: str  # short Markdown/CSV name, e.g. "F_na"
    description: str  # one line, lower case
    unit: str = ""  # e.g. "km²", "steps"
    equation: str = ""  # e.g. "Eq. 3.14"
    tex: str = ""  # matplotlib mathtext symbol for axis labels; defaults to symbol

    @property
    def label(self) -> str:
        """``"symbol, unit (equation)"``, e.g. ``"P̄(T) mean, km² (Eq. 3.4)"``."""
        return self._label(self.symbol)

    @property
    def plot_label(self) -> str:
        """:attr:`label` with the mathtext symbol, for axis labels."""
        return self._label(self.tex or self.symbol)

    def _label(self, symbol: str) -> str:
        text = f"{symbol}, {self.unit}" if self.unit else symbol
        return f"{text} ({self.equation})" if self.equation else text


METRICS: dict[str, MetricInfo] = {
    "mean_trace_pos_final_km2": MetricInfo(
        "P̄(T) mean",
        "mean over targets of tr(P_pos) at the final step",
        "km²",
        "Eq. 3.4",
        r"$\bar{P}(T)$ mean",
    ),
    "median_trace_pos_final_km2": MetricInfo(
        "P̄(T) median",
        "median over targets of tr(P_pos) at the final step",
        "km²",
        "cf. Eq. 5.21",
        r"$\bar{P}(T)$ median",
    ),
    "mean_trace_pos_avg_km2": MetricInfo(
        "P̄ time mean",
        "time average of the mean over targets of tr(P_pos)",
        "km²",
        "Eq. 3.4",
        r"$\langle\bar{P}\rangle_t$",
    ),
    "null_action_fraction": MetricInfo(
        "F_na", "null-action fraction", "", "Eq. 3.14", r"$F_\mathrm{na}$"
    ),
    "invalid_action_fraction": MetricInfo(
        "F_ia", "invalid-action fraction", "", "Eq. 3.15", r"$F_\mathrm{ia}$"
    ),
    "wasted_opportunity_fraction": MetricInfo(
        "F_wo", "wasted-opportunity fraction", "", "Eq. 3.17", r"$F_\mathrm{wo}$"
    ),
    "failed_observation_fraction": MetricInfo(
        "F_fo", "failed-observation fraction", "", "Eq. 5.30", r"$F_\mathrm{fo}$"
    ),
    "nontrivial_opportunities": MetricInfo(
        "N_nt", "number of non-trivial tasking opportunities", "", "Eq. 3.16", r"$N_\mathrm{nt}$"
    ),
    "nontrivial_opportunity_fraction": MetricInfo(
        "F_nt", "non-trivial opportunity fraction", "", "Eq. 5.31", r"$F_\mathrm{nt}$"
    ),
    "custody_fraction_final": MetricInfo(
        "C(T)", "custody fraction at the final step", "", "Eq. 5.26", r"$C(T)$"
    ),
    "t_custody_0_9": MetricInfo(
        "t_0.9", "steps until the custody fraction falls to 0.9", "steps", "Eq. 5.33", r"$t_{0.9}$"
    ),
    "t_custody_0_7": MetricInfo(
        "t_0.7", "steps until the custody fraction falls to 0.7", "steps", "Eq. 5.33", r"$t_{0.7}$"
    ),
    "return": MetricInfo("R", "episode return", "", "Eq. 5.25", r"$R$"),
    "duplicate_tasking_fraction": MetricInfo(
        "F_dup", "fraction of taskings that another sensor also aimed at the same target"
    ),
    "unique_targets_measured": MetricInfo("N_meas", "number of distinct targets measured"),
    "sqrt_fallbacks": MetricInfo(
        "sqrt fallbacks", "covariance square roots that needed the fallback (no Cholesky)"
    ),
    "psd_repairs": MetricInfo("PSD repairs", "covariances repaired to stay positive semidefinite"),
    "measurements": MetricInfo("measurements", "number of measurements processed"),
    "steps": MetricInfo("steps", "steps run in the episode"),
    "wall_time_s": MetricInfo("wall time", "wall-clock time of the episode", "s"),
}
"""Display names and defining equations (dissertation numbering) of the episode metrics."""

KEY_METRICS: tuple[str, ...] = (
    "mean_trace_pos_final_km2",
    "median_trace_pos_final_km2",
    "null_action_fraction",
    "invalid_action_fraction",
    "wasted_opportunity_fraction",
    "failed_observation_fraction",
    "nontrivial_opportunities",
    "nontrivial_opportunity_fraction",
    "custody_fraction_final",
    "t_custody_0_9",
    "t_custody_0_7",
    "return",
    "duplicate_tasking_fraction",
    "unique_targets_measured",
    "sqrt_fallbacks",
)
"""Columns of the results table in ``report.md``."""

CUSTODY_METRICS = frozenset({"custody_fraction_final", "t_custody_0_9", "t_custody_0_7"})
SCHEMES: tuple[str, ...] = ("decentralised", "centralised")
SUMMARY_COLUMNS: tuple[str, ...] = (
    "policy",
    "scheme",
    "metric",
    "n",
    "median",
    "q25",
    "q75",
    "iqr",
    "mean",
    "std",
)
"""Header of ``summary.csv``, in order."""

PRIMARY = "mean_trace_pos_final_km2"
_ID_KEYS = frozenset({"policy", "scheme", "episode", "seed"})
_TIMESERIES_KEYS = ("mean_trace_pos_km2", "median_trace_pos_km2", "custody_fraction", "reward")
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

Group = tuple[str, str]  # (policy, scheme)


# --------------------------------------------------------------------------------------------
# Loading


def load_config(out_dir: str | Path) -> dict[str, Any]:
    """``DIR/config.yaml`` as a mapping (empty, with a warning, if missing or unreadable)."""
    path = Path(out_dir) / "config.yaml"
    try:
        with path.open(encoding="utf-8") as f:
            config = yaml.safe_load(f)
    except (OSError, yaml.YAMLError) as exc:
        warnings.warn(f"{path}: cannot read the run configuration ({exc})", stacklevel=2)
        return {}
    if not isinstance(config, dict):
        warnings.warn(f"{path}: expected a mapping, got {type(config).__name__}", stacklevel=2)
        return {}
    return config


def load_episodes(out_dir: str | Path) -> list[dict[str, Any]]:
    """The episode records of ``DIR/episodes.jsonl``, in file order.

    Blank lines are ignored. Lines that are not a JSON object with string ``policy`` and
    ``scheme`` (e.g. the partial last line of a killed run) are skipped with a warning.
    Raises ``FileNotFoundError`` if the file does not exist.
    """
    episodes, _ = _read_episodes(Path(out_dir) / "episodes.jsonl")
    return episodes


def _read_episodes(path: Path) -> tuple[list[dict[str, Any]], int]:
    if not path.is_file():
        raise FileNotFoundError(f"no episode records: {path} does not exist")
    episodes: list[dict[str, Any]] = []
    skipped = 0
    with path.open(encoding="utf-8", errors="replace") as f:
        for lineno, line in enumerate(f, start=1):
            if not line.strip():
                continue
            try:
                record = json.loads(line)
            except ValueError as exc:
                problem = f"not valid JSON ({exc.__class__.__name__}: {exc})"
            else:
                if not isinstance(record, dict):
                    problem = f"expected a JSON object, got {type(record).__name__}"
                elif not isinstance(record.get("policy"), str) or not isinstance(
                    record.get("scheme"), str
                ):
                    problem = "missing string 'policy' or 'scheme'"
                else:
                    episodes.append(record)
                    continue
            skipped += 1
            warnings.warn(f"{path}:{lineno}: skipped: {problem}", RuntimeWarning, stacklevel=3)
    return episodes, skipped


def timeseries_folder(policy: str) -> str:
    """Folder name of a policy spec under ``DIR/timeseries/`` (``:`` as ``.``; a spec with other
    characters unsafe in a file name, e.g. ``sb3:runs/a?deterministic=false``, gets them as
    ``_`` plus a checksum of the spec, so that different specs never share a folder)."""
    name = policy.replace(":", ".")
    safe = re.sub(r"[^A-Za-z0-9._-]", "_", name)
    return safe if safe == name else f"{safe}-{zlib.crc32(policy.encode()):08x}"


def load_timeseries(
    out_dir: str | Path, policy: str, scheme: str, episodes: Iterable[int] | None = None
) -> dict[str, Any]:
    """Per-step series of one policy x scheme, padded to a common length.

    Reads ``DIR/timeseries/<policy>__<scheme>/episode_<k:05d>.npz`` (a ``:`` in the policy
    name may appear as ``.`` in the folder name), only episodes ``k`` in ``episodes`` if
    given. Returns a mapping from each of ``mean_trace_pos_km2``, ``median_trace_pos_km2``,
    ``custody_fraction`` (shape ``[K, L]``, L = longest T+1) and ``reward`` (``[K, L-1]``)
    found in the files to a float array whose rows are episodes in file order; an episode that
    ended early is padded with its last value. Files that cannot be read are skipped with a
    warning; no folder gives ``{}``.
    """
    import numpy as np

    root = Path(out_dir) / "timeseries"
    names = (timeseries_folder(policy), policy)
    folders = [root / f"{name}__{scheme}" for name in names]
    folder = next((f for f in folders if f.is_dir()), folders[0])
    wanted = None if episodes is None else set(episodes)
    files = []
    for file in folder.glob("episode_*.npz"):
        match = re.fullmatch(r"episode_(\d+)\.npz", file.name)  # not the writer's .tmp.npz
        if match and (wanted is None or int(match.group(1)) in wanted):
            files.append((int(match.group(1)), file))
    series: dict[str, list] = {key: [] for key in _TIMESERIES_KEYS}
    for _, file in sorted(files):
        try:
            with np.load(file, allow_pickle=False) as data:
                arrays = {k: np.asarray(data[k], dtype=float).ravel() for k in data.files}
        except Exception as exc:  # a corrupt zip raises many types; never stop the report
            warnings.warn(f"{file}: skipped: {exc}", RuntimeWarning, stacklevel=2)
            continue
        for key in _TIMESERIES_KEYS:
            if key in arrays and arrays[key].size:
                series[key].append(arrays[key])
    return {key: _pad_last(rows) for key, rows in series.items() if rows}


def _pad_last(rows: Sequence[Any]) -> Any:
    """Stack 1-D arrays of different lengths into ``[K, L]``, padding with the last value."""
    import numpy as np

    length = max(len(r) for r in rows)
    out = np.empty((len(rows), length))
    for i, r in enumerate(rows):
        out[i, : len(r)] = r
        out[i, len(r) :] = r[-1]
    return out


# --------------------------------------------------------------------------------------------
# Statistics


def _number(value: Any) -> float | None:
    """A finite float from a JSON value, else ``None`` (null, NaN, inf, bool, str, ...)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    x = float(value)
    return x if math.isfinite(x) else None


def _groups(episodes: Iterable[dict[str, Any]]) -> list[Group]:
    """(policy, scheme) pairs present, policies in first-appearance order, known schemes first."""
    episodes = list(episodes)
    policies = list(dict.fromkeys(e["policy"] for e in episodes))
    seen = list(dict.fromkeys(e["scheme"] for e in episodes))
    schemes = [s for s in SCHEMES if s in seen] + [s for s in seen if s not in SCHEMES]
    present = {(e["policy"], e["scheme"]) for e in episodes}
    return [(p, s) for p in policies for s in schemes if (p, s) in present]


def _metric_keys(episodes: Sequence[dict[str, Any]]) -> list[str]:
    """Known metrics present in any record (table order), then other keys with a number."""
    present: dict[str, None] = {}
    for e in episodes:
        for key, value in e.items():
            if key in _ID_KEYS or key in present:
                continue
            if key in METRICS or _number(value) is not None:
                present[key] = None
    return [k for k in METRICS if k in present] + [k for k in present if k not in METRICS]


def _by_group(episodes: Sequence[dict[str, Any]]) -> dict[Group, list[dict[str, Any]]]:
    out: dict[Group, list[dict[str, Any]]] = {g: [] for g in _groups(episodes)}
    for e in episodes:
        out[(e["policy"], e["scheme"])].append(e)
    return out


def _episode_ids(records: Iterable[dict[str, Any]]) -> set[int]:
    return {r["episode"] for r in records if type(r.get("episode")) is int}


def _values(records: Iterable[dict[str, Any]], metric: str) -> list[float]:
    return [x for x in (_number(r.get(metric)) for r in records) if x is not None]


def _stats(values: Sequence[float]) -> dict[str, Any]:
    import numpy as np

    if not values:
        return {"n": 0, **dict.fromkeys(SUMMARY_COLUMNS[4:])}
    v = np.asarray(values, dtype=float)
    q25, median, q75 = (float(q) for q in np.percentile(v, [25.0, 50.0, 75.0]))
    return {
        "n": int(v.size),
        "median": median,
        "q25": q25,
        "q75": q75,
        "iqr": q75 - q25,
        "mean": float(v.mean()),
        "std": float(v.std()),
    }


def summarise(episodes: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per (policy, scheme, metric) with the distribution of the metric over episodes.

    Rows have the keys of :data:`SUMMARY_COLUMNS`. ``n`` counts the episodes with a non-null,
    finite value; ``median``, ``q25`` and ``q75`` are ``numpy.percentile`` (default linear
    interpolation) of those values, ``iqr = q75 - q25``, ``mean`` their mean and ``std``
    their population standard deviation (``ddof=0``); all are ``None`` when ``n == 0``.
    Metrics are those of :data:`METRICS` present in any record, in table order, then any
    other key holding a number (``policy``, ``scheme``, ``episode`` and ``seed`` excepted).
    Policies come in first-appearance order, each with decentralised before centralised.
    """
    metrics = _metric_keys(episodes)
    rows = []
    for (policy, scheme), records in _by_group(episodes).items():
        for metric in metrics:
            stats = _stats(_values(records, metric))
            rows.append({"policy": policy, "scheme": scheme, "metric": metric, **stats})
    return rows


def write_summary_csv(rows: Iterable[dict[str, Any]], path: str | Path) -> Path:
    """Write :func:`summarise` rows to a CSV with the :data:`SUMMARY_COLUMNS` header.

    ``None`` becomes an empty cell; floats keep full precision.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f)
        writer.writerow(SUMMARY_COLUMNS)
        for row in rows:
            writer.writerow(["" if row.get(c) is None else row.get(c) for c in SUMMARY_COLUMNS])
    return path


def format_number(x: float | None) -> str:
    """Three significant figures (``.3g``); ``"n/a"`` for ``None`` or non-finite values."""
    if x is None or not math.isfinite(x):
        return "n/a"
    return "0" if x == 0 else f"{x:.3g}"


def _label(group: Group) -> str:
    return f"{group[0]} ({group[1]})"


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
    ax.set_xticks(positions, [_label(g) for g in groups], rotation=30, ha="right", fontsize=8)
    ax.set_ylabel(ylabel)
    ax.grid(axis="y", alpha=0.3)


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
    fig, axes = _new_figure(1, len(metrics), (min(width, 16.0), 4.2))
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
    scenario = config.get("scenario") if isinstance(config.get("scenario"), dict) else {}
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
    fig, axes = _new_figure(1, 2, (11.0, 4.2))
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
                label=f"{_label(group)}, n={curves[group].shape[0]}",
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

    fig, axes = _new_figure(1, 1, (7.5, 4.2))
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
            label=f"{_label(group)}, n={a.shape[0]}",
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
    """Write the report's PNG figures to ``DIR/figures/`` and return their paths.

    * ``final_mean_trace_box.png``: P̄(T) per policy x scheme, log axis (Fig. 4.5 style);
    * ``action_fractions_box.png``: F_na, F_wo and F_fo;
    * ``trace_timeseries.png``: mean and median over targets of tr(P_pos) vs step, median
      over episodes with the IQR shaded, log axis;
    * ``custody_timeseries.png``: C̄(t) (Eq. 5.27) with the IQR band, and
      ``custody_time_box.png``: t_0.9 and t_0.7 (Fig. 6.11 style; each box notes how many
      episodes never fell to the threshold) - both only when the scenario tracks custody.

    ``config`` defaults to ``DIR/config.yaml``. Degenerate data (no values, one episode, all
    equal, zeros on a log axis, which are drawn at a small positive value named in the axis
    label) gives sparse figures, not errors. Requires matplotlib (the ``plot`` extra).
    """
    try:
        import matplotlib  # noqa: F401
    except ImportError as exc:  # pragma: no cover - depends on the installed extras
        raise ImportError("report figures need matplotlib: pip install 'ssa-marl[plot]'") from exc

    out_dir = Path(out_dir)
    if config is None:
        config = load_config(out_dir)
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
    scenario = config.get("scenario") if isinstance(config.get("scenario"), dict) else {}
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
    if skipped:
        lines.append(f"- Skipped {skipped} unreadable line(s) of episodes.jsonl")
    requested = _number(config.get("episodes"))
    expected = [(str(p), s) for p in policies for s in schemes]
    rows = list(dict.fromkeys([*expected, *by_group]))
    lines += ["", "| policy | scheme | episodes completed |", "|---|---|---|"]
    for group in rows:
        records = by_group.get(group, [])
        done = len({r.get("episode", i) for i, r in enumerate(records)})
        total = f" of {int(requested)}" if requested is not None else ""
        lines.append(f"| {_md(group[0])} | {_md(group[1])} | {done}{total} |")
    return lines


def _results_section(
    episodes: Sequence[dict[str, Any]],
    by_group: dict[Group, list[dict[str, Any]]],
    stats: dict[tuple[str, str, str], dict[str, Any]],
    custody: bool,
) -> list[str]:
    present = set(_metric_keys(episodes))
    columns = [m for m in KEY_METRICS if m in present and (custody or m not in CUSTODY_METRICS)]
    lines = ["## Results", ""]
    if not columns:
        return [*lines, "No metric values were recorded."]
    lines += [
        "Median [25 %, 75 %] over episodes (numpy linear-interpolation percentiles).",
        "",
        "| policy (scheme) | " + " | ".join(METRICS[m].symbol for m in columns) + " |",
        "|---|" + "---|" * len(columns),
    ]
    for group, records in by_group.items():
        cells = []
        for metric in columns:
            row = stats[(*group, metric)]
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
        lines.append(f"| {_md(_label(group))} | " + " | ".join(cells) + " |")
    lines += [""]
    lines += [
        f"- {METRICS[m].symbol}: {METRICS[m].description}"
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


def _times(ratio: float) -> str:
    """A ratio to 3 significant figures, trailing zeros kept: ``"1.00 times"``."""
    return f"{ratio:#.3g}".rstrip(".") + " times"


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
    medians = {
        g: stats[(*g, PRIMARY)]["median"]
        for g in by_group
        if (*g, PRIMARY) in stats and stats[(*g, PRIMARY)]["median"] is not None
    }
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
        if dec > 0:
            word = "lower" if cen < dec else ("higher" if cen > dec else "the same")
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
            f"conditions), comparing P̄(T) with {_label(ranked[0])}, the lowest median:",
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


def _paired_sentences(best: Group, by_group: dict[Group, list[dict[str, Any]]]) -> list[str]:
    """How often ``best`` had the lower P̄(T) than each other group in the same episode."""

    def keyed(records: list[dict[str, Any]]) -> dict[int, tuple[float, Any]]:
        out = {}
        for r in records:
            value, episode = _number(r.get(PRIMARY)), r.get("episode")
            if value is not None and isinstance(episode, int) and not isinstance(episode, bool):
                out[episode] = (value, r.get("seed"))
        return out

    ours = keyed(by_group[best])
    sentences = []
    for group, records in by_group.items():
        if group == best:
            continue
        theirs = keyed(records)
        shared = sorted(set(ours) & set(theirs))
        mismatched = [
            k
            for k in shared
            if ours[k][1] is not None and theirs[k][1] is not None and ours[k][1] != theirs[k][1]
        ]
        shared = [k for k in shared if k not in mismatched]
        if not shared:
            text = f"{_label(best)} and {_label(group)} have no paired episodes with P̄(T)"
        else:
            wins = sum(ours[k][0] < theirs[k][0] for k in shared)
            ties = sum(ours[k][0] == theirs[k][0] for k in shared)
            text = f"{_label(best)} beat {_label(group)} in {wins} of {len(shared)} paired episodes"
            if ties:
                text += f" (tied in {ties})"
        if mismatched:
            text += f"; {len(mismatched)} episode(s) with different seeds were not paired"
        sentences.append(text + ".")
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
    """Write ``summary.csv``, ``figures/*.png`` and ``report.md`` for a comparison run.

    Reads ``DIR/config.yaml`` and ``DIR/episodes.jsonl`` (see the module docstring) and
    returns the path of ``DIR/report.md``. Without matplotlib the figures are skipped with a
    warning and the report says so.
    """
    out_dir = Path(out_dir)
    config = load_config(out_dir)
    episodes, skipped = _read_episodes(out_dir / "episodes.jsonl")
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
    report = out_dir / "report.md"
    report.write_text("\n".join(lines).rstrip() + "\n", encoding="utf-8")
    return report
