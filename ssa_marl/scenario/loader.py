"""Loading scenarios: bundled names, YAML files, mappings, with dotted-path overrides.

:func:`load_scenario` is the entry point: it finds the scenario (a bundled name of
:func:`bundled_scenarios`, a YAML file, a mapping or a :class:`~ssa_marl.scenario.Scenario`),
applies the overrides and validates it. Every failure is a
:class:`~ssa_marl.errors.ScenarioError` naming the source, the YAML path and what is allowed;
pydantic's error list is translated, never shown raw.

The parts it is made of live beside it, and every name they hold is re-exported here, so that
``from ssa_marl.scenario.loader import X`` keeps working:

* :mod:`ssa_marl.scenario.reading`: the YAML loader (YAML 1.2 numbers, duplicate keys refused)
  and its one-line errors; :func:`read_value` and :func:`read_key_value`;
* :mod:`ssa_marl.scenario.messages`: the translation of pydantic's errors into problems,
  :func:`format_path`, :data:`OVERRIDES`;
* :mod:`ssa_marl.scenario.overrides`: the dotted-path overrides (:func:`apply_overrides`,
  :func:`split_override_path`, :func:`parse_override`).
"""

from __future__ import annotations

import copy
import os
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pydantic import ValidationError

from ssa_marl._compat import moved_names
from ssa_marl.errors import Problem, ScenarioError
from ssa_marl.scenario.files import bundled_folder
from ssa_marl.scenario.messages import _attribute, _check_keys, _keys_text, _translate
from ssa_marl.scenario.numeric import describe
from ssa_marl.scenario.overrides import apply_overrides
from ssa_marl.scenario.reading import _parse_yaml
from ssa_marl.scenario.schema import _LOADER as _schema_loader
from ssa_marl.scenario.schema import Scenario

if not TYPE_CHECKING:  # the names of 0.5 that live elsewhere now (deprecated; not typed)
    __getattr__ = moved_names(__name__)

YAML_SUFFIXES = (".yaml", ".yml")


# --------------------------------------------------------------------------------------------
# Locating scenarios


def bundled_scenarios() -> dict[str, Path]:
    """The bundled scenarios: the package data ``ssa_marl/scenario/scenarios/*.yaml`` (the
    repository's top-level ``scenarios/`` links there), found with :mod:`importlib.resources`
    wherever the package is installed.

    Returns:
        Scenario names (the file stems) -> their files, sorted by name; empty if the folder
        is missing.

    Example:
        >>> scenarios = bundled_scenarios()
        >>> scenarios["action_masking_study"].name
        'action_masking_study.yaml'
        >>> "action_masking_study_corrected" in scenarios
        True
    """
    folder = bundled_folder()
    if not folder.is_dir():
        return {}
    return {p.stem: p for p in sorted(folder.iterdir()) if p.suffix in YAML_SUFFIXES}


def scenario_names() -> list[str]:
    """The names of the bundled scenarios (``ssa_marl.scenario_names()``), for
    :func:`load_scenario`, ``ssa-marl ... SCENARIO`` and ``parallel_env(NAME)``.

    Returns:
        The names, sorted.

    Example:
        >>> "action_masking_study_corrected" in scenario_names()
        True
    """
    return sorted(bundled_scenarios())


def _label(source: str) -> str:
    return f"scenario {source!r}"


def _read_source(name_or_path: str | os.PathLike) -> tuple[str, Any, Path]:
    """-> (source label, parsed YAML document, file)."""
    bundled = bundled_scenarios()
    if isinstance(name_or_path, str) and name_or_path in bundled:
        path, source = bundled[name_or_path], name_or_path
    else:
        path, source = Path(name_or_path), os.fspath(name_or_path)
        looks_like_name = (
            isinstance(name_or_path, str)
            and path.suffix not in YAML_SUFFIXES
            and len(path.parts) == 1
            and not path.exists()
        )
        if looks_like_name:
            names = ", ".join(bundled) or "(none found)"
            raise ScenarioError(
                [
                    Problem(
                        _label(source),
                        "",
                        f"unknown bundled scenario; bundled: {names}; or give a path to a "
                        ".yaml file",
                    )
                ]
            )
    label = _label(source)
    if path.is_dir():
        raise ScenarioError([Problem(label, "", "is a directory; expected a .yaml file")])
    if not path.exists():
        raise ScenarioError([Problem(label, "", "file not found")])
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise ScenarioError([Problem(label, "", "file is not UTF-8 text")]) from None
    except OSError as exc:
        raise ScenarioError([Problem(label, "", f"cannot read file: {exc.strerror}")]) from None
    return label, _parse_yaml(text, label), path


def _check_document(data: Any, label: str) -> dict:
    if data is None:
        raise ScenarioError(
            [Problem(label, "", "is empty; expected a mapping with keys " + _keys_text(Scenario))]
        )
    if not isinstance(data, Mapping):
        raise ScenarioError(
            [
                Problem(
                    label,
                    "",
                    f"got {describe(data)}; expected a mapping with keys " + _keys_text(Scenario),
                )
            ]
        )
    return copy.deepcopy(dict(data))


def _absolute_data_files(data: dict, folder: Path) -> dict:
    """A relative ``targets.tle_file`` of a scenario file outside the bundled folder, made
    absolute against that file's folder (so that copies of the scenario find it anywhere)."""
    targets = data.get("targets")
    name = targets.get("tle_file") if isinstance(targets, dict) else None
    if not isinstance(name, str) or Path(name).is_absolute():
        return data
    if folder.resolve() == bundled_folder().resolve():
        return data
    data = copy.deepcopy(data)
    data["targets"]["tle_file"] = str((folder / name).resolve())
    return data


# --------------------------------------------------------------------------------------------
# Entry point


def load_scenario(
    name_or_path: str | os.PathLike | Mapping[str, Any] | Scenario,
    overrides: Mapping[str, Any] | None = None,
) -> Scenario:
    """Load and validate a scenario.

    Args:
        name_or_path: a bundled name (``"action_masking_study"``,
            :func:`bundled_scenarios`), a path to a YAML file, a mapping, or a
            :class:`Scenario` (then ``overrides`` apply on top of it). A relative
            ``targets.tle_file`` of a file outside the bundled folder is taken relative to
            that file.
        overrides: dotted paths (``"targets.count"``, ``"sensors.sites.0.lat_deg"``) ->
            values, applied to the raw mapping before validation.

    Returns:
        The validated, immutable :class:`Scenario` (the given one if it has no overrides);
        its ``source`` names where it came from.

    Raises:
        ScenarioError: an unknown name, an unreadable file or invalid YAML, or an invalid
            scenario or override; one line per problem, naming the source, the YAML path and
            what is allowed.

    Example:
        >>> scenario = load_scenario("action_masking_study", {"targets.count": 5})
        >>> scenario.num_targets, scenario.source
        (5, 'action_masking_study')
        >>> load_scenario("action_masking_study", {"targets.count": 0})
        Traceback (most recent call last):
        ...
        ssa_marl.errors.ScenarioError: overrides: targets.count: got 0; allowed: an integer >= 1
    """
    if isinstance(name_or_path, Scenario):
        if not overrides:
            return name_or_path
        source = name_or_path.source
        label = _label(source)
        data = name_or_path.to_dict()
    elif isinstance(name_or_path, Mapping):
        source = "<dict>"
        label = _label(source)
        data = _check_document(name_or_path, label)
    elif isinstance(name_or_path, (str, os.PathLike)):
        source = os.fspath(name_or_path)
        label, doc, path = _read_source(name_or_path)
        data = _absolute_data_files(_check_document(doc, label), path.parent)
    else:
        raise ScenarioError(
            [
                Problem(
                    "scenario",
                    "",
                    f"got {describe(name_or_path)}; allowed: a bundled name, a path to a .yaml "
                    "file, a mapping or a Scenario",
                )
            ]
        )
    override_paths: list[str] = []
    if overrides:
        data, override_paths = apply_overrides(data, overrides)
    key_problems = _check_keys(data)
    if key_problems:
        raise ScenarioError(
            [Problem(_attribute(p, label, override_paths), p, t) for p, t in key_problems]
        )
    try:
        scenario = Scenario.model_validate(data)
    except ValidationError as exc:
        raise _translate(exc, label, override_paths) from None
    scenario._source = source
    return scenario


_schema_loader.append(load_scenario)  # Scenario.with_overrides loads through it (no cycle)
