"""The sweep file of ``ssa-marl sweep`` (its format: :mod:`ssa_marl.training.sweep`): its
sections and their defaults, reading and checking it (every message names the key and what is
allowed), and its expansion into trials: the grid's points, each with its seeded random draws,
every trial with a stable id.

>>> [trial.id for trial in trials(read_sweep("tiny"))][:1]  # index and CRC-32 of its settings
['0000_...']
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import math
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ssa_marl.errors import SweepError, exception_line
from ssa_marl.scenario.files import bundled_sweeps_folder
from ssa_marl.training.config import RENAMED_KEYS, TrainConfig, upgrade_keys

SECTIONS = ("name", "train", "grid", "random", "select", "validation")
"""The sections of a sweep file."""
METRICS = {"return": "rollout/ep_rew_mean", "custody": "rollout/ep_final_custody_fraction"}
"""``select.metric`` names and the ``progress.csv`` columns they read (the last row's)."""
TRAIN_FIELDS = tuple(f.name for f in dataclasses.fields(TrainConfig))
"""The keys of a sweep's ``train`` section: the fields of
:class:`~ssa_marl.training.config.TrainConfig`."""
DISTRIBUTIONS = ("uniform", "loguniform", "choice")
"""The distributions of the ``random`` section."""
SWEEP_FILE, TRIALS_FILE, REPORT_FILE = "sweep.yaml", "trials.csv", "report.md"
VALIDATION_DEFAULTS = {"episodes": 100, "seed": 1000, "baselines": ["greedy", "random"],
                       "overrides": {}, "only": {}}  # fmt: skip
"""The ``validation`` section's keys and defaults."""


@dataclass(frozen=True)
class Trial:
    """One training run of a sweep.

    Attributes:
        id: ``<index>_<hash>``: the trial's index and a CRC-32 of its settings (its folder
            ``DIR/trials/<id>/``).
        params: the swept keys and their values (grid, then random).
        fields: the :class:`~ssa_marl.training.config.TrainConfig` keyword arguments.
    """

    id: str
    params: dict[str, Any]  # the swept keys and their values (grid, then random)
    fields: dict[str, Any]  # TrainConfig keyword arguments

    def group(self, keys: Sequence[str]) -> str:
        """A label of the trial's values of ``keys``: ``key=value`` joined by commas (``""``
        when not grouped); trials with the same label are one group of ``select``.

        Example:
            >>> Trial("0000_0", {"seed": 1, "hyper.net_arch": [8, 8]}, {}).group(["seed"])
            'seed=1'
        """
        return ",".join(f"{k}={_text(self.params.get(k))}" for k in keys)


def _text(value: Any) -> str:
    return json.dumps(value, separators=(",", ":")) if isinstance(value, list) else str(value)


# -- reading a sweep ----------------------------------------------------------------------------


def bundled_sweeps() -> dict[str, Path]:
    """The sweep files bundled with the package.

    Returns:
        ``{name: path}`` of every ``ssa_marl/scenario/sweeps/*.yaml``, by name.

    Example:
        >>> sorted(bundled_sweeps())
        ['dissertation_ch6', 'tiny']
    """
    folder = bundled_sweeps_folder()
    return {p.stem: p for p in sorted(folder.glob("*.yaml"))}


def read_sweep(path_or_name: str | Path) -> dict[str, Any]:
    """Read and check a sweep file.

    Args:
        path_or_name: a bundled sweep's name (:func:`bundled_sweeps`) or a YAML path.

    Returns:
        The sweep as :func:`check_sweep` returns it (defaults filled).

    Raises:
        SweepError: no such file, invalid YAML, or a bad sweep.

    Example:
        >>> spec = read_sweep("tiny")
        >>> spec["name"], spec["select"]["group_by"], spec["validation"]["episodes"]
        ('tiny', ['set.targets.count'], 10)
    """
    bundled = bundled_sweeps()
    path = bundled.get(str(path_or_name), Path(path_or_name))
    if not path.is_file():
        raise SweepError(
            f"sweep {str(path_or_name)!r}: no such file; bundled: {', '.join(bundled)}"
        )
    try:
        spec = yaml.safe_load(path.read_bytes().decode("utf-8"))
    except (UnicodeDecodeError, yaml.YAMLError) as exc:
        raise SweepError(f"sweep {str(path)!r}: invalid YAML ({exception_line(exc)})") from None
    return check_sweep(spec, str(path))


def check_sweep(spec: Any, source: str = "sweep") -> dict[str, Any]:
    """Check a sweep mapping and fill its defaults (the name from ``source``, empty ``grid``,
    ``random`` and ``select``, :data:`VALIDATION_DEFAULTS`).

    Args:
        spec: the sweep as read (a mapping with a ``train`` section).
        source: the sweep's file (its stem is the default name), or how messages name it.

    Returns:
        The checked sweep: every section present, ``select`` with ``group_by`` (default
        ``[]``) and ``metric`` (default ``"return"``).

    Raises:
        SweepError: an unknown section or key, or a value that is not allowed; names the key
            and what is allowed.

    Example:
        >>> spec = check_sweep({"train": {"scenario": "action_masking_study_corrected",
        ...                               "scheme": "centralised"}, "grid": {"seed": [0, 1]}})
        >>> spec["name"], spec["select"], spec["validation"]["baselines"]
        ('sweep', {'group_by': [], 'metric': 'return'}, ['greedy', 'random'])
        >>> check_sweep({"train": {}, "grid": {"seeds": [0, 1]}})
        Traceback (most recent call last):
        ...
        ssa_marl.errors.SweepError: sweep: grid.seeds: allowed keys: a TrainConfig field, ...
    """
    if not isinstance(spec, dict) or not isinstance(spec.get("train"), dict):
        raise SweepError(f"{source}: expected a mapping with a train section")
    unknown = set(spec) - set(SECTIONS)
    if unknown:
        raise SweepError(
            f"{source}: unknown keys {sorted(unknown)}; allowed: {', '.join(SECTIONS)}"
        )
    spec = {"name": Path(source).stem, "grid": {}, "random": {}, "select": {}, **spec}
    for key in spec["train"]:
        if key not in TRAIN_FIELDS:
            raise SweepError(f"{source}: train.{key}: unknown; allowed: {', '.join(TRAIN_FIELDS)}")
    for key, values in spec["grid"].items():
        _check_key(key, source, "grid")
        if not isinstance(values, list) or not values:
            raise SweepError(f"{source}: grid.{key}: allowed: a non-empty list of values")
    samples, _, random = _random_section(spec)
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 0:
        raise SweepError(f"{source}: random.samples: allowed: an integer >= 0")
    for key, dist in random.items():
        _check_key(key, source, "random")
        _check_distribution(key, dist, source)
    select = {"group_by": [], "metric": "return", **spec["select"]}
    if select["metric"] not in METRICS:
        raise SweepError(f"{source}: select.metric: allowed: {' | '.join(METRICS)}")
    swept = set(spec["grid"]) | set(random)
    for key in select["group_by"]:
        if key not in swept:
            raise SweepError(f"{source}: select.group_by: {key!r} is not a grid or random key")
    validation = {**VALIDATION_DEFAULTS, **(spec.get("validation") or {})}
    if set(validation) != set(VALIDATION_DEFAULTS):
        extra = sorted(set(validation) - set(VALIDATION_DEFAULTS))
        raise SweepError(
            f"{source}: validation: unknown keys {extra}; allowed: {', '.join(VALIDATION_DEFAULTS)}"
        )
    return {**spec, "select": select, "validation": validation}


def _random_section(spec: Mapping[str, Any]) -> tuple[Any, Any, dict[str, Any]]:
    """``(samples, seed, {key: distribution})`` of the sweep's ``random`` section."""
    random = dict(spec["random"])
    samples = random.pop("samples", 1 if random else 0)
    return samples, random.pop("seed", 0), random


def _check_key(key: str, source: str, section: str) -> None:
    kind, _, rest = key.partition(".")
    if kind in ("hyper", "set") and rest:
        return
    if RENAMED_KEYS.get(key, key) in TRAIN_FIELDS and key not in ("hyper", "overrides"):
        return
    raise SweepError(
        f"{source}: {section}.{key}: allowed keys: a TrainConfig field, hyper.<key> or "
        "set.<dotted scenario path>"
    )


def _check_distribution(key: str, dist: Any, source: str) -> None:
    ok = isinstance(dist, dict) and len(dist) == 1 and next(iter(dist)) in DISTRIBUTIONS
    if ok:
        kind, args = next(iter(dist.items()))
        ok = isinstance(args, list) and (len(args) == 2 or (kind == "choice" and bool(args)))
        if ok and kind == "loguniform":
            ok = all(isinstance(a, (int, float)) and a > 0 for a in args)
    if not ok:
        raise SweepError(
            f"{source}: random.{key}: allowed: {{uniform: [lo, hi]}}, {{loguniform: [lo, hi]}} "
            "(lo, hi > 0) or {choice: [values]}"
        )


def _draw(dist: dict[str, list], rng: np.random.Generator) -> Any:
    kind, args = next(iter(dist.items()))
    if kind == "choice":
        return args[int(rng.integers(len(args)))]
    lo, hi = (math.log(args[0]), math.log(args[1])) if kind == "loguniform" else args
    value = float(rng.uniform(lo, hi))
    return math.exp(value) if kind == "loguniform" else value


def trials(spec: Mapping[str, Any]) -> list[Trial]:
    """Every trial of a checked sweep, in a fixed order: the grid's points in file order (the
    last key varying fastest), each with ``random.samples`` draws of the ``random`` keys from
    one generator seeded with ``random.seed``.

    Args:
        spec: a sweep checked by :func:`check_sweep`.

    Returns:
        The :class:`Trial` s; the same for the same sweep.

    Example:
        >>> spec = check_sweep({"train": {"scenario": "action_masking_study_corrected",
        ...                               "scheme": "centralised"},
        ...                     "grid": {"seed": [0, 1], "set.targets.count": [4, 8]}})
        >>> [trial.params for trial in trials(spec)][:2]
        [{'seed': 0, 'set.targets.count': 4}, {'seed': 0, 'set.targets.count': 8}]
        >>> trials(spec)[1].fields["overrides"]
        {'targets.count': 8}
    """
    grid = spec["grid"]
    samples, seed, random = _random_section(spec)
    rng = np.random.default_rng(seed)
    out: list[Trial] = []
    for point in itertools.product(*grid.values()) if grid else [()]:
        for _ in range(max(samples, 1) if random else 1):
            params = dict(zip(grid, point, strict=True))
            params.update({key: _draw(dist, rng) for key, dist in random.items()})
            fields = _fields(spec["train"], params)
            digest = zlib.crc32(
                json.dumps(_spelt_as_in_0_4(fields), sort_keys=True, default=str).encode()
            )
            out.append(Trial(f"{len(out):04d}_{digest:08x}", params, fields))
    return out


def _spelt_as_in_0_4(fields: Mapping[str, Any]) -> dict[str, Any]:
    """``fields`` with the keys of 0.4 (:data:`RENAMED_KEYS`): trial ids stay those of 0.4,
    so a sweep directory of 0.4 resumes."""
    old = {new: old for old, new in RENAMED_KEYS.items()}
    return {old.get(key, key): value for key, value in fields.items()}


def _fields(base: Mapping[str, Any], params: Mapping[str, Any]) -> dict[str, Any]:
    fields = {**upgrade_keys(base), "hyper": dict(base.get("hyper") or {}),
              "overrides": dict(base.get("overrides") or {})}  # fmt: skip
    for key, value in upgrade_keys(params).items():
        kind, _, rest = key.partition(".")
        if kind == "hyper":
            fields["hyper"][rest] = value
        elif kind == "set":
            fields["overrides"][rest] = value
        else:
            fields[key] = value
    scenario = Path(str(fields.get("scenario", "")))
    if scenario.suffix in (".yaml", ".yml") and scenario.exists():  # workers may run elsewhere
        fields["scenario"] = str(scenario.resolve())
    return fields
