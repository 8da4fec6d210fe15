"""Scenario schema: one frozen pydantic model per YAML section.

Every leaf value is checked by a small validator from this module (not by pydantic's own
coercion), so that booleans are never numbers, ``10.0`` is not a count, ``nan``/``inf`` are
rejected and each problem is reported as ``(relative path, "got ...; allowed: ...")``. The
loader (:mod:`ssa_marl.scenario.loader`) turns pydantic's error list into one
:class:`ScenarioError` whose lines name the source, the dotted YAML path and what is allowed.

Units are in the key names (``_deg``, ``_km``, ``_s``, ``_km2``); angles stay in degrees here
and are converted to radians by :mod:`ssa_marl.scenario.sampling`.
"""

from __future__ import annotations

import datetime
import math
import numbers
import typing
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Annotated, Any, Literal, NamedTuple, NoReturn

import numpy as np
from pydantic import (
    BaseModel,
    ConfigDict,
    PlainSerializer,
    PlainValidator,
    PrivateAttr,
    model_validator,
)
from pydantic_core import PydanticCustomError

from ssa_marl.physics.constants import EARTH_RADIUS_KM

STATE_DIM = 6
"""Dimension of the filter state (x, y, z, vx, vy, vz) the diagonals refer to."""

CUSTOM_ERROR_TYPE = "ssa_scenario"
"""pydantic error type raised by the validators here; its ``ctx["problems"]`` holds the list of
``(relative path, message)`` pairs, the path relative to the error's ``loc``."""


# --------------------------------------------------------------------------------------------
# Errors


class Problem(NamedTuple):
    """One problem in a scenario: where it came from, the YAML path and what is wrong."""

    source: str  # e.g. "scenario 'x.yaml'" or "overrides"
    path: str  # dotted YAML path with list indices, e.g. "sensors.sites[1].lat_deg"; may be ""
    message: str  # "got ...; allowed: ..."

    def __str__(self) -> str:
        if self.path:
            return f"{self.source}: {self.path}: {self.message}"
        return f"{self.source}: {self.message}"


class ScenarioError(ValueError):
    """Invalid scenario file, mapping or override; one line per problem.

    Attributes: ``problems`` (list of :class:`Problem`), ``path`` (the first problem's path).
    """

    def __init__(self, problems: Sequence[Problem] | str):
        if isinstance(problems, str):
            problems = [Problem("scenario", "", problems)]
        self.problems: list[Problem] = list(problems)
        super().__init__("\n".join(str(p) for p in self.problems))

    @property
    def path(self) -> str:
        return self.problems[0].path if self.problems else ""

    def __reduce__(self) -> tuple:  # keep the problems across pickling (subprocess envs)
        return (type(self), (self.problems,))


def _fail(*problems: tuple[str, str]) -> NoReturn:
    """Raise the custom pydantic error carrying ``(relative path, message)`` problems."""
    raise PydanticCustomError(
        CUSTOM_ERROR_TYPE, "{summary}", {"summary": problems[0][1], "problems": list(problems)}
    )


# --------------------------------------------------------------------------------------------
# Formatting of offending values


def describe(value: Any) -> str:
    """Short YAML-flavoured rendering of a value for error messages (``got ...``)."""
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
    """Allowed range of a number; ``None`` means unbounded on that side."""

    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    note: str = ""

    def contains(self, x: float) -> bool:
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
            problems.extend(exc.context["problems"])
    if problems:
        _fail(*problems)
    return tuple(out)


def _number_validator(interval: Interval) -> Callable[[Any], float]:
    def validate(value: Any) -> float:
        return _check_number(value, interval)

    return validate


def _integer_validator(lo: int) -> Callable[[Any], int]:
    def validate(value: Any) -> int:
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
            _fail(("", f"got {describe(value)}; allowed: an integer >= {lo}"))
        if value < lo:
            _fail(("", f"got {value}; allowed: an integer >= {lo}"))
        return int(value)

    return validate


def _string_validator(value: Any) -> str:
    if not isinstance(value, str) or not value.strip():
        _fail(("", f"got {describe(value)}; allowed: a non-empty string"))
    return value


def _choice_validator(*choices: str) -> Callable[[Any], str]:
    allowed = " | ".join(repr(c) for c in choices)

    def validate(value: Any) -> str:
        if not isinstance(value, str) or value not in choices:
            got = repr(value) if isinstance(value, str) else describe(value)
            _fail(("", f"got {got}; allowed: {allowed}"))
        return value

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


# --------------------------------------------------------------------------------------------
# Element specifications: a number, {uniform: [lo, hi]} or one value per target


@dataclass(frozen=True)
class Uniform:
    """Continuous uniform distribution on ``[lo, hi)``; drawn once per target."""

    lo: float
    hi: float

    def to_dict(self) -> dict[str, list[float]]:
        return {"uniform": [self.lo, self.hi]}


ElementSpec = float | Uniform | tuple[float, ...]
"""A fixed number, a :class:`Uniform` or a tuple with one value per target."""

SPEC_ALLOWED = "a number, {uniform: [lo, hi]} or a list with one number per target"


class _SpecMarker:
    """Marks an :data:`ElementSpec` field for the schema walker (keys allowed: ``uniform``)."""


def spec_bounds(spec: ElementSpec) -> tuple[float, float]:
    """Lowest and highest value a spec can produce."""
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
    """Annotated type of an element field whose values must lie in ``interval``."""
    return Annotated[
        ElementSpec,
        PlainValidator(_spec_validator(interval)),
        PlainSerializer(_spec_serializer),
        _SpecMarker(),
    ]


def number_field(interval: Interval = ANY) -> Any:
    return Annotated[float, PlainValidator(_number_validator(interval))]


def integer_field(lo: int) -> Any:
    return Annotated[int, PlainValidator(_integer_validator(lo))]


def vector_field(interval: Interval, length: int = STATE_DIM) -> Any:
    return Annotated[
        tuple[float, ...],
        PlainValidator(_vector_validator(length, interval)),
        PlainSerializer(list),
    ]


def choice_field(*choices: str) -> Any:
    return Annotated[Literal[choices], PlainValidator(_choice_validator(*choices))]


Text = Annotated[str, PlainValidator(_string_validator)]


def _optional_positive_list(value: Any) -> tuple[float, ...] | None:
    if value is None:
        return None
    items = _as_list(value)
    if items is None:
        _fail(("", f"got {describe(value)}; allowed: a list of numbers > 0, or null"))
    return _check_numbers(items, POSITIVE)


NoiseStd = Annotated[
    tuple[float, ...] | None,
    PlainValidator(_optional_positive_list),
    PlainSerializer(lambda v: None if v is None else list(v)),
]
MeasurementName = choice_field("full_state", "range_az_el", "ra_dec")
EarthName = choice_field("dissertation", "wgs84")


def parse_epoch(value: Any) -> datetime.datetime:
    """A UTC moment from an ISO 8601 string (``2024-06-01T00:00:00Z``) or a datetime."""
    if isinstance(value, datetime.datetime):
        moment = value
    elif isinstance(value, str):
        try:
            moment = datetime.datetime.fromisoformat(value.strip().replace("Z", "+00:00"))
        except ValueError:
            _fail(("", f"got {value!r}; allowed: an ISO 8601 UTC time, e.g. 2024-06-01T00:00:00Z"))
    else:
        _fail(("", f"got {describe(value)}; allowed: an ISO 8601 UTC time or null"))
    if moment.tzinfo is None:
        moment = moment.replace(tzinfo=datetime.timezone.utc)
    return moment.astimezone(datetime.timezone.utc)


def _epoch_validator(value: Any) -> str | None:
    if value is None:
        return None
    return parse_epoch(value).strftime("%Y-%m-%dT%H:%M:%S.%fZ").replace(".000000Z", "Z")


Epoch = Annotated[str | None, PlainValidator(_epoch_validator)]

# Field types (module-level aliases so that the string annotations resolve to plain names).
Latitude = number_field(Interval(-90.0, 90.0))
Longitude = number_field(Interval(-180.0, 360.0))
Altitude = number_field(Interval(lo=-EARTH_RADIUS_KM, lo_open=True))
Elevation = number_field(Interval(0.0, 90.0, hi_open=True))
AnyNumber = number_field(ANY)
PositiveNumber = number_field(POSITIVE)
Kappa = number_field(Interval(lo=-STATE_DIM, lo_open=True, note="(so that alpha^2*(6+kappa) > 0)"))
Count = integer_field(1)
Diagonal = vector_field(NON_NEGATIVE)
SmaSpec = spec_field(POSITIVE)
EccSpec = spec_field(Interval(0.0, 1.0, hi_open=True))
AngleSpec = spec_field(ANY)
ScaleSpec = spec_field(POSITIVE)
EstimateError = choice_field("sampled", "none")
SquareRoot = choice_field("cholesky", "dissertation")
PropagatorName = choice_field("two_body", "j2")
TruthPropagatorName = choice_field("two_body", "j2", "sgp4")
Forecast = choice_field("open_loop", "closed_loop")
OptionalPositive = Annotated[
    float | None,
    PlainValidator(lambda v: None if v is None else _check_number(v, POSITIVE)),
]


def _bool_validator(value: Any) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        _fail(("", f"got {describe(value)}; allowed: true | false"))
    return bool(value)


Flag = Annotated[bool, PlainValidator(_bool_validator)]
OptionalFlag = Annotated[
    bool | None, PlainValidator(lambda v: None if v is None else _bool_validator(v))
]

# --------------------------------------------------------------------------------------------
# Names of observation features and reward components (implemented in ssa_marl.features and
# ssa_marl.rewards; a test checks that the registries there match these lists).

CATALOGUE_FEATURES = (
    "covariance_diagonals",  # Table 3.2: diag(P), [N, 6]
    "windows_remaining",  # Table 5.1, Eq. 5.4
    "time_to_next_window",  # Table 5.1, Eq. 5.10 (s)
    "custody_proximity",  # Table 5.1, Eq. 5.13 (km^2)
    "custody_proximity_rate",  # its time derivative (km^2/s)
    "staleness",  # Table 5.1, Eq. 5.14 (s)
    "covariance_trace",  # Table 5.1: tr(P_1:3) (km^2)
    "covariance_trace_rate",  # its time derivative (km^2/s)
    "custody",  # Eq. 5.1, binary
    "pass_steps_remaining",  # forecast steps left in the current pass (new; forecast_greedy)
    "gap_after_pass",  # forecast time from the end of that pass to the next window (s; new)
)
SENSOR_FEATURES = (
    "visibility_discrete",  # Table 3.2, Eq. 3.1: estimated visibility map, binary
    "visibility",  # Table 5.1, Eq. 5.2-5.3: continuous estimated visibility (rad)
    "visibility_rate",  # its time derivative (rad/s)
    "action_mask",  # Table 5.1: the agent's action mask column, N + 1 values
)
FEATURE_NAMES = CATALOGUE_FEATURES + SENSOR_FEATURES
CUSTODY_FEATURES = ("custody_proximity", "custody_proximity_rate", "custody")

DISSERTATION_SCALE = {
    "covariance_diagonals": 1.0e-4,  # Sec. 3.5 preprocessor
    "action_mask": 1.0,  # Table 5.7 from here on
    "visibility": 1.0,
    "visibility_rate": 1.0e-3,
    "windows_remaining": 1.0e-1,
    "time_to_next_window": 1.0e-3,
    "custody_proximity": 1.0e-3,
    "custody_proximity_rate": 1.0,
    "staleness": 1.0e-3,
    "covariance_trace": 1.0e-3,
    "covariance_trace_rate": 1.0e-1,
}
"""Feature scale factors of the dissertation: Table 5.7, and 1e-4 on diag(P) (Sec. 3.5)."""

REWARD_PARAMETERS: dict[str, dict[str, float]] = {
    "mean_trace_sigmoid": {"x0": 5.0e3, "k": -1.0e-5, "scale": 1.0},  # Eq. 3.4-3.6, Table 3.3
    "median_trace_sigmoid": {"x0": 1.0e4, "k": -1.0e-4, "scale": 1.0},  # Eq. 5.21, Table 5.3
    "active_action_subsidy": {"epsilon": 0.1},  # Eq. 3.7, Table 3.3
    "invalid_action_penalty": {"epsilon": 0.1},  # Eq. 3.9, Table 3.3
    "custody_fraction": {},  # Eq. 5.22
    "information_gain": {},  # Eq. 5.23 (nats)
}
"""Reward components and their parameters with defaults (dissertation tables)."""
REWARD_COMPONENTS = tuple(REWARD_PARAMETERS)
PER_SENSOR_COMPONENTS = ("active_action_subsidy", "invalid_action_penalty", "information_gain")


def _feature_list_validator(value: Any) -> tuple[str, ...]:
    items = _as_list(value)
    allowed = " | ".join(FEATURE_NAMES)
    if items is None or not items:
        _fail(("", f"got {describe(value)}; allowed: a non-empty list of {allowed}"))
    problems = []
    for i, item in enumerate(items):
        if not isinstance(item, str) or item not in FEATURE_NAMES:
            got = repr(item) if isinstance(item, str) else describe(item)
            problems.append((f"[{i}]", f"got {got}; allowed: {allowed}"))
        elif item in items[:i]:
            problems.append((f"[{i}]", f"got {item!r} twice; allowed: each feature once"))
    if problems:
        _fail(*problems)
    return tuple(items)


def _scale_validator(value: Any) -> str | tuple[tuple[str, float], ...]:
    allowed = "'none' | 'dissertation' | a mapping of feature name to a positive factor"
    if isinstance(value, str):
        if value not in ("none", "dissertation"):
            _fail(("", f"got {value!r}; allowed: {allowed}"))
        return value
    if isinstance(value, tuple):  # already validated (a frozen mapping)
        value = dict(value)
    if not isinstance(value, dict):
        _fail(("", f"got {describe(value)}; allowed: {allowed}"))
    problems, out = [], []
    for key, factor in value.items():
        if key not in FEATURE_NAMES:
            problems.append(
                (f".{key}", f"unknown feature {key!r}; allowed: {' | '.join(FEATURE_NAMES)}")
            )
            continue
        try:
            out.append((key, _check_number(factor, POSITIVE, f".{key}")))
        except PydanticCustomError as exc:
            problems.extend(exc.context["problems"])
    if problems:
        _fail(*problems)
    return tuple(out)


def _scale_serializer(value: str | tuple[tuple[str, float], ...]) -> Any:
    return value if isinstance(value, str) else dict(value)


FeatureList = Annotated[
    tuple[str, ...], PlainValidator(_feature_list_validator), PlainSerializer(list)
]
Scale = Annotated[
    str | tuple[tuple[str, float], ...],
    PlainValidator(_scale_validator),
    PlainSerializer(_scale_serializer),
]
Transform = choice_field("linear", "symlog")
_invalid_action_choice = _choice_validator("raise", "null")


def _invalid_action_validator(value: Any) -> str:
    # YAML reads a bare ``null`` (``on_invalid_action: null``, ``--set ...=null``) as None.
    return "null" if value is None else _invalid_action_choice(value)


InvalidActionHandling = Annotated[
    Literal["raise", "null"], PlainValidator(_invalid_action_validator)
]
ComponentName = choice_field(*REWARD_COMPONENTS)
Combine = choice_field("sum", "zscore")
Credit = choice_field("team", "local")
OptionalNumber = Annotated[
    float | None, PlainValidator(lambda v: None if v is None else _check_number(v, ANY))
]
OptionalPositiveStd = OptionalPositive


# --------------------------------------------------------------------------------------------
# Sections


class Section(BaseModel):
    """Base of every section: frozen, unknown keys rejected."""

    model_config = ConfigDict(frozen=True, extra="forbid")


MEASURED_COMPONENTS = {"full_state": 6, "range_az_el": 3, "ra_dec": 2}


class Measurement(Section):
    """What a site measures (``ssa_marl.estimation.measurement``): ``full_state`` (the
    dissertation's; ``noise_std`` null takes ``filter.measurement_noise_diag``), ``range_az_el``
    (radar: km, rad, rad, and km/s with ``range_rate``) or ``ra_dec`` (optical: rad, rad)."""

    model: MeasurementName = "full_state"
    noise_std: NoiseStd = None
    range_rate: Flag = False

    @model_validator(mode="after")
    def _check_components(self) -> Measurement:
        expected = MEASURED_COMPONENTS[self.model] + int(self.range_rate)
        if self.range_rate and self.model != "range_az_el":
            _fail((".range_rate", f"got true for {self.model}; allowed: only with range_az_el"))
        if self.noise_std is None and self.model != "full_state":
            _fail((".noise_std", f"{self.model} needs {expected} standard deviations"))
        if self.noise_std is not None and len(self.noise_std) != expected:
            units = {"full_state": "x, y, z km, vx, vy, vz km/s",
                     "range_az_el": "range km, azimuth rad, elevation rad"
                     + (", range rate km/s" if self.range_rate else ""),
                     "ra_dec": "right ascension rad, declination rad"}[self.model]  # fmt: skip
            _fail(
                (
                    ".noise_std",
                    f"got {len(self.noise_std)} values; allowed: {expected} ({units})",
                )
            )
        return self


class Site(Section):
    """An Earth-fixed sensor site on the spherical Earth (Table 3.1, Table 5.4)."""

    name: Text
    lat_deg: Latitude
    lon_deg: Longitude
    alt_km: Altitude = 0.0
    measurement: Measurement = Measurement()


class Sensors(Section):
    """Ground sensors; a target is visible above ``min_elevation_deg`` (0 = horizon).

    ``measurement_requires_visibility: false`` reproduces the dissertation's Chapter 3 code, in
    which a tasked target is measured even when it is truly below the horizon.
    """

    min_elevation_deg: Elevation = 0.0
    measurement_requires_visibility: Flag = True
    sites: tuple[Site, ...]

    @model_validator(mode="after")
    def _check_sites(self) -> Sensors:
        if not self.sites:
            _fail((".sites", "got an empty list; allowed: at least one site"))
        seen: dict[str, int] = {}
        problems = []
        for i, site in enumerate(self.sites):
            if site.name in seen:
                problems.append(
                    (
                        f".sites[{i}].name",
                        f"got {site.name!r}, already used by sites[{seen[site.name]}]; "
                        "allowed: unique site names",
                    )
                )
            seen.setdefault(site.name, i)
        if problems:
            _fail(*problems)
        return self


ELEMENT_KEYS = ("sma_km", "ecc", "inc_deg", "raan_deg", "argp_deg", "arg_lat_deg")
"""Element keys in draw order (this order defines reproducibility; see sampling)."""


class Elements(Section):
    """Initial orbital elements of the targets; each a number, a uniform or a list."""

    sma_km: SmaSpec
    ecc: EccSpec = 0.0
    inc_deg: AngleSpec
    raan_deg: AngleSpec
    argp_deg: AngleSpec = 0.0
    arg_lat_deg: AngleSpec


class Targets(Section):
    """The catalogue of resident space objects (RSOs)."""

    count: Count
    elements: Elements | None = None
    tle_file: Text | None = None

    @model_validator(mode="after")
    def _check_lengths(self) -> Targets:
        if (self.elements is None) == (self.tle_file is None):
            _fail(("", "give either elements (sampled orbits) or tle_file (a TLE catalogue)"))
        if self.tle_file is not None:
            return self._check_tle_file()
        problems = []
        for key in ELEMENT_KEYS:
            spec = getattr(self.elements, key)
            if isinstance(spec, tuple) and len(spec) != self.count:
                problems.append(
                    (
                        f".elements.{key}",
                        f"got a list of {len(spec)} values; allowed: a number, a uniform or "
                        f"a list of targets.count = {self.count} values",
                    )
                )
        if problems:
            _fail(*problems)
        return self

    def _check_tle_file(self) -> Targets:
        from ssa_marl.physics.tle import read_tle_file
        from ssa_marl.scenario.files import resolve_data_file

        path = resolve_data_file(self.tle_file)
        try:
            available = len(read_tle_file(path))
        except (OSError, ValueError) as exc:
            _fail((".tle_file", f"cannot read {str(path)!r}: {exc}"))
        if self.count > available:
            _fail((".count", f"got {self.count}; allowed: at most the {available} element sets "
                             f"of {self.tle_file}"))  # fmt: skip
        return self


class SigmaPoints(Section):
    """Unscented-transform parameters (Wan & van der Merwe scaling)."""

    alpha: PositiveNumber = 1.0e-3
    beta: AnyNumber = 2.0
    kappa: Kappa = -3.0

    @model_validator(mode="after")
    def _check_lambda(self) -> SigmaPoints:
        if not self.alpha**2 * (STATE_DIM + self.kappa) > 0:
            _fail(
                (
                    ".alpha",
                    f"alpha^2*(6+kappa) = {self.alpha**2 * (STATE_DIM + self.kappa)!r}; "
                    "allowed: alpha^2*(6+kappa) > 0",
                )
            )
        return self


class Filter(Section):
    """Unscented Kalman filter bank settings; diagonals in km^2 and km^2/s^2."""

    process_noise_diag: Diagonal
    measurement_noise_diag: Diagonal = (0.0,) * STATE_DIM
    initial_covariance_diag: Diagonal
    initial_covariance_scale: ScaleSpec = 1.0
    initial_estimate_error: EstimateError = "sampled"
    sigma_points: SigmaPoints = SigmaPoints()
    square_root: SquareRoot = "cholesky"
    dynamics: PropagatorName = "two_body"


class Earth(Section):
    """The Earth model (``ssa_marl.physics.earth``): ``dissertation`` (a sphere turning at
    7.27e-5 rad/s from ``greenwich_angle_deg``, Eq. 5.3 visibility) or ``wgs84`` (geodetic
    sites, IERS rate, sidereal angle of ``epoch``, true topocentric elevation)."""

    model: EarthName = "dissertation"


class Truth(Section):
    """How the true orbits move: ``propagator`` (``two_body``, the dissertation's, or ``j2``),
    chosen apart from ``filter.dynamics`` so that a filter can run with the wrong model; with
    ``process_noise`` the truth is perturbed by N(0, Q) (``filter.process_noise_diag``) every
    step, the model the filter assumes."""

    propagator: TruthPropagatorName = "two_body"
    process_noise: Flag = False


class Observation(Section):
    """What each sensor agent observes (Tables 3.2, 5.1, 5.7); see docs/environment.md."""

    features: FeatureList = ("covariance_diagonals", "visibility_discrete")
    scale: Scale = "none"
    share_other_sensors: Flag = False
    transform: Transform = "linear"
    clip: PositiveNumber = 1.0e30

    def scale_factors(self) -> dict[str, float]:
        """Factor per selected feature (1 where the scale does not name it)."""
        if self.scale == "dissertation":
            table = DISSERTATION_SCALE
        elif self.scale == "none":
            table = {}
        else:
            table = dict(self.scale)
        return {name: float(table.get(name, 1.0)) for name in self.features}


class Masks(Section):
    """Action-mask layers (Eq. 3.8, 5.15-5.18) and how masked actions are handled."""

    visibility: Flag = True
    wasted_action: Flag = False
    custody: Flag = False
    enforce: Flag = True
    on_invalid_action: InvalidActionHandling = "null"


class RewardComponent(Section):
    """One reward component with its parameters; unset parameters take the defaults of
    :data:`REWARD_PARAMETERS`. ``mean`` and ``std`` are the z-score coefficients (Eq. 5.24)."""

    name: ComponentName
    x0: OptionalNumber = None
    k: OptionalNumber = None
    scale: OptionalNumber = None
    epsilon: OptionalNumber = None
    mean: OptionalNumber = None
    std: OptionalPositiveStd = None

    @model_validator(mode="before")
    @classmethod
    def _from_name(cls, value: Any) -> Any:
        return {"name": value} if isinstance(value, str) else value

    @model_validator(mode="after")
    def _check_parameters(self) -> RewardComponent:
        allowed = (*REWARD_PARAMETERS[self.name], "mean", "std")
        for key in ("x0", "k", "scale", "epsilon"):
            if getattr(self, key) is not None and key not in allowed:
                _fail(
                    (
                        f".{key}",
                        f"{self.name} takes no parameter {key!r}; allowed: "
                        + ", ".join(("name", *allowed)),
                    )
                )
        return self

    def param(self, key: str) -> float:
        value = getattr(self, key)
        return float(REWARD_PARAMETERS[self.name][key] if value is None else value)


class Reward(Section):
    """Reward components and how they are combined (Eq. 3.3, 5.24) and credited."""

    components: tuple[RewardComponent, ...] = (
        RewardComponent(name="mean_trace_sigmoid"),
        RewardComponent(name="active_action_subsidy"),
    )
    combine: Combine = "sum"
    credit: Credit = "team"

    @model_validator(mode="after")
    def _check_components(self) -> Reward:
        problems = []
        if not self.components:
            problems.append((".components", "got an empty list; allowed: at least one component"))
        names = [c.name for c in self.components]
        for i, name in enumerate(names):
            if name in names[:i]:
                problems.append(
                    (f".components[{i}].name", f"got {name!r} twice; allowed: each once")
                )
            if self.combine == "zscore" and (
                self.components[i].mean is None or self.components[i].std is None
            ):
                problems.append(
                    (
                        f".components[{i}]",
                        f"{name} has no mean/std; allowed: combine: zscore needs mean and "
                        "std (> 0) on every component (Eq. 5.24)",
                    )
                )
        if problems:
            _fail(*problems)
        return self


# --------------------------------------------------------------------------------------------
# The scenario


class Scenario(Section):
    """A validated, immutable scenario. Build it with :func:`ssa_marl.scenario.load_scenario`.

    Sections: ``sensors`` (:class:`Sensors`), ``targets`` (:class:`Targets`), ``filter``
    (:class:`Filter`); lists are stored as tuples. ``source`` names where the scenario came
    from (for messages) and is not part of equality or hashing. Derive variants with
    :meth:`with_overrides`; :meth:`to_dict` gives a plain mapping that loads back to an equal
    scenario. New top-level sections are added as one more :class:`Section` field each.
    """

    name: Text
    time_step_s: PositiveNumber
    horizon_steps: Count
    greenwich_angle_deg: AnyNumber = 0.0
    epoch: Epoch = None
    earth: Earth = Earth()
    sensors: Sensors
    targets: Targets
    filter: Filter
    truth: Truth = Truth()
    custody_threshold_km2: OptionalPositive = None
    custody_sticky: OptionalFlag = None
    forecast: Forecast = "open_loop"
    observation: Observation = Observation()
    masks: Masks = Masks()
    reward: Reward = Reward()
    terminate_when_all_lost: Flag = False

    _source: str = PrivateAttr(default="<python>")

    @model_validator(mode="after")
    def _check_orbits(self) -> Scenario:
        problems = []
        el = self.targets.elements
        if el is not None:  # sampled orbits (a TLE catalogue is checked by its reader)
            max_alt = max(site.alt_km for site in self.sensors.sites)
            sma_lo, _ = spec_bounds(el.sma_km)
            bound = EARTH_RADIUS_KM + max_alt
            if sma_lo < bound:
                problems.append(
                    (
                        "targets.elements.sma_km",
                        f"lowest possible value {_fmt_num(sma_lo)} km is below the Earth radius "
                        f"plus the highest site altitude ({EARTH_RADIUS_KM} + {_fmt_num(max_alt)} "
                        f"km); allowed: sma_km >= {_fmt_num(bound)} km",
                    )
                )
            else:
                if isinstance(el.sma_km, tuple) and isinstance(el.ecc, tuple):
                    perigee = min(a * (1.0 - e) for a, e in zip(el.sma_km, el.ecc, strict=True))
                else:
                    perigee = sma_lo * (1.0 - spec_bounds(el.ecc)[1])
                if perigee < EARTH_RADIUS_KM:
                    problems.append(
                        (
                            "targets.elements.ecc",
                            f"lowest possible perigee sma_km*(1-ecc) = {perigee:.4f} km is inside "
                            f"the Earth; allowed: sma_km*(1-ecc) >= {EARTH_RADIUS_KM} km",
                        )
                    )
        scale = self.filter.initial_covariance_scale
        if isinstance(scale, tuple) and len(scale) != self.targets.count:
            problems.append(
                (
                    "filter.initial_covariance_scale",
                    f"got a list of {len(scale)} values; allowed: a number, a uniform or a "
                    f"list of targets.count = {self.targets.count} values",
                )
            )
        problems.extend(self._environment_problems())
        if problems:
            _fail(*problems)
        return self

    def _environment_problems(self) -> list[tuple[str, str]]:
        """Cross-section checks of the observation, mask and reward settings."""
        problems = []
        if self.earth.model == "wgs84" and self.epoch is None:
            problems.append(("earth.model", "wgs84 needs the top-level epoch (ISO UTC time)"))
        if self.targets.tle_file is not None and self.epoch is None:
            problems.append(("targets.tle_file", "a TLE catalogue needs the top-level epoch"))
        if self.truth.propagator == "sgp4":
            if self.targets.tle_file is None:
                problems.append(("truth.propagator", "sgp4 needs targets.tle_file"))
            if self.truth.process_noise:
                problems.append(("truth.process_noise", "allowed: false with sgp4 truth"))
        need_custody = "allowed: set custody_threshold_km2 (rho of Eq. 5.1)"
        if self.custody_threshold_km2 is None:
            for i, name in enumerate(self.observation.features):
                if name in CUSTODY_FEATURES:
                    problems.append(
                        (
                            f"observation.features[{i}]",
                            f"{name} needs custody tracking; {need_custody}",
                        )
                    )
            if self.masks.custody:
                problems.append(
                    ("masks.custody", f"the custody mask needs custody tracking; {need_custody}")
                )
            for i, comp in enumerate(self.reward.components):
                if comp.name == "custody_fraction":
                    problems.append(
                        (
                            f"reward.components[{i}].name",
                            f"custody_fraction needs custody tracking; {need_custody}",
                        )
                    )
            if self.terminate_when_all_lost:
                problems.append(
                    (
                        "terminate_when_all_lost",
                        f"termination on lost custody needs custody tracking; {need_custody}",
                    )
                )
        if min(self.filter.measurement_noise_diag) <= 0:
            for i, comp in enumerate(self.reward.components):
                if comp.name == "information_gain":
                    problems.append(
                        (
                            f"reward.components[{i}].name",
                            "information_gain is infinite with a singular measurement noise; "
                            "allowed: filter.measurement_noise_diag all > 0",
                        )
                    )
        return problems

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Scenario):
            return NotImplemented
        return self.__dict__ == other.__dict__

    def __hash__(self) -> int:
        return hash((Scenario, *self.__dict__.values()))

    # convenience ------------------------------------------------------------------------

    @property
    def source(self) -> str:
        """Where the scenario came from: a file path, a bundled name or ``"<dict>"``."""
        return self._source

    @property
    def num_sensors(self) -> int:
        return len(self.sensors.sites)

    @property
    def num_targets(self) -> int:
        return self.targets.count

    @property
    def site_names(self) -> tuple[str, ...]:
        return tuple(site.name for site in self.sensors.sites)

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (lists, floats, strings, None) that :func:`load_scenario` round-trips."""
        return self.model_dump(mode="json")

    def with_overrides(self, overrides: typing.Mapping[str, Any]) -> Scenario:
        """A new scenario with dotted-path ``overrides`` applied and re-validated."""
        from ssa_marl.scenario.loader import load_scenario

        return load_scenario(self, overrides)


# --------------------------------------------------------------------------------------------
# Schema walking (for "allowed keys" in messages and for override paths)


class SpecNode:
    """Schema node of an element spec (a number, ``{uniform: [lo, hi]}`` or a list)."""


def child_schema(node: Any, key: str | int) -> Any:
    """Schema node below ``node`` at ``key``: a model class, ``SpecNode``, ``("list", item)``
    or ``None`` (a leaf / unknown)."""
    if isinstance(node, type) and issubclass(node, BaseModel):
        field = node.model_fields.get(key) if isinstance(key, str) else None
        if field is None:
            return None
        if any(isinstance(m, _SpecMarker) for m in field.metadata):
            return SpecNode
        ann = field.annotation
        if typing.get_origin(ann) is tuple:
            args = typing.get_args(ann)
            if args and isinstance(args[0], type) and issubclass(args[0], BaseModel):
                return ("list", args[0])
            return None
        if isinstance(ann, type) and issubclass(ann, BaseModel):
            return ann
        return None
    if isinstance(node, tuple) and node[0] == "list" and isinstance(key, int):
        return node[1]
    return None


def allowed_keys(node: Any) -> tuple[str, ...] | None:
    """Keys a mapping at schema ``node`` may have, or ``None`` if not a mapping node."""
    if isinstance(node, type) and issubclass(node, BaseModel):
        return tuple(node.model_fields)
    if node is SpecNode:
        return ("uniform",)
    return None


def required_keys(node: Any) -> tuple[str, ...]:
    if isinstance(node, type) and issubclass(node, BaseModel):
        return tuple(k for k, f in node.model_fields.items() if f.is_required())
    return ()


def schema_at(path: Sequence[str | int]) -> Any:
    node: Any = Scenario
    for key in path:
        node = child_schema(node, key)
        if node is None:
            return None
    return node


__all__ = [
    "CATALOGUE_FEATURES",
    "DISSERTATION_SCALE",
    "ELEMENT_KEYS",
    "FEATURE_NAMES",
    "PER_SENSOR_COMPONENTS",
    "REWARD_COMPONENTS",
    "REWARD_PARAMETERS",
    "SENSOR_FEATURES",
    "Elements",
    "Filter",
    "Masks",
    "Observation",
    "Problem",
    "Reward",
    "RewardComponent",
    "Scenario",
    "ScenarioError",
    "Section",
    "Sensors",
    "SigmaPoints",
    "Site",
    "Targets",
    "Uniform",
    "allowed_keys",
    "child_schema",
    "schema_at",
    "spec_bounds",
]
