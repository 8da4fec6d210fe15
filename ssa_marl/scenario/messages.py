"""The messages of an invalid scenario: pydantic's error list translated, never shown raw.

Every problem is a :class:`~ssa_marl.errors.Problem` naming its source (the scenario, or
``"overrides"`` when an override set the path), the YAML path (:func:`format_path`) and what is
allowed there: the keys allowed (with a suggestion for a misspelt one), the required keys, the
choices of a ``Literal``, an integer's lower bound, a tagged union's tags. Mapping keys that
are not strings (YAML ``yes:``, ``1:``, ``null:``) are found here too, before validation.
"""

from __future__ import annotations

import difflib
import typing
from collections.abc import Mapping
from typing import Any

from pydantic import ValidationError

from ssa_marl.errors import Problem, ScenarioError
from ssa_marl.scenario.kinds import TaggedUnion
from ssa_marl.scenario.numeric import CUSTOM_ERROR_TYPE, describe
from ssa_marl.scenario.walk import allowed_keys, leaf_field, required_keys, schema_at, user_path

OVERRIDES = "overrides"
"""The source of a problem that an override caused."""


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
