"""Scenario element specifications: an orbital element given as a fixed number, a
:class:`Uniform` distribution (``{uniform: [lo, hi]}``) or one value per target, its validator
and serializer (:func:`spec_field`), its bounds (:func:`spec_bounds`) and the element types of
the scenario's fields (:data:`SmaSpec`, :data:`EccSpec`, :data:`AngleSpec`, :data:`ScaleSpec`).

Every value is checked by the number validators of :mod:`ssa_marl.scenario.numeric`, which
reject ``nan``/``inf``, report every bad list item and state the allowed interval.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Annotated, Any

from pydantic import PlainSerializer, PlainValidator

from ssa_marl.scenario.numeric import (
    ANY,
    POSITIVE,
    Interval,
    _as_list,
    _check_number,
    _check_numbers,
    _fail,
    _fmt_num,
    _is_number,
    describe,
)


@dataclass(frozen=True)
class Uniform:
    """Continuous uniform distribution on ``[lo, hi)``; drawn once per target.

    Attributes:
        lo: the lowest value.
        hi: the upper end (``lo <= hi``).
    """

    lo: float
    hi: float

    def to_dict(self) -> dict[str, list[float]]:
        """The YAML form ``{"uniform": [lo, hi]}``."""
        return {"uniform": [self.lo, self.hi]}


ElementSpec = float | Uniform | tuple[float, ...]
"""A fixed number, a :class:`Uniform` or a tuple with one value per target."""

SPEC_ALLOWED = "a number, {uniform: [lo, hi]} or a list with one number per target"


class _SpecMarker:
    """Marks an :data:`ElementSpec` field for the schema walker (keys allowed: ``uniform``)."""


def spec_bounds(spec: ElementSpec) -> tuple[float, float]:
    """Lowest and highest value an element spec can produce.

    Args:
        spec: a fixed number, a :class:`Uniform` or a tuple with one value per target.

    Returns:
        ``(lowest, highest)``.

    Example:
        >>> spec_bounds(Uniform(1.0, 2.0)), spec_bounds((3.0, 1.0, 2.0)), spec_bounds(5)
        ((1.0, 2.0), (1.0, 3.0), (5.0, 5.0))
    """
    if isinstance(spec, Uniform):
        return spec.lo, spec.hi
    if isinstance(spec, tuple):
        return min(spec), max(spec)
    return float(spec), float(spec)


def _spec_validator(interval: Interval) -> Callable[[Any], ElementSpec]:
    def validate(value: Any) -> ElementSpec:
        if isinstance(value, Uniform):
            value = value.to_dict()
        if _is_number(value):
            return _check_number(value, interval)
        if isinstance(value, dict):
            return _check_uniform(value, interval)
        items = _as_list(value)
        if items is None:
            _fail(("", f"got {describe(value)}; allowed: {SPEC_ALLOWED}"))
        if not items:
            _fail(("", f"got an empty list; allowed: {SPEC_ALLOWED}"))
        return _check_numbers(items, interval)

    return validate


def _check_uniform(value: dict, interval: Interval) -> Uniform:
    unknown = [k for k in value if k != "uniform"]
    if unknown:
        _fail((f".{unknown[0]}", f"unknown key {unknown[0]!r}; allowed: {SPEC_ALLOWED}"))
    if "uniform" not in value:
        _fail(("", f"got an empty mapping; allowed: {SPEC_ALLOWED}"))
    bounds = _as_list(value["uniform"])
    if bounds is None or len(bounds) != 2:
        got = describe(value["uniform"])
        _fail((".uniform", f"got {got}; allowed: exactly 2 numbers [lo, hi] with lo <= hi"))
    lo, hi = _check_numbers(bounds, interval, ".uniform")
    if lo > hi:
        _fail((".uniform", f"got [{_fmt_num(lo)}, {_fmt_num(hi)}]; allowed: lo <= hi"))
    return Uniform(lo, hi)


def _spec_serializer(spec: ElementSpec) -> Any:
    if isinstance(spec, Uniform):
        return spec.to_dict()
    if isinstance(spec, tuple):
        return list(spec)
    return spec


def spec_field(interval: Interval = ANY) -> Any:
    """Annotated type of an element field (an :data:`ElementSpec`: a number,
    ``{uniform: [lo, hi]}`` or one number per target) whose values must lie in ``interval``.

    Args:
        interval: the allowed range of every value (and of both uniform bounds).

    Returns:
        The ``Annotated`` type, with its validator, its serializer (back to the YAML form)
        and the marker the schema walker reads.

    Example:
        >>> from pydantic import TypeAdapter
        >>> spec = TypeAdapter(spec_field(POSITIVE))
        >>> spec.validate_python({"uniform": [1, 2]}), spec.validate_python([1, 2])
        (Uniform(lo=1.0, hi=2.0), (1.0, 2.0))
        >>> spec.validate_python(-1)
        Traceback (most recent call last):
        ...
        pydantic_core._pydantic_core.ValidationError: 1 validation error for ...
        ...got -1; allowed: a number > 0...
    """
    return Annotated[
        ElementSpec,
        PlainValidator(_spec_validator(interval)),
        PlainSerializer(_spec_serializer),
        _SpecMarker(),
    ]


# Field types (module-level aliases so that the string annotations resolve to plain names).
SmaSpec = spec_field(POSITIVE)
EccSpec = spec_field(Interval(0.0, 1.0, hi_open=True))
AngleSpec = spec_field(ANY)
ScaleSpec = spec_field(POSITIVE)
