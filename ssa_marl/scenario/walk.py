"""Walking the scenario schema: the node at a YAML path, the keys allowed there, and the YAML path
of a pydantic error location (for the loader's messages and for overrides).

A schema node is one of: a section model class (:class:`~ssa_marl.scenario.kinds.Section`), the
marker :class:`SpecNode` (an element spec), a :class:`~ssa_marl.scenario.kinds.TaggedUnion`
(below which pydantic's locations put a member's tag), ``("list", item)`` (a list of sections)
or ``None`` (a leaf, or an unknown path)."""

from __future__ import annotations

import typing
from collections.abc import Sequence
from typing import Annotated, Any

from pydantic import BaseModel

from ssa_marl.scenario.kinds import TaggedUnion
from ssa_marl.scenario.schema import Scenario
from ssa_marl.scenario.specs import _SpecMarker


class SpecNode:
    """Schema node of an element spec (a number, ``{uniform: [lo, hi]}`` or a list): a marker
    compared by identity (``node is SpecNode``), whose only mapping key is ``uniform``.

    Example:
        >>> from ssa_marl.scenario.schema import Elements
        >>> child_schema(Elements, "sma_km") is SpecNode, allowed_keys(SpecNode)
        (True, ('uniform',))
    """


def _marker(metadata: Sequence[Any], kind: type) -> Any:
    return next((m for m in metadata if isinstance(m, kind)), None)


def child_schema(node: Any, key: str | int) -> Any:
    """The schema node below ``node`` at ``key``.

    Args:
        node: a schema node (a section class, :class:`SpecNode`, a :class:`TaggedUnion`,
            ``("list", item)`` or ``None``).
        key: a mapping key, a list index, or below a :class:`TaggedUnion` a member's tag.

    Returns:
        A model class, ``SpecNode``, a :class:`TaggedUnion` (below which a key is a member's
        tag), ``("list", item)`` or ``None`` (a leaf / unknown).

    Example:
        >>> from ssa_marl.scenario.schema import Scenario, Sensors
        >>> child_schema(Scenario, "sensors").__name__, child_schema(Sensors, "sites")[0]
        ('Sensors', 'list')
        >>> child_schema(Scenario, "name") is None  # a leaf
        True
    """
    if isinstance(node, TaggedUnion):
        return node.member(key) if isinstance(key, str) else None
    if isinstance(node, type) and issubclass(node, BaseModel):
        field = node.model_fields.get(key) if isinstance(key, str) else None
        if field is None:
            return None
        if _marker(field.metadata, _SpecMarker):
            return SpecNode
        union = _marker(field.metadata, TaggedUnion)
        if union is not None:
            return union
        ann = field.annotation
        if typing.get_origin(ann) is tuple:
            args = typing.get_args(ann)
            item = args[0] if args else None
            if item is not None and typing.get_origin(item) is Annotated:
                item = _marker(item.__metadata__, TaggedUnion)
            if isinstance(item, TaggedUnion) or (
                isinstance(item, type) and issubclass(item, BaseModel)
            ):
                return ("list", item)
            return None
        if isinstance(ann, type) and issubclass(ann, BaseModel):
            return ann
        return None
    if isinstance(node, tuple) and node[0] == "list" and isinstance(key, int):
        return node[1]
    return None


def allowed_keys(node: Any) -> tuple[str, ...] | None:
    """The keys a mapping at schema ``node`` may have.

    Args:
        node: a schema node.

    Returns:
        The keys in schema order (for a tagged union: the keys of any member; for an element
        spec: ``("uniform",)``), or ``None`` if ``node`` is not a mapping node.

    Example:
        >>> from ssa_marl.scenario.schema import Sensors
        >>> allowed_keys(Sensors), allowed_keys(None)
        (('min_elevation_deg', 'measurement_requires_visibility', 'sites'), None)
    """
    if isinstance(node, type) and issubclass(node, BaseModel):
        return tuple(node.model_fields)
    if isinstance(node, TaggedUnion):
        return tuple(dict.fromkeys(k for m in node.members.values() for k in m.model_fields))
    if node is SpecNode:
        return ("uniform",)
    return None


def required_keys(node: Any) -> tuple[str, ...]:
    """The keys a mapping at schema ``node`` must have.

    Args:
        node: a schema node.

    Returns:
        The required fields of a section; the tag key of a tagged union without a default;
        else ``()``.

    Example:
        >>> from ssa_marl.scenario.schema import Scenario
        >>> required_keys(Scenario)
        ('name', 'time_step_s', 'horizon_steps', 'sensors', 'targets', 'filter')
    """
    if isinstance(node, type) and issubclass(node, BaseModel):
        return tuple(k for k, f in node.model_fields.items() if f.is_required())
    if isinstance(node, TaggedUnion) and node.default is None:
        return (node.key,)
    return ()


def schema_at(path: Sequence[str | int]) -> Any:
    """The schema node at a path below the scenario.

    Args:
        path: keys and list indices from the top (as pydantic's error locations: a member's
            tag follows a tagged union).

    Returns:
        The node (see :func:`child_schema`), or ``None`` for a leaf or an unknown path.

    Example:
        >>> schema_at(("sensors", "sites", 0)).__name__
        'Site'
        >>> schema_at(("sensors", "sites", 0, "measurement")).key
        'model'
    """
    node: Any = Scenario
    for key in path:
        node = child_schema(node, key)
        if node is None:
            return None
    return node


def user_path(loc: Sequence[str | int]) -> tuple[str | int, ...]:
    """The YAML path of a pydantic error location: the location without the member tags
    pydantic puts after a tagged union.

    Args:
        loc: a pydantic error location (keys and list indices).

    Returns:
        The YAML path's components.

    Example:
        >>> user_path(("sensors", "sites", 0, "measurement", "range_az_el", "noise_std"))
        ('sensors', 'sites', 0, 'measurement', 'noise_std')
    """
    out: list[str | int] = []
    node: Any = Scenario
    for key in loc:
        if not (isinstance(node, TaggedUnion) and node.member(key) is not None):
            out.append(key)
        node = child_schema(node, key) if node is not None else None
    return tuple(out)


def leaf_field(loc: Sequence[str | int]) -> Any:
    """The pydantic field at an error location.

    Args:
        loc: a pydantic error location (keys and list indices), not empty.

    Returns:
        The ``FieldInfo`` of the last key in its section, or ``None`` if it is not a field of
        a section.

    Example:
        >>> field = leaf_field(("targets", "count"))
        >>> field.annotation, field.is_required()
        (<class 'int'>, True)
    """
    parent = schema_at(loc[:-1])
    if isinstance(parent, type) and issubclass(parent, BaseModel) and isinstance(loc[-1], str):
        return parent.model_fields.get(loc[-1])
    return None
