"""Scenario schema: one frozen pydantic model per YAML section, and the scenario.

The sections validate in pydantic's strict mode with the value types of
:mod:`ssa_marl.scenario.numeric`, :mod:`ssa_marl.scenario.specs` (element specifications) and
:mod:`ssa_marl.scenario.names` (names and choices); kinds chosen by one key (measurement models,
reward components) are the per-kind models of :mod:`ssa_marl.scenario.kinds`. The loader
(:mod:`ssa_marl.scenario.loader`, with :mod:`ssa_marl.scenario.messages`) turns pydantic's
error list into one :class:`ScenarioError` whose lines name the source, the dotted YAML path
and what is allowed, walking the schema with :mod:`ssa_marl.scenario.walk`.

Units are in the key names (``_deg``, ``_km``, ``_s``, ``_km2``); angles stay in degrees here
and are converted to radians by :mod:`ssa_marl.scenario.sampling`.

The Earth is one of two models (``earth.model``, :mod:`ssa_marl.physics.earth`):
``dissertation``, a sphere of radius 6378.1363 km (the default), or ``wgs84``, the WGS84
ellipsoid with geodetic sites (which needs the top-level ``epoch``). The orbit checks here
(perigee above the surface, altitudes above the Earth's centre) use the sphere's radius.
"""

from __future__ import annotations

import typing
from typing import TYPE_CHECKING, Any

from pydantic import Field, PrivateAttr, model_validator

from ssa_marl._compat import moved_names
from ssa_marl.physics.constants import EARTH_RADIUS_KM
from ssa_marl.scenario.kinds import (
    ActiveActionSubsidy,
    ConstraintSpec,
    FullStateMeasurement,
    MeanTraceSigmoid,
    MeasurementSpec,
    NoConstraints,
    RewardComponentSpec,
    Section,
)
from ssa_marl.scenario.names import (
    CUSTODY_FEATURES,
    DISSERTATION_SCALE,
    Combine,
    Credit,
    EarthName,
    Epoch,
    EstimateError,
    FeatureList,
    Flag,
    Forecast,
    InvalidActionHandling,
    OptionalFlag,
    PropagatorName,
    Regimes,
    Scale,
    SquareRoot,
    Text,
    Transform,
    TruthPropagatorName,
    Unpropagatable,
    parse_epoch,
)
from ssa_marl.scenario.numeric import (
    STATE_DIM,
    Altitude,
    AnyNumber,
    Count,
    Diagonal,
    Elevation,
    Kappa,
    Latitude,
    Longitude,
    NonNegativeNumber,
    OptionalPositive,
    PositiveNumber,
    _fail,
    _fmt_num,
)
from ssa_marl.scenario.specs import AngleSpec, EccSpec, ScaleSpec, SmaSpec, spec_bounds

if not TYPE_CHECKING:  # the names of 0.5 that live elsewhere now (deprecated; not typed)
    __getattr__ = moved_names(__name__)

# --------------------------------------------------------------------------------------------
# Sections


class Site(Section):
    """An Earth-fixed sensor site (Table 3.1 and Table 5.4, the sites of the action masking and
    encoding studies): geodetic latitude and longitude (deg) and altitude (km) on the
    scenario's Earth model (``earth.model``: the dissertation's sphere, on which geodetic and
    geocentric latitude coincide, or the WGS84 ellipsoid), what it measures, what else it needs
    to observe (``constraints``) and how fast it turns to a new target (``slew_rate_deg_s``,
    ``settle_s``: unset, it turns at once, as in the dissertation)."""

    name: Text
    lat_deg: Latitude
    lon_deg: Longitude
    alt_km: Altitude = 0.0
    measurement: MeasurementSpec = FullStateMeasurement()
    constraints: ConstraintSpec = NoConstraints()
    slew_rate_deg_s: OptionalPositive = None  # None: turns at once
    settle_s: NonNegativeNumber = 0.0  # after a slew, before it measures


class Sensors(Section):
    """Ground sensors; a target is visible above ``min_elevation_deg`` (0 = horizon).

    ``measurement_requires_visibility: false`` reproduces the dissertation's Chapter 3 code (the
    action masking study), in which a tasked target is measured even when it is truly below the
    horizon.
    """

    min_elevation_deg: Elevation = 0.0
    measurement_requires_visibility: Flag = True
    sites: tuple[Site, ...] = Field(strict=False)  # a YAML list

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
    """The catalogue of resident space objects (RSOs): sampled orbits (``elements``) or a TLE
    catalogue (``tle_file``), of which ``count`` element sets are drawn (all of them when the
    count is the catalogue's size; else a seeded subset that keeps the catalogue's mix of orbit
    regimes), optionally only of some ``regimes``. Element sets SGP4 cannot propagate over the
    horizon (decayed, bad elements) are left out and named (``unpropagatable: skip``), or refuse
    the run (``refuse``)."""

    count: Count
    elements: Elements | None = None
    tle_file: Text | None = None
    regimes: Regimes = None
    unpropagatable: Unpropagatable = "skip"
    max_epoch_age_days: OptionalPositive = 30.0

    @model_validator(mode="after")
    def _check_lengths(self) -> Targets:
        if (self.elements is None) == (self.tle_file is None):
            _fail(("", "give either elements (sampled orbits) or tle_file (a TLE catalogue)"))
        if self.tle_file is not None:
            return self._check_tle_file(self.tle_file)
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

    def _check_tle_file(self, tle_file: str) -> Targets:
        """``tle_file`` (this section's) can be read and holds at least ``count`` element
        sets."""
        from ssa_marl.physics.tle import read_tle_file
        from ssa_marl.scenario.files import resolve_data_file

        path = resolve_data_file(tle_file)
        try:
            tles = read_tle_file(path)
        except (OSError, ValueError) as exc:
            _fail((".tle_file", f"cannot read {str(path)!r}: {exc}"))
        if self.regimes is not None:
            tles = [t for t in tles if t.regime in self.regimes]
        which = "" if self.regimes is None else f" ({', '.join(self.regimes)})"
        if self.count > len(tles):
            _fail((".count", f"got {self.count}; allowed: at most the {len(tles)} element sets"
                             f"{which} of {self.tle_file}"))  # fmt: skip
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
    7.27e-5 rad/s from ``greenwich_angle_deg``, Eq. 5.3 visibility: the line of sight from
    the site clears the sphere) or ``wgs84`` (geodetic sites, IERS rate, sidereal angle of
    ``epoch``, true topocentric elevation above the elevation mask)."""

    model: EarthName = "dissertation"


class Truth(Section):
    """How the true orbits move: ``propagator`` (``two_body``, the dissertation's, or ``j2``),
    chosen apart from ``filter.dynamics`` so that a filter can run with the wrong model; with
    ``process_noise`` the truth is perturbed by N(0, Q) (``filter.process_noise_diag``) every
    step, the model the filter assumes."""

    propagator: TruthPropagatorName = "two_body"
    process_noise: Flag = False


class Observation(Section):
    """What each sensor agent observes: the features (Tables 3.2 and 5.1, the observations of
    the action masking and encoding studies), their scale factors (Table 5.7, the encoding
    study's), a transform and a clip; see docs/environment.md."""

    features: FeatureList = ("covariance_diagonals", "visibility_discrete")
    scale: Scale = "none"
    share_other_sensors: Flag = False
    transform: Transform = "linear"
    clip: PositiveNumber = 1.0e30

    def scale_factors(self) -> dict[str, float]:
        """Factor per selected feature (1 where the scale does not name it).

        Returns:
            Feature name -> factor, for every feature of ``features`` in order.
        """
        scale = self.scale
        if isinstance(scale, tuple):  # a mapping of feature to factor, frozen
            table = dict(scale)
        elif scale == "dissertation":
            table = DISSERTATION_SCALE
        else:  # "none"
            table = {}
        return {name: float(table.get(name, 1.0)) for name in self.features}


class Masks(Section):
    """Action-mask layers and how masked actions are handled (Eq. 3.8 and 5.15-5.18: the
    visibility mask, only targets estimated visible; the wasted-action mask, no null action
    while a target is visible; the custody mask, only targets in custody; their product)."""

    visibility: Flag = True
    wasted_action: Flag = False
    custody: Flag = False
    enforce: Flag = True
    on_invalid_action: InvalidActionHandling = "null"


class Reward(Section):
    """Reward components and how they are combined (Eq. 3.3, their sum; Eq. 5.24, the sum of
    their z-scores ``(value - mean) / std``) and credited (to the team, or per sensor)."""

    components: tuple[RewardComponentSpec, ...] = Field(
        default=(MeanTraceSigmoid(), ActiveActionSubsidy()), strict=False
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

    Required sections: ``sensors`` (:class:`Sensors`), ``targets`` (:class:`Targets`),
    ``filter`` (:class:`Filter`); optional: ``earth`` (:class:`Earth`), ``truth``
    (:class:`Truth`), ``observation`` (:class:`Observation`), ``masks`` (:class:`Masks`) and
    ``reward`` (:class:`Reward`); lists are stored as tuples. ``source`` names where the
    scenario came from (for messages) and is not part of equality or hashing. Derive variants
    with :meth:`with_overrides`; :meth:`to_dict` gives a plain mapping that loads back to an
    equal scenario. New top-level sections are added as one more :class:`Section` field each.

    Example:
        >>> from ssa_marl.scenario import load_scenario
        >>> scenario = load_scenario("action_masking_study", {"targets.count": 5})
        >>> scenario.num_sensors, scenario.site_names, scenario.num_targets
        (3, ('s0', 's1', 's2'), 5)
        >>> scenario.with_overrides({"targets.count": 3}).num_targets
        3
        >>> load_scenario(scenario.to_dict()) == scenario
        True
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

    def _stale_element_sets(self) -> list[tuple[str, str]]:
        """The TLE catalogue's element sets whose epochs are more than
        ``targets.max_epoch_age_days`` from the scenario's epoch (SGP4 drifts with the age of
        the elements), the first of them named with its file line."""
        from ssa_marl.physics.earth import julian_date
        from ssa_marl.physics.tle import read_tle_file, tle_epoch_jd
        from ssa_marl.scenario.files import resolve_data_file

        limit, file = self.targets.max_epoch_age_days, self.targets.tle_file
        assert limit is not None and file is not None and self.epoch is not None
        epoch = julian_date(parse_epoch(self.epoch))
        path = resolve_data_file(file)
        ages = [(abs(tle_epoch_jd(t) - epoch), t) for t in read_tle_file(path)]
        stale = [(age, t) for age, t in ages if age > limit]
        if not stale:
            return []
        age, first = stale[0]
        return [("targets.tle_file", f"{path}:{first.line}: {first.name}: its epoch is "
                 f"{age:.1f} days from the scenario's epoch {self.epoch} ({len(stale)} element "
                 f"sets are older than targets.max_epoch_age_days = {limit:g}); allowed: element "
                 "sets within it (raise it, or use a catalogue of the epoch)")]  # fmt: skip

    def _environment_problems(self) -> list[tuple[str, str]]:
        """Cross-section checks of the observation, mask and reward settings."""
        problems = []
        if self.earth.model == "wgs84" and self.epoch is None:
            problems.append(("earth.model", "wgs84 needs the top-level epoch (ISO UTC time)"))
        if self.epoch is None:
            problems += [
                (f"sensors.sites[{i}].constraints", "optical constraints need the Sun: set the "
                 "top-level epoch (ISO UTC time)")
                for i, site in enumerate(self.sensors.sites)
                if site.constraints.kind == "optical"
            ]  # fmt: skip
        problems += [
            (f"sensors.sites[{i}].settle_s", f"{site.settle_s:g} s does not fit in a step; "
             f"allowed: less than time_step_s = {self.time_step_s:g} s (else the site never "
             "measures a new target)")
            for i, site in enumerate(self.sensors.sites)
            if site.settle_s >= self.time_step_s
        ]  # fmt: skip
        if self.targets.tle_file is not None and self.epoch is None:
            problems.append(("targets.tle_file", "a TLE catalogue needs the top-level epoch"))
        elif self.targets.tle_file is not None and self.targets.max_epoch_age_days is not None:
            problems.extend(self._stale_element_sets())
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
        """The number ``M`` of sensor sites (one agent each)."""
        return len(self.sensors.sites)

    @property
    def num_targets(self) -> int:
        """The number ``N`` of targets (``targets.count``)."""
        return self.targets.count

    @property
    def site_names(self) -> tuple[str, ...]:
        """The sites' names, in sensor order."""
        return tuple(site.name for site in self.sensors.sites)

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (lists, floats, strings, None) that :func:`load_scenario` round-trips."""
        return self.model_dump(mode="json")

    def with_overrides(self, overrides: typing.Mapping[str, Any]) -> Scenario:
        """A new scenario with dotted-path ``overrides`` applied and re-validated.

        Args:
            overrides: dotted paths (``"targets.count"``) -> values.

        Returns:
            The new scenario (this one is unchanged).

        Raises:
            ScenarioError: an invalid override.

        Example:
            >>> from ssa_marl.scenario import load_scenario
            >>> scenario = load_scenario("action_masking_study")
            >>> scenario.with_overrides({"targets.count": 7}).num_targets
            7
        """
        return _LOADER[0](self, overrides)


_LOADER: list[typing.Callable[..., Scenario]] = []
"""The loader behind :meth:`Scenario.with_overrides`,
:func:`ssa_marl.scenario.loader.load_scenario`: the loader imports this module, so it puts
itself here when it is imported (which importing any module of ``ssa_marl.scenario`` does, the
package importing the loader first) instead of this module importing it."""


__all__ = [
    "ELEMENT_KEYS",
    "Elements",
    "Filter",
    "Masks",
    "Observation",
    "Reward",
    "Scenario",
    "Sensors",
    "SigmaPoints",
    "Site",
    "Targets",
]
