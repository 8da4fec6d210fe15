"""Reading scenarios: bundled names, YAML files, mappings; dotted-path overrides.

Every failure is a :class:`~ssa_marl.errors.ScenarioError` naming the source, the
YAML path and what is allowed; pydantic's error list is translated here, never shown raw.
"""

from __future__ import annotations

import copy
import difflib
import os
import re
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from ssa_marl.errors import Problem, ScenarioError
from ssa_marl.scenario.files import bundled_folder
from ssa_marl.scenario.schema import CUSTOM_ERROR_TYPE, Scenario, TaggedUnion, describe
from ssa_marl.scenario.walk import (
    allowed_keys,
    child_schema,
    leaf_field,
    required_keys,
    schema_at,
    user_path,
)

YAML_SUFFIXES = (".yaml", ".yml")
OVERRIDES = "overrides"


# --------------------------------------------------------------------------------------------
# YAML


class _Loader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that also reads ``1e-3`` as a float (YAML 1.2) and rejects
    duplicate keys."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict:
        seen: dict[Any, yaml.Node] = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            try:
                duplicate = key in seen
            except TypeError:  # unhashable key: let the base class report it
                break
            if duplicate:
                raise yaml.constructor.ConstructorError(
                    "while constructing a mapping",
                    node.start_mark,
                    f"found duplicate key {key!r}",
                    key_node.start_mark,
                )
            seen[key] = key_node
        return super().construct_mapping(node, deep=deep)


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"),
)


def _yaml_problem(exc: yaml.YAMLError) -> str:
    """One-line description of a YAML error with its (1-based) line and column."""
    if not isinstance(exc, yaml.MarkedYAMLError):
        return f"invalid YAML: {exc}"
    mark, problem = exc.problem_mark, exc.problem or "error"
    if mark is None:
        mark, problem = exc.context_mark, exc.context or problem
    text = f"invalid YAML at line {mark.line + 1}, column {mark.column + 1}: {problem}"
    ctx = exc.context_mark
    if exc.context and ctx is not None and (ctx.line, ctx.column) != (mark.line, mark.column):
        text += f" ({exc.context} at line {ctx.line + 1}, column {ctx.column + 1})"
    elif exc.context and mark is exc.problem_mark:
        text += f" ({exc.context})"
    return text


def _parse_yaml(text: str, source: str) -> Any:
    try:
        return yaml.load(text, Loader=_Loader)  # _Loader is a SafeLoader subclass
    except yaml.YAMLError as exc:
        raise ScenarioError([Problem(source, "", _yaml_problem(exc))]) from None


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


# --------------------------------------------------------------------------------------------
# Paths and messages


def format_path(parts: tuple | list) -> str:
    """The dotted YAML path of path components, with list indices in brackets.

    Args:
        parts: the components: keys (strings) and list indices (integers).

    Returns:
        The path as messages write it (``""`` for no components).

    Example:
        >>> format_path(("sensors", "sites", 1, "lat_deg"))
        'sensors.sites[1].lat_deg'
    """
    out = ""
    for part in parts:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += f".{part}" if out else str(part)
    return out


def _keys_text(node: Any) -> str:
    return ", ".join(allowed_keys(node) or ())


def _unknown_key_message(key: Any, node: Any, present: Any = ()) -> str:
    keys = list(allowed_keys(node) or present)
    hint = difflib.get_close_matches(str(key), keys, n=1)
    did_you_mean = f" (did you mean {hint[0]!r}?)" if hint else ""
    return f"unknown key {key!r}{did_you_mean}; allowed keys: {', '.join(keys)}"


def _got(value: Any) -> str:
    return repr(value) if isinstance(value, str) else describe(value)


def _choices(annotation: Any) -> tuple[str, ...]:
    """The strings of a ``Literal`` annotation (also inside ``Annotated`` or ``| None``)."""
    if typing.get_origin(annotation) is typing.Literal:
        return typing.get_args(annotation)
    return tuple(c for arg in typing.get_args(annotation) for c in _choices(arg))


def _lower_bound(loc: tuple) -> Any:
    field = leaf_field(loc)
    return next((m.ge for m in getattr(field, "metadata", ()) if hasattr(m, "ge")), None)


def _leaf_message(etype: str, loc: tuple, value: Any, ctx: dict) -> str | None:
    """The message of pydantic's own (strict-mode) check of a leaf, or ``None``."""
    if etype == "bool_type":
        return f"got {describe(value)}; allowed: true | false"
    if etype in ("string_type", "string_pattern_mismatch"):
        return f"got {describe(value)}; allowed: a non-empty string"
    if etype == "literal_error":
        field = leaf_field(loc)
        choices = _choices(field.annotation) if field is not None else ()
        allowed = " | ".join(repr(c) for c in choices) or ctx.get("expected", "")
        return f"got {_got(value)}; allowed: {allowed}"
    if etype in ("int_type", "greater_than_equal"):
        got = value if etype == "greater_than_equal" else describe(value)
        return f"got {got}; allowed: an integer >= {_lower_bound(loc)}"
    return None


def _union_problem(etype: str, base: str, union: TaggedUnion, value: Any) -> tuple[str, str]:
    """A tagged union's missing or unknown tag, at the tag's own path."""
    path = f"{base}.{union.key}" if base else union.key
    if not isinstance(value, dict):
        return base, f"got {describe(value)}; allowed: a mapping with keys " + ", ".join(
            allowed_keys(union) or ()
        )
    if etype == "union_tag_not_found":
        return path, f"missing required key {union.key!r}; required keys here: {union.key}"
    allowed = " | ".join(repr(t) for t in union.members)
    return path, f"got {_got(value.get(union.key))}; allowed: {allowed}"


def _translate(exc: ValidationError, label: str, override_paths: list[str]) -> ScenarioError:
    problems = []
    for err in exc.errors(include_url=False):
        loc = tuple(err["loc"])
        base = format_path(user_path(loc))
        etype = err["type"]
        leaf = _leaf_message(etype, loc, err.get("input"), err.get("ctx") or {})
        if leaf is not None:
            problems.append((base, leaf))
        elif etype == CUSTOM_ERROR_TYPE:
            for sub, text in err["ctx"]["problems"]:
                path = (base + sub) if base else sub.lstrip(".")
                problems.append((path, text))
        elif etype in ("union_tag_invalid", "union_tag_not_found"):
            problems.append(_union_problem(etype, base, schema_at(loc), err["input"]))
        elif etype == "extra_forbidden":
            text = _unknown_key_message(loc[-1], schema_at(loc[:-1]))
            if len(loc) > 2 and isinstance(schema_at(loc[:-2]), TaggedUnion):
                text = text.replace("; allowed keys", f" for {loc[-2]}; allowed keys", 1)
            problems.append((base, text))
        elif etype == "missing":
            parent = schema_at(loc[:-1])
            problems.append(
                (
                    base,
                    f"missing required key {loc[-1]!r}; required keys here: "
                    + ", ".join(required_keys(parent)),
                )
            )
        elif etype in ("model_type", "model_attributes_type", "dict_type"):
            node = schema_at(loc)
            problems.append(
                (
                    base,
                    f"got {describe(err['input'])}; allowed: a mapping with keys "
                    + _keys_text(node),
                )
            )
        elif etype in ("tuple_type", "list_type"):
            problems.append((base, f"got {describe(err['input'])}; allowed: a list"))
        else:  # pragma: no cover - every check above words its own errors
            problems.append((base, f"got {describe(err.get('input'))}; {err['msg']}"))
    return ScenarioError(
        [Problem(_attribute(path, label, override_paths), path, text) for path, text in problems]
    )


def _attribute(path: str, label: str, override_paths: list[str]) -> str:
    """``"overrides"`` if ``path`` was set by an override, else the scenario label (which then
    mentions the overrides, as they can break rules across keys, e.g. list lengths)."""
    for opath in override_paths:
        if path == opath or path.startswith((opath + ".", opath + "[")):
            return OVERRIDES
    if not override_paths:
        return label
    shown = ", ".join(override_paths[:3]) + (", ..." if len(override_paths) > 3 else "")
    return f"{label} (with overrides of {shown})"


def _check_keys(data: Any, parts: tuple = ()) -> list[tuple[str, str]]:
    """Mapping keys must be strings (YAML ``yes:``, ``1:`` or ``null:`` are not): the
    ``(YAML path, message)`` of every other key."""
    problems = []
    if isinstance(data, Mapping):
        for key, value in data.items():
            if not isinstance(key, str):
                problems.append(
                    (
                        format_path(parts),
                        f"key {describe(key)} is not a string; allowed keys: "
                        + ", ".join(allowed_keys(schema_at(parts)) or ()),
                    )
                )
            else:
                problems.extend(_check_keys(value, (*parts, key)))
    elif isinstance(data, list):
        for i, value in enumerate(data):
            problems.extend(_check_keys(value, (*parts, i)))
    return problems


# --------------------------------------------------------------------------------------------
# Overrides


def split_override_path(key: Any) -> list[str | int]:
    """The components of an override's dotted path: keys, and integer list indices written
    ``.0`` or ``[0]``.

    Args:
        key: the path, e.g. ``"sensors.sites.0.lat_deg"`` or ``"sensors.sites[0].lat_deg"``.

    Returns:
        The components: strings for keys, integers for list indices.

    Raises:
        ScenarioError: not a non-empty string, or an empty component (``"a..b"``).

    Example:
        >>> split_override_path("sensors.sites[0].lat_deg")
        ['sensors', 'sites', 0, 'lat_deg']
        >>> split_override_path("a..b")
        Traceback (most recent call last):
        ...
        ssa_marl.errors.ScenarioError: overrides: a..b: malformed path; allowed: ...
    """
    if not isinstance(key, str) or not key.strip():
        raise ScenarioError(
            [Problem(OVERRIDES, "", f"got key {describe(key)}; allowed: a dotted path string")]
        )
    text = re.sub(r"\[(\d+)\]", r".\1", key.strip())
    parts = text.split(".")
    if any(not p for p in parts):
        raise ScenarioError(
            [
                Problem(
                    OVERRIDES,
                    key,
                    "malformed path; allowed: dotted keys with integer list indices, "
                    "e.g. sensors.sites.0.lat_deg",
                )
            ]
        )
    return [int(p) if p.isascii() and p.isdigit() else p for p in parts]


def apply_overrides(data: dict, overrides: Mapping[str, Any]) -> tuple[dict, list[str]]:
    """Apply dotted-path ``overrides`` to a copy of a raw scenario mapping (not validated).

    Unknown keys are errors listing the keys allowed at that level (from the schema, so keys
    left to their defaults can be set too); integer components index lists. A section left to
    its defaults is created when a key below it is set.

    Args:
        data: the raw scenario mapping (as read from YAML); not modified.
        overrides: dotted paths (``"targets.count"``, ``"sensors.sites.0.lat_deg"``) -> values.

    Returns:
        ``(data, paths)``: the overridden copy (tuples turned into lists) and the overrides'
        paths as :func:`format_path` writes them.

    Raises:
        ScenarioError: ``overrides`` not a mapping, or bad paths (every problem listed).

    Example:
        >>> data, paths = apply_overrides({"targets": {"count": 10}}, {"targets.count": 5})
        >>> data, paths
        ({'targets': {'count': 5}}, ['targets.count'])
        >>> apply_overrides({"targets": {"count": 10}}, {"targets.cont": 5})
        Traceback (most recent call last):
        ...
        ssa_marl.errors.ScenarioError: overrides: targets.cont: unknown key 'cont' (did you ...
    """
    if not isinstance(overrides, Mapping):
        raise ScenarioError(
            [Problem(OVERRIDES, "", f"got {describe(overrides)}; allowed: a mapping path -> value")]
        )
    problems: list[Problem] = []
    paths = []
    data = _plain(data)
    for key, value in overrides.items():
        parts = split_override_path(key)
        try:
            _set_path(data, parts, copy.deepcopy(value))
        except ScenarioError as exc:
            problems.extend(exc.problems)
        paths.append(format_path(parts))
    if problems:
        raise ScenarioError(problems)
    return data, paths


def _plain(value: Any) -> Any:
    """Copy with mappings as dicts and tuples as lists, so that paths can be walked and set."""
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def _set_path(data: dict, parts: list[str | int], value: Any) -> None:
    node: Any = data
    schema: Any = Scenario
    for depth, part in enumerate(parts):
        last = depth == len(parts) - 1
        here = format_path(parts[: depth + 1])
        if isinstance(node, list):
            if not isinstance(part, int) or part >= len(node):
                allowed = f"0..{len(node) - 1}" if node else "none (the list is empty)"
                raise ScenarioError(
                    [Problem(OVERRIDES, here, f"no list item {part!r}; allowed indices: {allowed}")]
                )
        elif isinstance(node, dict):
            if isinstance(schema, TaggedUnion):  # the member this mapping's tag names
                schema = schema.member(node) or schema
            keys = allowed_keys(schema)
            if (keys is not None and part not in keys) or (keys is None and part not in node):
                raise ScenarioError(
                    [Problem(OVERRIDES, here, _unknown_key_message(part, schema, tuple(node)))]
                )
            if not last and node.get(part) is None:
                child = child_schema(schema, part)
                if isinstance(child, type) or getattr(child, "default", None) is not None:
                    node[part] = {}  # a section left to its defaults
                else:
                    raise ScenarioError(
                        [Problem(OVERRIDES, here, "not set in the scenario; set it as a whole")]
                    )
        else:
            where = format_path(parts[:depth])
            raise ScenarioError(
                [
                    Problem(
                        OVERRIDES,
                        here,
                        f"{where} is {describe(node)}, which has no key {part!r}",
                    )
                ]
            )
        if last:
            node[part] = value
        else:
            node = node[part]
            schema = child_schema(schema, part)


def read_value(text: str) -> Any:
    """A value written on a command line, read as YAML with YAML 1.2 numbers (``1e-4`` is a
    float, not PyYAML 1.1's string); duplicate mapping keys are refused.

    Args:
        text: the value's text, e.g. ``"40"``, ``"1e-4"``, ``"[1, 2]"`` or ``"cholesky"``.

    Returns:
        The value: a number, string, boolean, ``None``, list or mapping.

    Raises:
        yaml.YAMLError: the text is not YAML.

    Example:
        >>> read_value("1e-4"), read_value("[1, 2]"), read_value("null"), read_value("cholesky")
        (0.0001, [1, 2], None, 'cholesky')
    """
    return yaml.load(text, Loader=_Loader)


def read_key_value(text: str) -> tuple[str, Any]:
    """The one reading of ``key=value`` (``--set``, ``--hyper``, a policy spec's arguments).

    Args:
        text: ``"key=value"``.

    Returns:
        ``(key, value)``: the key stripped, the value read by :func:`read_value`.

    Raises:
        ValueError: no ``=`` or an empty key (``"expected key=value"``), or a value that is
            not YAML (``"value is ..."``).

    Example:
        >>> read_key_value("learning_rate=1e-4")
        ('learning_rate', 0.0001)
    """
    key, sep, raw = text.partition("=") if isinstance(text, str) else ("", "", "")
    if not sep or not key.strip():
        raise ValueError("expected key=value")
    try:
        return key.strip(), read_value(raw)
    except yaml.YAMLError as exc:
        raise ValueError(f"value is {_yaml_problem(exc)}") from None


def parse_override(text: str) -> tuple[str, Any]:
    """An override written on a command line (``--set``): ``key=value``, the value read as
    YAML (:func:`read_value`).

    Args:
        text: ``"path=value"``, e.g. ``"targets.count=40"``.

    Returns:
        ``(path, value)``.

    Raises:
        ScenarioError: not ``key=value``, a malformed path, or a value that is not YAML.

    Example:
        >>> parse_override("targets.count=40")
        ('targets.count', 40)
        >>> parse_override("targets.count")
        Traceback (most recent call last):
        ...
        ssa_marl.errors.ScenarioError: overrides: --set 'targets.count': expected key=value ...
    """
    try:
        key, value = read_key_value(text)
    except ValueError as exc:
        example = " (e.g. targets.count=40 or filter.square_root=cholesky)"
        raise ScenarioError([Problem(OVERRIDES, "", f"--set {text!r}: {exc}{example}")]) from None
    split_override_path(key)
    return key, value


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
