"""Reports of comparison runs: summary table, figures and a Markdown report.

A comparison run (``ssa-marl compare``) leaves a directory ``DIR`` (owned by
:mod:`ssa_marl.experiments.rundir`) holding

* ``config.yaml``: ``command`` (argv), ``scenario`` (the resolved scenario mapping),
  ``policies``, ``scheme`` (``decentralised`` | ``centralised`` | ``both``), ``schemes``,
  ``episodes``, ``seed``;
* ``episodes.jsonl``: one JSON object per (policy, scheme, episode) with its ``seed`` and the
  metric values (numbers, or null when undefined);
* ``timeseries/<policy>__<scheme>/episode_<k:05d>.npz``: per-step arrays ``step`` (T+1),
  ``mean_trace_pos_km2`` (T+1), ``median_trace_pos_km2`` (T+1), ``custody_fraction`` (T+1)
  and ``reward`` (T).

:func:`write_report` turns it into ``DIR/summary.csv`` (:func:`summarise`,
:func:`write_summary_csv`), ``DIR/figures/*.png`` (:func:`make_figures`: box plots of the
final mean trace, the action fractions and the custody times, in the style of the
dissertation's Fig. 4.5 and 6.11; time series of the trace and of custody, in the style of its
Fig. 6.7 and 6.10) and
``DIR/report.md`` (run description, results table, figures and a reading generated from the
data). The metric names and the equations that define them are in :data:`METRICS`.

Three modules: :mod:`~ssa_marl.experiments.report.statistics` (the metric table,
``summary.csv``), :mod:`~ssa_marl.experiments.report.figures` and
:mod:`~ssa_marl.experiments.report.markdown` (``report.md``).

Statistics are taken over the non-null, finite values of a metric: quartiles and medians are
``numpy.percentile`` with its default linear interpolation, ``std`` is the population standard
deviation (``ddof=0``, numpy's default). A statistic of no values is ``None``.

>>> format_number(3314.2), format_number(0.25), format_number(None)
('3.31e+03', '0.25', 'n/a')

numpy is the only numerical dependency; matplotlib (the ``plot`` extra) is imported inside
:func:`make_figures` and drives the Agg canvas directly, leaving pyplot's backend alone.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ssa_marl.experiments.report.figures import make_figures
from ssa_marl.experiments.report.markdown import write_report
from ssa_marl.experiments.report.statistics import (
    CUSTODY_METRICS,
    KEY_METRICS,
    METRICS,
    PRIMARY,
    SUMMARY_COLUMNS,
    MetricInfo,
    format_number,
    summarise,
    write_summary_csv,
)
from ssa_marl.experiments.rundir import (
    load_timeseries,
    read_episodes,
    read_run_config,
    timeseries_folder,
)
from ssa_marl.types import SCHEMES


def load_config(out_dir: str | Path) -> dict[str, Any]:
    """Read the configuration of a comparison run.

    Args:
        out_dir: the run directory ``DIR``.

    Returns:
        ``DIR/config.yaml`` as a mapping; ``{}``, with a warning, when it is missing or
        unreadable (:func:`ssa_marl.experiments.rundir.read_run_config`).

    Example:
        >>> import tempfile
        >>> from ssa_marl.experiments.rundir import write_config
        >>> out = tempfile.mkdtemp()
        >>> _ = write_config(out, {"scenario": {"name": "x"}, "seed": 3, "policies": ["greedy"]})
        >>> load_config(out)["seed"]
        3
    """
    return read_run_config(out_dir)


def load_episodes(out_dir: str | Path) -> list[dict]:
    """Read the episode records of a comparison run.

    Args:
        out_dir: the run directory ``DIR``.

    Returns:
        The records of ``DIR/episodes.jsonl`` in file order; lines that are not a record are
        skipped with a warning (:func:`ssa_marl.experiments.rundir.read_episodes`).

    Raises:
        FileNotFoundError: ``DIR/episodes.jsonl`` does not exist.

    Example:
        >>> import tempfile
        >>> from ssa_marl.experiments.rundir import EpisodeWriter
        >>> out = tempfile.mkdtemp()
        >>> with EpisodeWriter(out) as writer:
        ...     writer.write("greedy", "decentralised", 0, 0, {"steps": 5}, {})
        >>> [(r["policy"], r["episode"], r["steps"]) for r in load_episodes(out)]
        [('greedy', 0, 5)]
    """
    return read_episodes(out_dir)[0]


__all__ = [
    "CUSTODY_METRICS",
    "KEY_METRICS",
    "METRICS",
    "PRIMARY",
    "SCHEMES",
    "SUMMARY_COLUMNS",
    "MetricInfo",
    "format_number",
    "load_config",
    "load_episodes",
    "load_timeseries",
    "make_figures",
    "summarise",
    "timeseries_folder",
    "write_report",
    "write_summary_csv",
]
