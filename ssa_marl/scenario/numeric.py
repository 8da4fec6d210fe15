"""Scenario numbers: the custom validation error, the rendering of offending values, the
number, vector and range validators, and the annotated number types of the scenario's fields
(:data:`Latitude`, :data:`PositiveNumber`, :data:`OptionalPositive`, ...).

The sections of :mod:`ssa_marl.scenario.schema` validate in pydantic's strict mode, where a flag
or a count is pydantic's own type (``true`` is not a number, ``10.0`` is not a count). Numbers
and lists of numbers have small validators here instead, which reject ``nan``/``inf``, report
every bad list item and state the allowed :class:`Interval`, as ``(relative path, "got ...;
allowed: ...")`` problems of one pydantic error (:data:`CUSTOM_ERROR_TYPE`), which the loader
words. The element specifications (:mod:`ssa_marl.scenario.specs`) and the names and choices
(:mod:`ssa_marl.scenario.names`) are built on these validators.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable
from dataclasses import dataclass
from typing import Annotated, Any, NoReturn

import numpy as np
from pydantic import Field, PlainSerializer, PlainValidator
from pydantic_core import PydanticCustomError

from ssa_marl.physics.constants import EARTH_RADIUS_KM

STATE_DIM = 6
"""Dimension of the filter state (x, y, z, vx, vy, vz) the diagonals refer to."""

CUSTOM_ERROR_TYPE = "ssa_scenario"
"""pydantic error type raised by the scenario's validators (these, and those of
:mod:`ssa_marl.scenario.specs` and :mod:`ssa_marl.scenario.names`); its ``ctx["problems"]``
holds the list of ``(relative path, message)`` pairs, the path relative to the error's ``loc``."""


def _fail(*problems: tuple[str, str]) -> NoReturn:
    """Raise the custom pydantic error carrying ``(relative path, message)`` problems."""
    raise PydanticCustomError(
        CUSTOM_ERROR_TYPE, "{summary}", {"summary": problems[0][1], "problems": list(problems)}
    )


def _problems_of(exc: PydanticCustomError) -> list[tuple[str, str]]:
    """The ``(relative path, message)`` problems of an error raised by :func:`_fail` (any
    other error, which has no problems, is raised again)."""
    if exc.context is None:
        raise exc
    return exc.context["problems"]


# --------------------------------------------------------------------------------------------
# Formatting of offending values


def describe(value: Any) -> str:
    """Short YAML-flavoured rendering of a value for error messages (``got ...``).

    Args:
        value: any value read from YAML or given in Python.

    Returns:
        ``null``, ``true (a boolean)``, a quoted string (cut at 40 characters), a number,
        a short list of numbers, or a description such as ``a mapping with keys ...`` or
        ``a list of 10 values``.

    Example:
        >>> describe(None), describe(True), describe("abc"), describe(1.5)
        ('null', 'true (a boolean)', "'abc' (a string)", '1.5')
        >>> describe([1, 2.5]), describe(list(range(10))), describe({"a": 1})
        ('[1, 2.5]', 'a list of 10 values', 'a mapping with keys a')
    """
    if value is None:
        return "null"
    if isinstance(value, (bool, np.bool_)):
        return f"{str(bool(value)).lower()} (a boolean)"
    if isinstance(value, str):
        text = value if len(value) <= 40 else value[:37] + "..."
        return f"{text!r} (a string)"
    if _is_number(value):
        return repr(float(value)) if isinstance(value, float) else repr(value)
    if isinstance(value, dict):
        keys = ", ".join(str(k) for k in list(value)[:8])
        return f"a mapping with keys {keys}" if value else "an empty mapping"
    if isinstance(value, (list, tuple, np.ndarray)):
        items = list(value)
        if not items:
            return "an empty list"
        if len(items) <= 6 and all(_is_number(v) for v in items):
            return "[" + ", ".join(describe(v) for v in items) + "]"
        return f"a list of {len(items)} values"
    return f"a {type(value).__name__}"


def _fmt_num(x: float) -> str:
    return repr(int(x)) if float(x).is_integer() and abs(x) < 1e15 else repr(float(x))


def _is_number(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def _as_list(value: Any) -> list | None:
    if isinstance(value, (list, tuple)):
        return list(value)
    if isinstance(value, np.ndarray) and value.ndim == 1:
        return value.tolist()
    return None


# --------------------------------------------------------------------------------------------
# Leaf validators


@dataclass(frozen=True)
class Interval:
    """Allowed range of a number; ``None`` means unbounded on that side.

    Attributes:
        lo: the lower bound, or ``None``.
        hi: the upper bound, or ``None``.
        lo_open: the lower bound itself is excluded.
        hi_open: the upper bound itself is excluded.
        note: a remark appended to the range's wording in messages.

    Example:
        >>> unit = Interval(0.0, 1.0, hi_open=True)
        >>> str(unit), unit.contains(0.0), unit.contains(1.0)
        ('a number in [0, 1)', True, False)
    """

    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    note: str = ""

    def contains(self, x: float) -> bool:
        """Whether the number ``x`` lies in the range (open bounds excluded)."""
        if self.lo is not None and (x <= self.lo if self.lo_open else x < self.lo):
            return False
        return not (self.hi is not None and (x >= self.hi if self.hi_open else x > self.hi))

    def __str__(self) -> str:
        if self.lo is not None and self.hi is not None:
            text = (
                f"a number in {'(' if self.lo_open else '['}{_fmt_num(self.lo)}, "
                f"{_fmt_num(self.hi)}{')' if self.hi_open else ']'}"
            )
        elif self.lo is not None:
            text = f"a number {'>' if self.lo_open else '>='} {_fmt_num(self.lo)}"
        elif self.hi is not None:
            text = f"a number {'<' if self.hi_open else '<='} {_fmt_num(self.hi)}"
        else:
            text = "a finite number"
        return f"{text} {self.note}" if self.note else text


ANY = Interval()
POSITIVE = Interval(lo=0.0, lo_open=True)
NON_NEGATIVE = Interval(lo=0.0)


def _check_number(value: Any, interval: Interval, sub: str = "") -> float:
    if not _is_number(value):
        _fail((sub, f"got {describe(value)}; allowed: {interval}"))
    x = float(value)
    if not math.isfinite(x):
        allowed = str(interval) if interval == ANY else f"{interval} (finite)"
        _fail((sub, f"got {x!r}; allowed: {allowed}"))
    if not interval.contains(x):
        _fail((sub, f"got {describe(value)}; allowed: {interval}"))
    return x


def _check_numbers(items: list, interval: Interval, prefix: str = "") -> tuple[float, ...]:
    """Check every item, reporting all bad ones (paths ``prefix[i]``)."""
    problems, out = [], []
    for i, item in enumerate(items):
        try:
            out.append(_check_number(item, interval, f"{prefix}[{i}]"))
        except PydanticCustomError as exc:
            problems.extend(_problems_of(exc))
    if problems:
        _fail(*problems)
    return tuple(out)


def _number_validator(interval: Interval) -> Callable[[Any], float]:
    def validate(value: Any) -> float:
        return _check_number(value, interval)

    return validate


def _vector_validator(length: int, interval: Interval) -> Callable[[Any], tuple[float, ...]]:
    def validate(value: Any) -> tuple[float, ...]:
        items = _as_list(value)
        if items is None:
            _fail(("", f"got {describe(value)}; allowed: a list of {length} numbers ({interval})"))
        if len(items) != length:
            _fail(
                (
                    "",
                    f"got {len(items)} values; allowed: exactly {length} numbers "
                    "(x, y, z, vx, vy, vz)",
                )
            )
        return _check_numbers(items, interval)

    return validate


def number_field(interval: Interval = ANY) -> Any:
    """Annotated type of a finite number in ``interval`` (an integer is read as a float;
    booleans, ``nan`` and ``inf`` are refused).

    Args:
        interval: the allowed range.

    Returns:
        The ``Annotated`` float type with its validator.

    Example:
        >>> from pydantic import TypeAdapter
        >>> TypeAdapter(number_field(Interval(-90.0, 90.0))).validate_python(45)
        45.0
    """
    return Annotated[float, PlainValidator(_number_validator(interval))]


def integer_field(lo: int) -> Any:
    """A strict integer >= ``lo`` (pydantic's own check: ``10.0`` and ``true`` are refused).

    Args:
        lo: the smallest allowed value.

    Returns:
        The ``Annotated`` int type with its bound.

    Example:
        >>> from pydantic import TypeAdapter
        >>> TypeAdapter(integer_field(1)).validate_python(3, strict=True)
        3
    """
    return Annotated[int, Field(ge=lo)]


def vector_field(interval: Interval, length: int = STATE_DIM) -> Any:
    """Annotated type of a list of exactly ``length`` numbers in ``interval`` (e.g. a
    diagonal of the filter's 6-dimensional state), stored as a tuple, written as a list.

    Args:
        interval: the allowed range of every number.
        length: the number of values.

    Returns:
        The ``Annotated`` tuple type with its validator and serializer.

    Example:
        >>> from pydantic import TypeAdapter
        >>> TypeAdapter(vector_field(NON_NEGATIVE)).validate_python([1, 1, 1, 0, 0, 0])
        (1.0, 1.0, 1.0, 0.0, 0.0, 0.0)
    """
    return Annotated[
        tuple[float, ...],
        PlainValidator(_vector_validator(length, interval)),
        PlainSerializer(list),
    ]


def _optional_range_validator(interval: Interval) -> Callable[[Any], tuple[float, ...] | None]:
    def validate(value: Any) -> tuple[float, ...] | None:
        if value is None:
            return None
        items = _as_list(value)
        if items is None or len(items) != 2:
            _fail(("", f"got {describe(value)}; allowed: [low, high], two numbers ({interval}), "
                       "or null"))  # fmt: skip
        return _check_numbers(items, interval)

    return validate


def optional_range_field(interval: Interval) -> Any:
    """Annotated type of an optional ``[low, high]`` pair of numbers in ``interval`` (limits
    of an angle), stored as a tuple, written as a list; ``null`` for no limit.

    Args:
        interval: the allowed range of both numbers.

    Returns:
        The ``Annotated`` type with its validator and serializer.

    Example:
        >>> from pydantic import TypeAdapter
        >>> TypeAdapter(optional_range_field(Interval(-90.0, 90.0))).validate_python([10, 80])
        (10.0, 80.0)
    """
    return Annotated[
        tuple[float, ...] | None,
        PlainValidator(_optional_range_validator(interval)),
        PlainSerializer(lambda v: None if v is None else list(v)),
    ]


def _optional_positive_list(value: Any) -> tuple[float, ...] | None:
    if value is None:
        return None
    items = _as_list(value)
    if items is None:
        _fail(("", f"got {describe(value)}; allowed: a list of numbers > 0, or null"))
    return _check_numbers(items, POSITIVE)


# --------------------------------------------------------------------------------------------
# Field types (module-level aliases so that the string annotations resolve to plain names)

Latitude = number_field(Interval(-90.0, 90.0))
Longitude = number_field(Interval(-180.0, 360.0))
Altitude = number_field(Interval(lo=-EARTH_RADIUS_KM, lo_open=True))
Elevation = number_field(Interval(0.0, 90.0, hi_open=True))
AnyNumber = number_field(ANY)
PositiveNumber = number_field(POSITIVE)
Kappa = number_field(Interval(lo=-STATE_DIM, lo_open=True, note="(so that alpha^2*(6+kappa) > 0)"))
Count = integer_field(1)
Diagonal = vector_field(NON_NEGATIVE)
OptionalPositive = Annotated[
    float | None,
    PlainValidator(lambda v: None if v is None else _check_number(v, POSITIVE)),
]
SunElevation = number_field(Interval(-90.0, 90.0))
ExclusionAngle = number_field(Interval(0.0, 180.0, hi_open=True))
Fraction = number_field(Interval(0.0, 1.0))
NonNegativeNumber = number_field(NON_NEGATIVE)
HalfAngle = number_field(Interval(0.0, 180.0, lo_open=True))
AzimuthLimits = optional_range_field(Interval(-360.0, 360.0))
ElevationLimits = optional_range_field(Interval(-90.0, 90.0))
Azimuth = number_field(Interval(-360.0, 360.0))
SignedElevation = number_field(Interval(-90.0, 90.0))
NoiseStd = Annotated[
    tuple[float, ...] | None,
    PlainValidator(_optional_positive_list),
    PlainSerializer(lambda v: None if v is None else list(v)),
]
OptionalNumber = Annotated[
    float | None, PlainValidator(lambda v: None if v is None else _check_number(v, ANY))
]
OptionalPositiveStd = OptionalPositive
