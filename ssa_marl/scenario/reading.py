"""Reading YAML text: the scenario files' loader and the values written on a command line.

The loader is PyYAML's ``SafeLoader`` with YAML 1.2 numbers (``1e-3`` is a float, not PyYAML
1.1's string) that refuses duplicate mapping keys; a YAML error becomes one line with its
(1-based) line and column. :func:`read_value` and :func:`read_key_value` are the one reading of
a value and of ``key=value`` on a command line (``--set``, ``--hyper``, a policy spec's
arguments).
"""

from __future__ import annotations

import re
from typing import Any

import yaml

from ssa_marl.errors import Problem, ScenarioError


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
