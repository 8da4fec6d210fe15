"""A comparison run directory (``ssa-marl compare --out DIR``): its files and the only code that
reads or writes them.

* ``config.yaml``: ``command`` (argv), ``scenario`` (the resolved scenario mapping),
  ``policies``, ``scheme`` (``decentralised`` | ``centralised`` | ``both``), ``schemes``,
  ``episodes``, ``seed``, ``unsupported`` (the [policy, scheme] pairs a policy cannot run: a
  centralised-only policy in the decentralised scheme); with a TLE catalogue,
  ``left_out_element_sets`` (those SGP4 cannot propagate over the horizon, by name, number and
  file line);
* ``episodes.jsonl``: one JSON object per finished (policy, scheme, episode) with ``seed`` and
  the metric values of :data:`ssa_marl.experiments.metrics.METRICS` (numbers, or null when
  undefined), appended and flushed to disk one line per episode;
* ``timeseries/<policy>__<scheme>/episode_<k:05d>.npz``: per-step arrays ``step`` (T+1),
  ``mean_trace_pos_km2``, ``median_trace_pos_km2``, ``custody_fraction`` (T+1) and ``reward``
  (T), written atomically before the episode's line.

A line of ``episodes.jsonl`` is a record when it is a complete (newline-terminated) JSON object
with a string ``policy`` and ``scheme`` and an integer ``episode``; anything else (the partial
last line of a killed run, say) is skipped with a warning, or with ``repair=True`` removed from
the file so that ``compare`` runs its episode again.
"""

from __future__ import annotations

import json
import os
import re
import warnings
import zlib
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import yaml

from ssa_marl._compat import moved_names
from ssa_marl.errors import RunDirError, exception_line

if not TYPE_CHECKING:  # the names of 0.5 that live elsewhere now (deprecated; not typed)
    __getattr__ = moved_names(__name__)

RUN_CONFIG_FILE = "config.yaml"
EPISODES_FILE = "episodes.jsonl"
TIMESERIES_DIR = "timeseries"
TIMESERIES_KEYS = ("mean_trace_pos_km2", "median_trace_pos_km2", "custody_fraction", "reward")
RUN_IDENTITY_KEYS = ("scenario", "seed")  # what a resumed run must share with the first one

EpisodeKey = tuple[str, str, int]  # (policy, scheme, episode)


# --------------------------------------------------------------------------------------------
# config.yaml


def read_run_config(out_dir: str | Path) -> dict[str, Any]:
    """Read a run directory's ``config.yaml``.

    Args:
        out_dir: the run directory ``DIR``.

    Returns:
        ``DIR/config.yaml`` as a mapping; ``{}``, with a warning, when the file is missing,
        is not YAML or does not hold a mapping (a report is still written without it).

    Example:
        >>> import tempfile
        >>> out = tempfile.mkdtemp()
        >>> _ = write_config(out, {"scenario": {"name": "x"}, "seed": 0, "policies": ["greedy"]})
        >>> sorted(read_run_config(out))
        ['policies', 'scenario', 'seed']
    """
    path = Path(out_dir) / RUN_CONFIG_FILE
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


def same_scenario(old: Any, new: Any) -> bool:
    """Whether two recorded scenarios are the same scenario: equal mappings, or mappings that
    validate to equal scenarios (one written by an earlier version of the schema may spell the
    same scenario differently, e.g. without a key added since with its default).

    Args:
        old: the recorded scenario (a mapping, or anything else).
        new: the other.

    Returns:
        ``True`` when they are the same scenario.

    Example:
        >>> from ssa_marl.scenario import load_scenario
        >>> new = load_scenario("action_masking_study").to_dict()
        >>> old = {**new, "sensors": {**new["sensors"], "sites": [
        ...     {k: v for k, v in site.items() if k != "constraints"}
        ...     for site in new["sensors"]["sites"]]}}  # as 0.4 wrote it
        >>> same_scenario(old, new), same_scenario(old, {**new, "seed_note": 1})
        (True, False)
    """
    if old == new or not isinstance(old, dict) or not isinstance(new, dict):
        return old == new
    from ssa_marl.scenario import ScenarioError, load_scenario

    try:
        return load_scenario(old) == load_scenario(new)
    except ScenarioError:
        return False


def _same(key: str, old: Any, new: Any) -> bool:
    """Whether two values of an identity key agree; scenarios by meaning."""
    return same_scenario(old, new) if key == "scenario" else old == new


def write_config(out_dir: str | Path, config: Mapping[str, Any]) -> dict[str, Any]:
    """Write a run's configuration to ``DIR/config.yaml`` (atomically: a temporary file
    renamed over it).

    A directory already holding a run must share its :data:`RUN_IDENTITY_KEYS` (the scenario,
    compared by meaning, and the seed), so that a resumed run is the same run; the policies
    of the earlier run are kept before the new ones.

    Args:
        out_dir: the run directory ``DIR`` (it must exist).
        config: the configuration; it must hold ``scenario``, ``seed`` and ``policies``
            (a list) when ``DIR`` already holds a run.

    Returns:
        The mapping written (``config`` with the merged ``policies``).

    Raises:
        RunDirError: ``DIR`` holds a run with a different scenario or seed.

    Example:
        >>> import tempfile
        >>> out = tempfile.mkdtemp()
        >>> run = {"scenario": {"name": "x"}, "seed": 0, "policies": ["random"]}
        >>> write_config(out, run)["policies"]
        ['random']
        >>> write_config(out, {**run, "policies": ["greedy"]})["policies"]
        ['random', 'greedy']
        >>> write_config(out, {**run, "seed": 1})
        Traceback (most recent call last):
        ...
        ssa_marl.errors.RunDirError: ... holds a run with a different seed; resume only with the
        same scenario, overrides and --seed, or choose another --out
    """
    path = Path(out_dir) / RUN_CONFIG_FILE
    config = dict(config)
    if path.exists():
        try:
            old = yaml.safe_load(path.read_bytes().decode("utf-8")) or {}
        except (UnicodeDecodeError, yaml.YAMLError) as exc:
            old = exc
        if not isinstance(old, dict):  # damaged: one line naming it, not a traceback
            reason = exception_line(old) if isinstance(old, Exception) else type(old).__name__
            raise RunDirError(f"{path}: cannot be read ({reason}); the run directory is damaged: "
                              "choose another --out")  # fmt: skip
        for key in RUN_IDENTITY_KEYS:
            if not _same(key, old.get(key), config[key]):
                raise RunDirError(
                    f"{out_dir} holds a run with a different {key}; resume only with the same "
                    "scenario, overrides and --seed, or choose another --out"
                )
        config["policies"] = list(dict.fromkeys([*old.get("policies", []), *config["policies"]]))
    tmp = path.with_suffix(".yaml.tmp")
    tmp.write_text(yaml.safe_dump(config, sort_keys=False))
    os.replace(tmp, path)
    return config


# --------------------------------------------------------------------------------------------
# episodes.jsonl


def _problem(line: str) -> tuple[dict | None, str]:
    """(record, "") for a valid line, else (None, what is wrong)."""
    if not line.endswith("\n"):
        return None, "partial line (no newline)"
    try:
        record = json.loads(line)
    except ValueError as exc:
        return None, f"not valid JSON ({exc.__class__.__name__}: {exc})"
    if not isinstance(record, dict):
        return None, f"expected a JSON object, got {type(record).__name__}"
    if not isinstance(record.get("policy"), str) or not isinstance(record.get("scheme"), str):
        return None, "missing string 'policy' or 'scheme'"
    if isinstance(record.get("episode"), bool) or not isinstance(record.get("episode"), int):
        return None, "missing integer 'episode'"
    return record, ""


def read_episodes(out_dir: str | Path, *, repair: bool = False) -> tuple[list[dict], int]:
    """Read the episode records of ``DIR/episodes.jsonl``.

    A line is a record when it is a complete (newline-terminated) JSON object with a string
    ``policy`` and ``scheme`` and an integer ``episode``; blank lines are ignored, and any
    other line is skipped.

    Args:
        out_dir: the run directory ``DIR``.
        repair: rewrite the file without the skipped lines (atomically, with one warning),
            so that their episodes are run again; otherwise each skipped line is warned about
            (a ``RuntimeWarning`` naming the line).

    Returns:
        ``(records, skipped)``: the records in file order, and the number of lines skipped.

    Raises:
        FileNotFoundError: ``DIR/episodes.jsonl`` does not exist.

    Example:
        >>> import tempfile, warnings
        >>> out = tempfile.mkdtemp()
        >>> with open(Path(out) / EPISODES_FILE, "w") as f:
        ...     print('{"policy": "greedy", "scheme": "centralised", "episode": 0}', file=f)
        ...     _ = f.write('{"policy": "greedy", "sch')  # the partial line of a killed run
        >>> with warnings.catch_warnings(record=True) as caught:
        ...     warnings.simplefilter("always")
        ...     records, skipped = read_episodes(out)
        >>> [r["episode"] for r in records], skipped, len(caught)
        ([0], 1, 1)
    """
    path = Path(out_dir) / EPISODES_FILE
    if not path.is_file():
        raise FileNotFoundError(f"no episode records: {path} does not exist")
    records: list[dict] = []
    kept: list[str] = []
    skipped = 0
    with path.open(encoding="utf-8", errors="replace", newline="") as f:
        for lineno, line in enumerate(f, start=1):
            if not line.strip():
                continue
            record, problem = _problem(line)
            if record is not None:
                records.append(record)
                kept.append(line)
                continue
            skipped += 1
            if not repair:
                warnings.warn(f"{path}:{lineno}: skipped: {problem}", RuntimeWarning, stacklevel=2)
    if repair and skipped:
        warnings.warn(
            f"{path}: dropped {skipped} corrupt line(s); their episodes are re-run", stacklevel=2
        )
        tmp = path.with_suffix(".jsonl.tmp")
        tmp.write_text("".join(kept))
        os.replace(tmp, path)
    return records, skipped


def finished_episodes(out_dir: str | Path) -> dict[EpisodeKey, dict]:
    """The finished episodes of a run, for a resumed run to skip.

    Lines of ``DIR/episodes.jsonl`` that are not a record (the partial last line of a killed
    run, say) are removed from the file, with a warning, so that their episodes run again
    (:func:`read_episodes` with ``repair=True``).

    Args:
        out_dir: the run directory ``DIR``.

    Returns:
        ``{(policy, scheme, episode): record}``; ``{}`` for a directory without
        ``episodes.jsonl``.

    Example:
        >>> import tempfile
        >>> out = tempfile.mkdtemp()
        >>> finished_episodes(out)
        {}
        >>> with EpisodeWriter(out) as writer:
        ...     writer.write("greedy", "decentralised", 0, 0, {"steps": 5}, {})
        >>> list(finished_episodes(out))
        [('greedy', 'decentralised', 0)]
    """
    if not (Path(out_dir) / EPISODES_FILE).exists():
        return {}
    records, _ = read_episodes(out_dir, repair=True)
    return {(r["policy"], r["scheme"], r["episode"]): r for r in records}


def records_by_policy(
    out_dir: str | Path, *, scheme: str | None = None
) -> dict[str, dict[tuple[str, int], dict]]:
    """The records of a run grouped by policy: the paired view scripts compare episodes with.

    Args:
        out_dir: the run directory ``DIR`` (lines that are not a record are skipped with a
            warning, as by :func:`read_episodes`).
        scheme: only the records of this scheme; ``None``: every scheme.

    Returns:
        ``{policy: {(scheme, episode): record}}``, policies in the order they first appear.

    Raises:
        FileNotFoundError: ``DIR/episodes.jsonl`` does not exist.

    Example:
        >>> import tempfile
        >>> out = tempfile.mkdtemp()
        >>> with EpisodeWriter(out) as writer:
        ...     for policy in ("random", "greedy"):
        ...         writer.write(policy, "decentralised", 0, 0, {"return": 1.0}, {})
        >>> by_policy = records_by_policy(out, scheme="decentralised")
        >>> list(by_policy), list(by_policy["greedy"])
        (['random', 'greedy'], [('decentralised', 0)])
    """
    out: dict[str, dict[tuple[str, int], dict]] = {}
    for r in read_episodes(out_dir)[0]:
        if scheme is None or r["scheme"] == scheme:
            out.setdefault(r["policy"], {})[(r["scheme"], r["episode"])] = r
    return out


class EpisodeWriter:
    """Appends finished episodes to a run directory: the time series first (atomically), then
    the record line, flushed and synced, so a killed run loses at most the episode in flight.
    Use it as a context manager (or call :meth:`close`).

    Args:
        out_dir: the run directory ``DIR`` (it must exist); ``DIR/episodes.jsonl`` is opened
            for appending (created if missing).

    Example:
        >>> import tempfile
        >>> out = tempfile.mkdtemp()
        >>> series = {"step": np.arange(3), "reward": np.array([1.0, 2.0])}
        >>> with EpisodeWriter(out) as writer:
        ...     writer.write("greedy", "centralised", 0, 7, {"return": 3.0}, series)
        >>> read_episodes(out)[0]
        [{'policy': 'greedy', 'scheme': 'centralised', 'episode': 0, 'seed': 7, 'return': 3.0}]
        >>> timeseries_path(out, "greedy", "centralised", 0).is_file()
        True
    """

    def __init__(self, out_dir: str | Path) -> None:
        self.out_dir = Path(out_dir)
        self._handle = open(self.out_dir / EPISODES_FILE, "a", encoding="utf-8")  # noqa: SIM115

    def write(
        self, policy: str, scheme: str, episode: int, seed: int, metrics: Mapping, series: Mapping
    ) -> None:
        """Write one finished episode: its time series to
        ``DIR/timeseries/<policy>__<scheme>/episode_<k>.npz`` (atomically), then its record as
        one line of ``DIR/episodes.jsonl``, flushed and synced to disk.

        Args:
            policy: the policy spec.
            scheme: ``"decentralised"`` or ``"centralised"``.
            episode: the episode number ``k``.
            seed: the episode's environment seed.
            metrics: the metric values (JSON numbers or ``None``).
            series: the per-step arrays, by name (see :data:`TIMESERIES_KEYS`).
        """
        path = timeseries_path(self.out_dir, policy, scheme, episode)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.stem + ".tmp.npz")
        np.savez_compressed(tmp, **series)
        os.replace(tmp, path)
        record = {"policy": policy, "scheme": scheme, "episode": episode, "seed": seed, **metrics}
        self._handle.write(json.dumps(record) + "\n")
        self._handle.flush()
        os.fsync(self._handle.fileno())

    def close(self) -> None:
        """Close ``DIR/episodes.jsonl``; every line written is already on disk."""
        self._handle.close()

    def __enter__(self) -> EpisodeWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


# --------------------------------------------------------------------------------------------
# timeseries/


def timeseries_folder(policy: str) -> str:
    """The folder name of a policy spec under ``DIR/timeseries/`` (before ``__<scheme>``).

    Args:
        policy: the policy spec.

    Returns:
        The spec with ``:`` as ``.``; a spec with other characters unsafe in a file name
        gets them as ``_`` plus a checksum (CRC-32) of the spec, so that different specs never
        share a folder.

    Example:
        >>> timeseries_folder("greedy"), timeseries_folder("mypackage.policies:Mine")
        ('greedy', 'mypackage.policies.Mine')
        >>> timeseries_folder("sb3:runs/a?deterministic=false")
        'sb3.runs_a_deterministic_false-d7038a8c'
    """
    name = policy.replace(":", ".")
    safe = re.sub(r"[^A-Za-z0-9._-]", "_", name)
    return safe if safe == name else f"{safe}-{zlib.crc32(policy.encode()):08x}"


def timeseries_path(out_dir: str | Path, policy: str, scheme: str, episode: int) -> Path:
    """Where the time series of one episode is written.

    Args:
        out_dir: the run directory ``DIR``.
        policy: the policy spec.
        scheme: ``"decentralised"`` or ``"centralised"``.
        episode: the episode number ``k``.

    Returns:
        ``DIR/timeseries/<folder>__<scheme>/episode_<k:05d>.npz``, ``<folder>`` the
        :func:`timeseries_folder` of ``policy``.

    Example:
        >>> timeseries_path("run", "sb3:model", "centralised", 12).as_posix()
        'run/timeseries/sb3.model__centralised/episode_00012.npz'
    """
    folder = f"{timeseries_folder(policy)}__{scheme}"
    return Path(out_dir) / TIMESERIES_DIR / folder / f"episode_{episode:05d}.npz"


def load_timeseries(
    out_dir: str | Path, policy: str, scheme: str, episodes: Iterable[int] | None = None
) -> dict[str, np.ndarray]:
    """The per-step series of one policy x scheme, episodes stacked and padded to a common
    length.

    Reads the ``.npz`` files of ``DIR/timeseries/<policy>__<scheme>/`` (the folder of
    :func:`timeseries_folder`, or one named after the raw spec, as older runs wrote it).
    Files that cannot be read are skipped with a warning.

    Args:
        out_dir: the run directory ``DIR``.
        policy: the policy spec.
        scheme: ``"decentralised"`` or ``"centralised"``.
        episodes: only the episodes ``k`` in it; ``None``: every episode.

    Returns:
        A mapping from each of :data:`TIMESERIES_KEYS` found in the files to a float array
        whose rows are the episodes in episode order: ``[K, L]``, L the longest T + 1
        (``reward`` ``[K, L - 1]``); an episode that ended early is padded with its last
        value. ``{}`` when there is no folder or no readable file.

    Example:
        >>> import tempfile
        >>> out = tempfile.mkdtemp()
        >>> with EpisodeWriter(out) as writer:
        ...     for k, steps in enumerate((3, 2)):
        ...         series = {"reward": np.arange(steps, dtype=float)}
        ...         writer.write("greedy", "decentralised", k, k, {}, series)
        >>> load_timeseries(out, "greedy", "decentralised")["reward"].tolist()
        [[0.0, 1.0, 2.0], [0.0, 1.0, 1.0]]
        >>> load_timeseries(out, "random", "decentralised")
        {}
    """
    root = Path(out_dir) / TIMESERIES_DIR
    names = (timeseries_folder(policy), policy)
    folders = [root / f"{name}__{scheme}" for name in names]
    folder = next((f for f in folders if f.is_dir()), folders[0])
    wanted = None if episodes is None else set(episodes)
    files = []
    for file in folder.glob("episode_*.npz"):
        match = re.fullmatch(r"episode_(\d+)\.npz", file.name)  # not the writer's .tmp.npz
        if match and (wanted is None or int(match.group(1)) in wanted):
            files.append((int(match.group(1)), file))
    series: dict[str, list] = {key: [] for key in TIMESERIES_KEYS}
    for _, file in sorted(files):
        try:
            with np.load(file, allow_pickle=False) as data:
                arrays = {k: np.asarray(data[k], dtype=float).ravel() for k in data.files}
        except Exception as exc:  # a corrupt zip raises many types; never stop the report
            warnings.warn(f"{file}: skipped: {exc}", RuntimeWarning, stacklevel=2)
            continue
        for key in TIMESERIES_KEYS:
            if key in arrays and arrays[key].size:
                series[key].append(arrays[key])
    return {key: _pad_last(rows) for key, rows in series.items() if rows}


def _pad_last(rows: list[np.ndarray]) -> np.ndarray:
    """Stack 1-D rows, padding each to the longest with its last value."""
    width = max(r.size for r in rows)
    return np.stack([np.pad(r, (0, width - r.size), mode="edge") for r in rows])
