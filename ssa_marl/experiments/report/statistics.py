"""The metric table and the statistics of a comparison run (``summary.csv``).

Statistics are taken over the non-null, finite values of a metric: quartiles and medians are
``numpy.percentile`` with its default linear interpolation, ``std`` is the population standard
deviation (``ddof=0``, numpy's default). A statistic of no values is ``None``.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ssa_marl.types import SCHEMES

if TYPE_CHECKING:
    import numpy as np

# --------------------------------------------------------------------------------------------
# Metric table


@dataclass(frozen=True)
class MetricInfo:
    """How a metric is named in tables and figures, and where the dissertation defines it.

    Attributes:
        symbol: the short Markdown/CSV name, e.g. ``"F_na"``.
        description: one line, lower case, e.g. ``"null-action fraction"``.
        unit: e.g. ``"km²"``, ``"steps"``; ``""`` for a fraction or count.
        equation: the dissertation's defining equation, e.g. ``"Eq. 3.14"`` (the null-action
            fraction); ``""`` for the metrics this project adds.
        tex: the matplotlib mathtext symbol for axis labels; ``""``: :attr:`symbol`.
    """

    symbol: str  # short Markdown/CSV name, e.g. "F_na"
    description: str  # one line, lower case
    unit: str = ""  # e.g. "km²", "steps"
    equation: str = ""  # e.g. "Eq. 3.14"
    tex: str = ""  # matplotlib mathtext symbol for axis labels; defaults to symbol

    @property
    def label(self) -> str:
        """``"symbol, unit (equation)"``, e.g. ``"P̄(T) mean, km² (Eq. 3.4)"`` for the final
        mean over targets of the positional covariance trace."""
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
    "median_trace_pos_avg_km2": MetricInfo(
        "P̃ time mean",
        "time average of the median over targets of tr(P_pos)",
        "km²",
        "cf. Eq. 5.21",
        r"$\langle\tilde{P}\rangle_t$",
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
    "slewing": MetricInfo(
        "N_slew", "sensor-steps spent slewing to a tasked target (no measurement)", "steps"
    ),
    "slewing_fraction": MetricInfo("F_slew", "fraction of taskings spent slewing"),
    "unique_targets_measured": MetricInfo("N_meas", "number of distinct targets measured"),
    "sqrt_fallbacks": MetricInfo(
        "sqrt fallbacks", "covariance square roots that needed the fallback (no Cholesky)"
    ),
    "psd_repairs": MetricInfo("PSD repairs", "covariances repaired to stay positive semidefinite"),
    "reinitialisations": MetricInfo(
        "reinitialisations", "tracks re-initialised from a measurement (docs/design.md)"
    ),
    "rejected_updates": MetricInfo(
        "rejected updates", "failed updates of angle-only measurements, the prior kept"
    ),
    "measurements": MetricInfo("measurements", "number of measurements processed"),
    "steps": MetricInfo("steps", "steps run in the episode"),
    "wall_time_s": MetricInfo("wall time", "wall-clock time of the episode", "s"),
}
"""Display names and defining equations (dissertation numbering) of the episode metrics, by
metric name (those of ``episodes.jsonl``, plus ``wall_time_s``), in table order."""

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
    "slewing_fraction",
    "unique_targets_measured",
    "sqrt_fallbacks",
)
"""Columns of the results table in ``report.md``."""

CUSTODY_METRICS = frozenset({"custody_fraction_final", "t_custody_0_9", "t_custody_0_7"})
"""The metrics that exist only when the scenario tracks custody (left out of the report's
table otherwise)."""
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
"""The metric the report ranks the policies by: the final mean trace P̄(T) (lower is better)."""
_ID_KEYS = frozenset({"policy", "scheme", "episode", "seed"})
Group = tuple[str, str]  # (policy, scheme)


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


def paired_bootstrap(
    a: Sequence[float] | np.ndarray,
    b: Sequence[float] | np.ndarray,
    resamples: int = 4000,
    seed: int = 0,
) -> tuple[float, float, float]:
    """The mean paired difference ``a - b`` with its percentile-bootstrap 95 % interval
    (``resamples`` resamples of the pairs with replacement, seeded: the same numbers every run).

    Args:
        a: ``[K]`` one policy's values, episode by episode.
        b: ``[K]`` the other's, for the same episodes.
        resamples: bootstrap resamples.
        seed: the resampling seed.

    Returns:
        ``(mean, low, high)``: the mean of ``a - b`` and the 2.5 and 97.5 percentiles of the
        resampled means.

    Example:
        >>> mean, low, high = paired_bootstrap([3.0, 4.0, 5.0, 6.0], [1.0, 1.0, 1.0, 1.0])
        >>> mean, 2.0 <= low <= mean <= high <= 5.0
        (3.5, True)
    """
    import numpy as np

    d = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    if d.size == 0:
        raise ValueError("paired_bootstrap needs at least one pair")
    rng = np.random.default_rng(seed)
    means = d[rng.integers(0, d.size, (resamples, d.size))].mean(axis=1)
    low, high = np.percentile(means, [2.5, 97.5])
    return float(d.mean()), float(low), float(high)


def summarise(episodes: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """The distribution over episodes of every metric of every policy and scheme: the rows of
    ``summary.csv``.

    Args:
        episodes: the episode records (``episodes.jsonl``), each with ``policy`` and
            ``scheme`` and metric values (numbers, or ``None`` when undefined).

    Returns:
        One row per (policy, scheme, metric), with the keys of :data:`SUMMARY_COLUMNS`. ``n``
        counts the episodes with a non-null, finite value; ``median``, ``q25`` and ``q75`` are
        ``numpy.percentile`` (default linear interpolation) of those values,
        ``iqr = q75 - q25``, ``mean`` their mean and ``std`` their population standard
        deviation (``ddof=0``); all are ``None`` when ``n == 0``. Metrics are those of
        :data:`METRICS` present in any record, in table order, then any other key holding a
        number (``policy``, ``scheme``, ``episode`` and ``seed`` excepted). Policies come in
        first-appearance order, each with decentralised before centralised.

    Example:
        >>> rows = summarise([
        ...     {"policy": "greedy", "scheme": "decentralised", "episode": 0, "return": 1.0},
        ...     {"policy": "greedy", "scheme": "decentralised", "episode": 1, "return": 3.0},
        ...     {"policy": "greedy", "scheme": "decentralised", "episode": 2, "return": None},
        ... ])
        >>> [(r["metric"], r["n"], r["median"], r["q25"], r["q75"], r["std"]) for r in rows]
        [('return', 2, 2.0, 1.5, 2.5, 1.0)]
    """
    metrics = _metric_keys(episodes)
    rows = []
    for (policy, scheme), records in _by_group(episodes).items():
        for metric in metrics:
            stats = _stats(_values(records, metric))
            rows.append({"policy": policy, "scheme": scheme, "metric": metric, **stats})
    return rows


def write_summary_csv(rows: Iterable[dict[str, Any]], path: str | Path) -> Path:
    """Write :func:`summarise` rows to a CSV file with the :data:`SUMMARY_COLUMNS` header.

    Args:
        rows: the rows, mappings with the keys of :data:`SUMMARY_COLUMNS` (missing keys and
            ``None`` become empty cells; floats keep full precision).
        path: the CSV file (its folder is created if missing; the file is overwritten).

    Returns:
        ``path``, as a :class:`~pathlib.Path`.

    Example:
        >>> import tempfile
        >>> rows = summarise([{"policy": "greedy", "scheme": "centralised", "steps": 5}])
        >>> path = write_summary_csv(rows, Path(tempfile.mkdtemp()) / "summary.csv")
        >>> path.read_text().splitlines()
        ['policy,scheme,metric,n,median,q25,q75,iqr,mean,std',
         'greedy,centralised,steps,1,5.0,5.0,5.0,0.0,5.0,0.0']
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
    """A number as the report's tables and sentences show it.

    Args:
        x: the number, or ``None``.

    Returns:
        ``x`` to three significant figures (``.3g``), ``"0"`` for zero; ``"n/a"`` for
        ``None`` or a non-finite value.

    Example:
        >>> format_number(3314.2), format_number(0.25), format_number(0.0)
        ('3.31e+03', '0.25', '0')
        >>> format_number(None), format_number(float("nan"))
        ('n/a', 'n/a')
    """
    if x is None or not math.isfinite(x):
        return "n/a"
    return "0" if x == 0 else f"{x:.3g}"


def _label(group: Group) -> str:
    return f"{group[0]} ({group[1]})"
