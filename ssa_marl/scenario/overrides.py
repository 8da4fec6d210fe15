"""Scenario overrides: dotted paths (``targets.count``, ``sensors.sites.0.lat_deg`` or
``sensors.sites[0].lat_deg``) and their values, applied to a raw scenario mapping before it is
validated, and the ``--set path=value`` of a command line.

A path is checked against the schema as it is walked, so that a key left to its default can be
set too and an unknown key is an error listing the keys allowed at that level; integer
components index lists, and a section left to its defaults is created when a key below it is
set.
"""

from __future__ import annotations

import copy
import re
from collections.abc import Mapping
from typing import Any

from ssa_marl.errors import Problem, ScenarioError
from ssa_marl.scenario.kinds import TaggedUnion
from ssa_marl.scenario.messages import OVERRIDES, _unknown_key_message, format_path
from ssa_marl.scenario.numeric import describe
from ssa_marl.scenario.reading import read_key_value
from ssa_marl.scenario.schema import Scenario
from ssa_marl.scenario.walk import allowed_keys, child_schema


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
