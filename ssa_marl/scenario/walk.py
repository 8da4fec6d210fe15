"""Walking the scenario schema: the node at a YAML path, the keys allowed there, and the YAML path
of a pydantic error location (for the loader's messages and for overrides)."""

from __future__ import annotations

import typing
from collections.abc import Sequence
from typing import Annotated, Any

from pydantic import BaseModel

from ssa_marl.scenario.fields import _SpecMarker
from ssa_marl.scenario.kinds import TaggedUnion
from ssa_marl.scenario.schema import Scenario


class SpecNode:
    """Schema node of an element spec (a number, ``{uniform: [lo, hi]}`` or a list)."""


def _marker(metadata: Sequence[Any], kind: type) -> Any:
    return next((m for m in metadata if isinstance(m, kind)), None)


def child_schema(node: Any, key: str | int) -> Any:
    """Schema node below ``node`` at ``key``: a model class, ``SpecNode``, a
    :class:`TaggedUnion` (below which a key is a member's tag), ``("list", item)`` or ``None``
    (a leaf / unknown)."""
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
            if typing.get_origin(item) is Annotated:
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
    """Keys a mapping at schema ``node`` may have, or ``None`` if not a mapping node (for a
    tagged union: the keys of any member)."""
    if isinstance(node, type) and issubclass(node, BaseModel):
        return tuple(node.model_fields)
    if isinstance(node, TaggedUnion):
        return tuple(dict.fromkeys(k for m in node.members.values() for k in m.model_fields))
    if node is SpecNode:
        return ("uniform",)
    return None


def required_keys(node: Any) -> tuple[str, ...]:
    if isinstance(node, type) and issubclass(node, BaseModel):
        return tuple(k for k, f in node.model_fields.items() if f.is_required())
    if isinstance(node, TaggedUnion) and node.default is None:
        return (node.key,)
    return ()


def schema_at(path: Sequence[str | int]) -> Any:
    """Schema node at a path (pydantic's error locations: a member's tag follows a union)."""
    node: Any = Scenario
    for key in path:
        node = child_schema(node, key)
        if node is None:
            return None
    return node


def user_path(loc: Sequence[str | int]) -> tuple[str | int, ...]:
    """A pydantic error location without the tags it puts after a tagged union: the YAML path."""
    out: list[str | int] = []
    node: Any = Scenario
    for key in loc:
        if not (isinstance(node, TaggedUnion) and node.member(key) is not None):
            out.append(key)
        node = child_schema(node, key) if node is not None else None
    return tuple(out)


def leaf_field(loc: Sequence[str | int]) -> Any:
    """The pydantic ``FieldInfo`` at an error location (``None`` if not a model field)."""
    parent = schema_at(loc[:-1])
    if isinstance(parent, type) and issubclass(parent, BaseModel) and isinstance(loc[-1], str):
        return parent.model_fields.get(loc[-1])
    return None
