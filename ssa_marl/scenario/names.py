"""Scenario names and choices: the strict string, flag and choice types of the scenario's
fields (:func:`choice_field`, :data:`Text`, :data:`Flag`, the Earth, propagator, observation
and reward choices), the epoch (:func:`parse_epoch`, :data:`Epoch`), the orbit regimes
(:data:`Regimes`) and the names of the observation features and per-sensor reward components
(:data:`FEATURE_NAMES`, :data:`FeatureList`, :data:`Scale`).

Strings, flags and choices are pydantic's own strict types (``"yes"`` is not a flag); epochs,
regimes, feature lists and scales have small validators that report ``(relative path, "got ...;
allowed: ...")`` problems with the machinery of :mod:`ssa_marl.scenario.numeric`.
"""

from __future__ import annotations

import datetime
from typing import Annotated, Any, Literal

from pydantic import BeforeValidator, PlainSerializer, PlainValidator, StringConstraints
from pydantic_core import PydanticCustomError

from ssa_marl.scenario.numeric import (
    POSITIVE,
    _as_list,
    _check_number,
    _fail,
    _problems_of,
    describe,
)


def choice_field(*choices: str) -> Any:
    """The type of a string that is one of ``choices`` (a strict ``Literal``).

    Args:
        choices: the allowed strings.

    Returns:
        ``Literal[choices]``.

    Example:
        >>> choice_field("sum", "zscore")
        typing.Literal['sum', 'zscore']
    """
    return Literal[choices]


Text = Annotated[str, StringConstraints(pattern=r"\S")]
"""A string with at least one non-blank character."""

Flag = bool  # strict: only true | false
OptionalFlag = bool | None


def parse_epoch(value: Any) -> datetime.datetime:
    """A UTC moment from an ISO 8601 string (``2024-06-01T00:00:00Z``) or a datetime.

    Args:
        value: an ISO 8601 string (``Z`` or an offset; none means UTC) or a ``datetime``
            (naive means UTC).

    Returns:
        The time as an aware UTC ``datetime``.

    Raises:
        pydantic_core.PydanticCustomError: (a ``ValueError``) not an ISO 8601 time.

    Example:
        >>> parse_epoch("2024-06-01T02:00:00+02:00").isoformat()
        '2024-06-01T00:00:00+00:00'
        >>> parse_epoch("yesterday")
        Traceback (most recent call last):
        ...
        pydantic_core._pydantic_core.PydanticCustomError: got 'yesterday'; allowed: ...
    """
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

# Choices (module-level aliases so that the string annotations resolve to plain names).
EarthName = choice_field("dissertation", "wgs84")
EstimateError = choice_field("sampled", "none")
SquareRoot = choice_field("cholesky", "dissertation")
PropagatorName = choice_field("two_body", "j2")
TruthPropagatorName = choice_field("two_body", "j2", "sgp4")
Forecast = choice_field("open_loop", "closed_loop")
Unpropagatable = choice_field("skip", "refuse")
ShadowName = choice_field("conical", "cylindrical")


ORBIT_REGIMES = ("leo", "meo", "geo", "heo")  # physics.tle.REGIMES (tested equal)


def _regimes_validator(value: Any) -> tuple[str, ...] | None:
    if value is None:
        return None
    items = _as_list(value)
    allowed = " | ".join(ORBIT_REGIMES)
    if not items or any(not isinstance(v, str) or v not in ORBIT_REGIMES for v in items):
        _fail(("", f"got {value!r}; allowed: a list of {allowed}, or null (all)"))
    if len(set(items)) != len(items):
        _fail(("", f"got {value!r}; allowed: each regime once"))
    return tuple(items)


Regimes = Annotated[
    tuple[str, ...] | None,
    PlainValidator(_regimes_validator),
    PlainSerializer(lambda v: None if v is None else list(v)),
]

# --------------------------------------------------------------------------------------------
# Names of observation features (implemented in ssa_marl.envs.observations; a test checks that the
# registry there matches these lists) and of the reward components computed per sensor.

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
    "slew_time",  # new: the time to slew onto the target and settle (s; 0 when turning at once)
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
"""Feature scale factors of the dissertation (``observation.scale: dissertation``): Table 5.7,
the encoding study's factor per observation feature, and 1e-4 on diag(P) (Sec. 3.5, the action
masking study's preprocessing of the covariance diagonals)."""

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
            problems.extend(_problems_of(exc))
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
InvalidActionHandling = Annotated[
    Literal["raise", "null"],
    # YAML reads a bare ``null`` (``on_invalid_action: null``, ``--set ...=null``) as None.
    BeforeValidator(lambda value: "null" if value is None else value),
]
Combine = choice_field("sum", "zscore")
Credit = choice_field("team", "local")
