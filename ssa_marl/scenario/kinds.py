"""Per-kind models: sections chosen by the value of one key, as pydantic discriminated unions.

* the measurement model of a site (``model``: ``full_state``, ``range_az_el``, ``ra_dec``);
* what else a site needs to observe a target (``constraints.kind``: ``none``, ``optical``,
  ``radar``);
* a reward component (``name``), each with its own parameters and the dissertation's defaults.

Each member accepts only its own keys, so a parameter of another kind is an unknown key; a new
kind is one more class in :data:`MEASUREMENTS` or :data:`REWARD_MEMBERS`. Also
:class:`Section`, the base of every section of :mod:`ssa_marl.scenario.schema`.
"""

from __future__ import annotations

import typing
from collections.abc import Callable
from typing import Annotated, Any, ClassVar, Literal

from pydantic import BaseModel, BeforeValidator, ConfigDict, Discriminator, Tag, model_validator

from ssa_marl.scenario.names import Flag, ShadowName
from ssa_marl.scenario.numeric import (
    AnyNumber,
    Azimuth,
    AzimuthLimits,
    ElevationLimits,
    ExclusionAngle,
    Fraction,
    HalfAngle,
    NoiseStd,
    NonNegativeNumber,
    OptionalNumber,
    OptionalPositive,
    OptionalPositiveStd,
    SignedElevation,
    SunElevation,
    _fail,
)


class Section(BaseModel):
    """Base of every section: frozen, unknown keys rejected, pydantic's strict mode (no
    coercion: ``true`` is not a number, ``"yes"`` not a flag, ``10.0`` not a count)."""

    model_config = ConfigDict(frozen=True, extra="forbid", strict=True)


class TaggedUnion:
    """Schema marker of a union of sections told apart by the value of one key (``key``; its
    ``default`` when absent), e.g. the measurement ``model`` or the reward component ``name``.
    :func:`tagged_union` builds the field type; the schema walker reads this marker.

    Args:
        key: the key whose value (the tag) names the member.
        members: the member sections by tag.
        default: the tag of a mapping without ``key`` (``None``: the key is required).

    Example:
        >>> union = TaggedUnion("model", {"full_state": FullStateMeasurement,
        ...                               "ra_dec": RaDecMeasurement}, default="full_state")
        >>> union.tag({}), union.member({"model": "ra_dec"}).__name__, union.member("lidar")
        ('full_state', 'RaDecMeasurement', None)
    """

    def __init__(self, key: str, members: dict[str, type[Section]], default: str | None = None):
        self.key, self.members, self.default = key, members, default

    def tag(self, value: Any) -> Any:
        """The tag of a raw mapping or a built section (``None`` when missing)."""
        if isinstance(value, dict):
            return value.get(self.key, self.default)
        return getattr(value, self.key, None)

    def member(self, value: Any) -> type[Section] | None:
        """The member section of ``value``: a raw mapping (by its tag) or a tag itself
        (``None`` for an unknown or missing tag)."""
        tag = self.tag(value) if isinstance(value, dict) else value
        return self.members.get(tag) if isinstance(tag, str) else None


def tagged_union(
    key: str,
    *members: type[Section],
    default: str | None = None,
    shorthand: Callable[[Any], Any] | None = None,
) -> Any:
    """Field type of one of ``members`` (each with a ``Literal`` field ``key``), chosen by
    pydantic's discriminated union on the value of ``key``.

    Args:
        key: the key whose value names the member (``"model"``, ``"name"``).
        members: the member sections, each with a ``Literal`` field ``key`` giving its tag.
        default: the tag of a mapping without ``key`` (``None``: the key is required).
        shorthand: rewrites raw input before validation (e.g. a bare name to ``{name: ...}``).

    Returns:
        The ``Annotated`` union type, carrying its :class:`TaggedUnion` marker.

    Example:
        >>> from pydantic import TypeAdapter
        >>> spec = TypeAdapter(tagged_union("model", *MEASUREMENTS, default="full_state"))
        >>> spec.validate_python({})
        FullStateMeasurement(model='full_state', noise_std=None)
        >>> spec.validate_python({"model": "ra_dec", "noise_std": [1e-5, 1e-5]}).UNITS
        'right ascension rad, declination rad'
    """
    tags = {_tag(m, key): m for m in members}
    marker = TaggedUnion(key, tags, default)
    union: Any = typing.Union[tuple(Annotated[m, Tag(t)] for t, m in tags.items())]  # noqa: UP007
    validators = [BeforeValidator(shorthand)] if shorthand else []
    metadata = (union, Discriminator(marker.tag), *validators, marker)
    return Annotated[metadata]  # Annotated[union, discriminator, ...], built


class Measurement(Section):
    """What a site measures (``ssa_marl.estimation.measurement``): one member per model, with
    ``noise_std`` one standard deviation per measured component (units in :attr:`UNITS`).

    Attributes:
        COMPONENTS: the number of measured components without the range rate (class).
        model: the model's name, the member's tag.
        noise_std: one standard deviation per measured component, or ``None`` (only
            ``full_state``: then the filter's ``measurement_noise_diag``).
    """

    COMPONENTS: ClassVar[int]
    model: str
    noise_std: NoiseStd = None

    @property
    def UNITS(self) -> str:
        """The measured components and their units, in order (for messages); a class
        constant of each member, worded per instance where it depends on the settings."""
        raise NotImplementedError(f"{type(self).__name__} names no units")

    def measures_range_rate(self) -> bool:
        """Whether the range rate is measured too (only radar with ``range_rate``)."""
        return False

    @model_validator(mode="before")
    @classmethod
    def _no_range_rate(cls, value: Any) -> Any:
        """``range_rate: false`` is accepted on every model (version 0.2 wrote it on all)."""
        if isinstance(value, dict) and value.get("range_rate") is False:
            return {
                k: v
                for k, v in value.items()
                if k != "range_rate" or "range_rate" in cls.model_fields
            }
        return value

    def _expected(self) -> int:
        return self.COMPONENTS + int(self.measures_range_rate())

    @model_validator(mode="after")
    def _check_components(self) -> Measurement:
        expected = self._expected()
        if self.noise_std is None and self.model != "full_state":
            _fail((".noise_std", f"{self.model} needs {expected} standard deviations"))
        if self.noise_std is not None and len(self.noise_std) != expected:
            _fail(
                (
                    ".noise_std",
                    f"got {len(self.noise_std)} values; allowed: {expected} ({self.UNITS})",
                )
            )
        return self


class FullStateMeasurement(Measurement):
    """The dissertation's ``z = x + N(0, R)``; ``noise_std`` null takes
    ``filter.measurement_noise_diag``."""

    COMPONENTS: ClassVar[int] = 6
    UNITS: ClassVar[str] = "x, y, z km, vx, vy, vz km/s"
    model: Literal["full_state"] = "full_state"


class RangeAzElMeasurement(Measurement):
    """Radar: range (km), azimuth and elevation (rad), and range rate (km/s) with
    ``range_rate``."""

    COMPONENTS: ClassVar[int] = 3
    model: Literal["range_az_el"]
    range_rate: Flag = False

    @property
    def UNITS(self) -> str:  # the other members' class attribute, worded per instance
        """``"range km, azimuth rad, elevation rad"``, and ``", range rate km/s"`` with
        ``range_rate``."""
        return "range km, azimuth rad, elevation rad" + (
            ", range rate km/s" if self.range_rate else ""
        )

    def measures_range_rate(self) -> bool:
        """Whether the range rate is measured too: the ``range_rate`` flag."""
        return self.range_rate


class RaDecMeasurement(Measurement):
    """Optical: right ascension and declination (rad)."""

    COMPONENTS: ClassVar[int] = 2
    UNITS: ClassVar[str] = "right ascension rad, declination rad"
    model: Literal["ra_dec"]


def _tag(member: type[Section], key: str) -> str:
    return typing.get_args(member.model_fields[key].annotation)[0]


MEASUREMENTS = (FullStateMeasurement, RangeAzElMeasurement, RaDecMeasurement)
MeasurementSpec = tagged_union("model", *MEASUREMENTS, default="full_state")
MEASURED_COMPONENTS = {_tag(m, "model"): m.COMPONENTS for m in MEASUREMENTS}
"""Measurement models and the number of components each measures (without range rate)."""


class Constraints(Section):
    """What a site needs, beyond its elevation mask, to observe a target now (one member per
    ``kind``); the default ``none`` adds nothing, so every scenario without constraints runs as
    before. A target a constraint forbids is not visible from that site: the masks, the
    forecasts, the features, the heuristics and the measurements all follow
    (``ssa_marl.physics.constraints``)."""

    kind: str


class NoConstraints(Constraints):
    """No constraint beyond the elevation mask (the dissertation's sensors)."""

    kind: Literal["none"] = "none"


class OpticalConstraints(Constraints):
    """A telescope: it observes only when its site is dark (the Sun at most
    ``max_sun_elevation_deg`` above the horizon; -12 = nautical twilight), the target is sunlit
    (at least ``min_illumination`` of the Sun's disc seen past the Earth, in the ``shadow``
    model: ``conical``, with the penumbra, or ``cylindrical``) and the Sun is at least
    ``solar_exclusion_deg`` from the line of sight. Needs the scenario's ``epoch``."""

    kind: Literal["optical"]
    max_sun_elevation_deg: SunElevation = -12.0
    solar_exclusion_deg: ExclusionAngle = 30.0
    shadow: ShadowName = "conical"
    min_illumination: Fraction = 0.5


class RadarFace(Section):
    """A phased array's face: its boresight (azimuth clockwise from north, elevation; deg) and
    the half-angle of the cone it scans (deg)."""

    azimuth_deg: Azimuth
    elevation_deg: SignedElevation
    half_angle_deg: HalfAngle


class RadarConstraints(Constraints):
    """A radar: it observes targets between ``min_range_km`` and ``max_range_km`` (null: no
    limit) inside its field of regard, given as azimuth limits (deg clockwise from north,
    ``[low, high]``; a low above the high wraps through north) and elevation limits, and/or the
    ``face`` of a phased array."""

    kind: Literal["radar"]
    min_range_km: NonNegativeNumber = 0.0
    max_range_km: OptionalPositive = None
    azimuth_deg: AzimuthLimits = None
    elevation_deg: ElevationLimits = None
    face: RadarFace | None = None

    @model_validator(mode="after")
    def _check_limits(self) -> RadarConstraints:
        if self.max_range_km is not None and self.max_range_km <= self.min_range_km:
            _fail((".max_range_km", f"got {self.max_range_km}; allowed: a number > "
                                    f"min_range_km ({self.min_range_km})"))  # fmt: skip
        if self.elevation_deg is not None and self.elevation_deg[0] >= self.elevation_deg[1]:
            _fail((".elevation_deg", f"got {list(self.elevation_deg)}; allowed: [low, high] "
                                     "with low < high"))  # fmt: skip
        return self


CONSTRAINTS = (NoConstraints, OpticalConstraints, RadarConstraints)
ConstraintSpec = tagged_union("kind", *CONSTRAINTS, default="none")
"""A site's ``constraints``: ``none`` (the default), ``optical`` or ``radar``."""


class RewardComponent(Section):
    """One reward component (one member per component, named by ``name``, with its own
    parameters and the dissertation's defaults); ``mean`` and ``std`` are the z-score
    coefficients (Eq. 5.24: with ``combine: zscore`` the reward is the sum over components of
    ``(value - mean) / std``).

    Attributes:
        name: the component's name, the member's tag (:data:`REWARD_COMPONENTS`).
        mean: the z-score offset, or ``None``.
        std: the z-score scale (> 0), or ``None``.
    """

    name: str
    mean: OptionalNumber = None
    std: OptionalPositiveStd = None

    def param(self, key: str) -> float:
        """The value of parameter ``key`` (e.g. ``"x0"``, ``"epsilon"``) as a float."""
        return float(getattr(self, key))

    @model_validator(mode="before")
    @classmethod
    def _unset_parameters(cls, value: Any) -> Any:
        """A parameter set to ``null`` takes its default, on any component (version 0.2 wrote
        ``null`` for every parameter of every component)."""
        if isinstance(value, dict):
            names = {key for member in REWARD_MEMBERS for key in member.parameters()}
            return {k: v for k, v in value.items() if not (v is None and k in names)}
        return value

    @classmethod
    def parameters(cls) -> dict[str, float]:
        """The component's parameters and their defaults."""
        return {
            key: field.default
            for key, field in cls.model_fields.items()
            if key not in RewardComponent.model_fields
        }


class _Sigmoid(RewardComponent):
    """``scale / (1 + exp(-k (x - x0)))`` of a statistic x of the covariance traces."""

    x0: AnyNumber
    k: AnyNumber
    scale: AnyNumber = 1.0


class MeanTraceSigmoid(_Sigmoid):
    """Eq. 3.4-3.6, Table 3.3 (the action masking study's reward and its parameters): sigmoid
    of the mean positional trace (km^2) of the catalogue's covariances."""

    name: Literal["mean_trace_sigmoid"] = "mean_trace_sigmoid"
    x0: AnyNumber = 5.0e3
    k: AnyNumber = -1.0e-5


class MedianTraceSigmoid(_Sigmoid):
    """Eq. 5.21, Table 5.3 (the encoding study's reward term and its parameters): sigmoid of
    the median positional trace (km^2) of the catalogue's covariances."""

    name: Literal["median_trace_sigmoid"] = "median_trace_sigmoid"
    x0: AnyNumber = 1.0e4
    k: AnyNumber = -1.0e-4


class ActiveActionSubsidy(RewardComponent):
    """Eq. 3.7, Table 3.3 (the action masking study's active-action subsidy): ``epsilon`` per
    sensor that measured a target (executed a non-null action)."""

    name: Literal["active_action_subsidy"] = "active_action_subsidy"
    epsilon: AnyNumber = 0.1


class InvalidActionPenalty(RewardComponent):
    """Eq. 3.9, Table 3.3 (the action masking study's invalid-action penalty): ``-epsilon`` per
    sensor that chose a masked action."""

    name: Literal["invalid_action_penalty"] = "invalid_action_penalty"
    epsilon: AnyNumber = 0.1


class CustodyFraction(RewardComponent):
    """Eq. 5.22 (the custody reward): the fraction of targets in custody, i.e. whose
    positional covariance trace is below ``custody_threshold_km2``."""

    name: Literal["custody_fraction"] = "custody_fraction"


class InformationGain(RewardComponent):
    """Eq. 5.23 (the information gain): the information gained by each sensor's update (nats),
    half the log ratio of the covariance determinants before and after it."""

    name: Literal["information_gain"] = "information_gain"


REWARD_MEMBERS = (
    MeanTraceSigmoid,
    MedianTraceSigmoid,
    ActiveActionSubsidy,
    InvalidActionPenalty,
    CustodyFraction,
    InformationGain,
)
REWARD_PARAMETERS = {_tag(m, "name"): m.parameters() for m in REWARD_MEMBERS}
"""Reward components and their parameters with defaults (dissertation tables)."""
REWARD_COMPONENTS = tuple(REWARD_PARAMETERS)
RewardComponentSpec = tagged_union(
    "name",
    *REWARD_MEMBERS,
    shorthand=lambda value: {"name": value} if isinstance(value, str) else value,
)
