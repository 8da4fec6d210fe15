"""The static configuration of a world: what :mod:`ssa_marl.sim.world` steps with, derived once
from a scenario. It holds the chosen models (Earth, propagators, measurement models per site,
square-root mode) and the filter's constants; the world's state and its transition are in
:mod:`ssa_marl.sim.world`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ssa_marl.estimation.kernels import FilterKernels, filter_kernels
from ssa_marl.estimation.measurement import (
    MeasurementModel,
    SiteFrame,
    full_state,
    measurement_model,
    site_frames,
)
from ssa_marl.physics.constraints import OpticalSites, RadarSites, SensorConstraints
from ssa_marl.physics.earth import EarthModel
from ssa_marl.physics.kernels import physics_kernels
from ssa_marl.physics.propagators import Propagator, propagator
from ssa_marl.scenario import Scenario
from ssa_marl.scenario.names import parse_epoch
from ssa_marl.scenario.sampling import scenario_epoch_jd
from ssa_marl.sim.forecast import (
    forecast_visibility,
    freeze,
    time_to_next_window_s,
    windows_remaining,
)
from ssa_marl.sim.slew import SlewLimits


@dataclass(frozen=True)
class WorldConfig:
    """The static configuration of a world, derived once from a scenario
    (:meth:`from_scenario`): time step and horizon, the Earth model with the sensor sites, the
    filter's noise matrices and sigma-point constants, the custody rule, the truth's and the
    filter's propagators and one measurement model per site. Nothing in it changes during an
    episode; :func:`ssa_marl.sim.world.initial_world` adds the episode's SGP4 ephemeris
    (``truth_ephemeris``) when the truth is a TLE catalogue.

    Units: km, km/s, s and rad throughout; ``Q`` and ``R`` are covariances (km^2, km^2/s^2).
    """

    dt_s: float
    horizon_steps: int
    site_names: tuple[str, ...]
    measurement_requires_visibility: bool
    earth: EarthModel  # sites, rotation, visibility
    Q: np.ndarray  # [6, 6] process noise per step
    R: np.ndarray  # [6, 6] measurement noise
    alpha: float
    beta: float
    kappa: float
    square_root: str
    custody_threshold_km2: float | None
    custody_sticky: bool
    closed_loop_forecast: bool
    truth_propagator: Propagator | None  # None: the truth is an ephemeris (SGP4)
    filter_dynamics: Propagator
    truth_noise_std: np.ndarray | None  # [6] sqrt(diag Q) when the truth is perturbed
    measurement_models: tuple[MeasurementModel, ...]  # one per site
    filter_kernels: FilterKernels  # the UKF bank's hot loops (the kernels chosen at build time)
    constraints: SensorConstraints | None = None  # darkness, sunlight, range...: None for none
    slew: SlewLimits | None = None  # slew rates and settling times: None, every site turns at once
    truth_ephemeris: np.ndarray | None = None  # [N, T+1, 6] SGP4 truth of the episode's targets

    @classmethod
    def from_scenario(cls, scenario: Scenario, kernel: str | None = None) -> WorldConfig:
        """The configuration of a scenario's worlds.

        Args:
            scenario: the validated :class:`~ssa_marl.scenario.Scenario`.
            kernel: the kernels the models are built on (``"numpy"`` or ``"numba"``); ``None``
                for the current choice (:func:`~ssa_marl.physics.kernels.set_kernel`).

        Returns:
            The :class:`WorldConfig` (without ``truth_ephemeris``, which is per episode).

        Example:
            >>> from ssa_marl.scenario import load_scenario
            >>> cfg = WorldConfig.from_scenario(load_scenario("action_masking_study"))
            >>> cfg.num_sensors, cfg.site_names, cfg.dt_s, cfg.horizon_steps, cfg.Q.shape
            (3, ('s0', 's1', 's2'), 100.0, 288, (6, 6))
        """
        physics = physics_kernels(kernel)
        sites = scenario.sensors.sites
        epoch = scenario.epoch
        earth = EarthModel.build(
            scenario.earth.model,
            [s.lat_deg for s in sites],
            [s.lon_deg for s in sites],
            [s.alt_km for s in sites],
            greenwich_angle_deg=scenario.greenwich_angle_deg,
            epoch=None if epoch is None else parse_epoch(epoch),
            min_elevation_deg=scenario.sensors.min_elevation_deg,
            kernels=physics,
        )
        f = scenario.filter
        return cls(
            dt_s=float(scenario.time_step_s),
            horizon_steps=int(scenario.horizon_steps),
            site_names=tuple(s.name for s in sites),
            measurement_requires_visibility=scenario.sensors.measurement_requires_visibility,
            earth=earth,
            Q=np.diag(np.asarray(f.process_noise_diag, dtype=float)),
            R=np.diag(np.asarray(f.measurement_noise_diag, dtype=float)),
            alpha=float(f.sigma_points.alpha),
            beta=float(f.sigma_points.beta),
            kappa=float(f.sigma_points.kappa),
            square_root=f.square_root,
            custody_threshold_km2=scenario.custody_threshold_km2,
            custody_sticky=sticky_custody(scenario),
            closed_loop_forecast=scenario.forecast == "closed_loop",
            truth_propagator=(
                None
                if scenario.truth.propagator == "sgp4"
                else propagator(scenario.truth.propagator, physics)
            ),
            filter_dynamics=propagator(f.dynamics, physics),
            measurement_models=tuple(_measurement_model(s, f) for s in sites),
            filter_kernels=filter_kernels(physics.name),
            truth_noise_std=(
                np.sqrt(np.asarray(f.process_noise_diag, dtype=float))
                if scenario.truth.process_noise
                else None
            ),
            constraints=sensor_constraints(scenario),
            slew=SlewLimits.from_scenario(scenario),
        )

    @property
    def site_ecef_km(self) -> np.ndarray:
        """``[M, 3]`` Earth-fixed site positions (km)."""
        return self.earth.site_ecef_km

    @property
    def min_elevation_rad(self) -> float:
        """The elevation above a site's horizon below which it sees nothing (rad)."""
        return self.earth.min_elevation_rad

    @property
    def greenwich_angle_rad(self) -> float:
        """The Earth's rotation angle at t = 0 (rad)."""
        return self.earth.angle_at_zero_rad

    @property
    def num_sensors(self) -> int:
        """``M``, the number of sensor sites (one agent each)."""
        return self.site_ecef_km.shape[0]

    @cached_property
    def full_state_only(self) -> bool:
        """Whether every site measures the full state, ``z = x + N(0, R)`` (the
        dissertation's network); ``False`` when a site has a radar or optical model."""
        return all(m.linear for m in self.measurement_models)

    def site_frames(self, time_s: float) -> list[SiteFrame]:
        """Each site's ECI position (km), velocity (km/s) and east-north-up axes at ``time_s``
        (s), one :class:`~ssa_marl.estimation.measurement.SiteFrame` per site, for the
        measurement models."""
        positions, up = self.earth.sites_eci(time_s)
        return site_frames(positions, self.earth.rotation_rate_rad_s, up)

    def site_eci_km(self, time_s: float) -> np.ndarray:
        """The sites' ECI positions ``[M, 3]`` (km) at ``time_s`` (s)."""
        return self.earth.sites_eci(time_s)[0]

    def visibility(self, pos_km: np.ndarray, time_s: float) -> np.ndarray:
        """How visible ECI positions are from each site.

        Args:
            pos_km: ``[N, 3]`` ECI positions (km).
            time_s: the time (s after t = 0).

        Returns:
            ``[N, M]`` visibility values (rad): > 0 where the position is visible from the site
            (on the dissertation's Earth Eq. 5.3, the margin by which the line of sight clears
            the Earth, with the elevation mask), and at most 0 where a site's constraints
            forbid it (:class:`~ssa_marl.physics.constraints.SensorConstraints`).
        """
        visibility = self.earth.visibility(pos_km, time_s)
        if self.constraints is None:
            return visibility
        return self.constraints.apply(self.earth, visibility, pos_km, time_s)

    def forecast(self, estimates: np.ndarray, start_step: int) -> tuple[np.ndarray, np.ndarray]:
        """The access-window forecast tables of ``estimates``, moved with the filter's dynamics.

        Args:
            estimates: ``[N, 6]`` ECI state estimates (km, km/s) at step ``start_step``.
            start_step: the step they are at (columns before it are not forecast).

        Returns:
            ``(windows, time_to)``, both ``[N, T + 1]`` (``T = horizon_steps``): the number of
            visible steps from each step to the horizon (Algorithm 1) and the time to the next
            visible step (s; ``inf`` when none is left; Algorithm 2).
        """
        visible = forecast_visibility(
            estimates,
            start_step,
            self.horizon_steps,
            self.dt_s,
            self.visibility,
            self.filter_dynamics,
        )
        windows, time_to = windows_remaining(visible), time_to_next_window_s(visible, self.dt_s)
        return freeze(windows, time_to)  # never written in place: pass_structure remembers them


def sensor_constraints(scenario: Scenario) -> SensorConstraints | None:
    """The sites' constraints of a scenario as arrays, or ``None`` when no site has any (the
    world then computes no constraint at all).

    Args:
        scenario: the validated scenario.

    Returns:
        The :class:`~ssa_marl.physics.constraints.SensorConstraints`, or ``None``.

    Example:
        >>> from ssa_marl.scenario import load_scenario
        >>> sensor_constraints(load_scenario("action_masking_study")) is None
        True
        >>> scenario = load_scenario("tle_catalogue_study", {
        ...     "sensors.sites[1].constraints": {"kind": "radar", "max_range_km": 4000}})
        >>> constraints = sensor_constraints(scenario)
        >>> constraints.optical, constraints.radar.sites.tolist(), constraints.radar.max_range_km
        (None, [1], array([4000.]))
    """
    sites = scenario.sensors.sites
    optical = [i for i, s in enumerate(sites) if s.constraints.kind == "optical"]
    radar = [i for i, s in enumerate(sites) if s.constraints.kind == "radar"]
    if not optical and not radar:
        return None
    o = [sites[i].constraints for i in optical]
    r = [sites[i].constraints for i in radar]

    def radians(values) -> np.ndarray:
        return np.radians(np.array(values, dtype=float))

    def pair(limits, width: int) -> list[float]:
        return [np.nan] * width if limits is None else list(limits)

    return SensorConstraints(
        optical=OpticalSites(
            sites=np.array(optical, dtype=np.int64),
            max_sun_elevation_rad=radians([c.max_sun_elevation_deg for c in o]),
            solar_exclusion_rad=radians([c.solar_exclusion_deg for c in o]),
            min_illumination=np.array([c.min_illumination for c in o], dtype=float),
            shadow=tuple(c.shadow for c in o),
        ) if optical else None,
        radar=RadarSites(
            sites=np.array(radar, dtype=np.int64),
            min_range_km=np.array([c.min_range_km for c in r], dtype=float),
            max_range_km=np.array([np.inf if c.max_range_km is None else c.max_range_km
                                   for c in r]),
            azimuth_rad=radians([pair(c.azimuth_deg, 2) for c in r]).reshape(-1, 2),
            elevation_rad=radians([pair(c.elevation_deg, 2) for c in r]).reshape(-1, 2),
            face_rad=radians([pair(None if c.face is None else (c.face.azimuth_deg,
                                    c.face.elevation_deg, c.face.half_angle_deg), 3)
                              for c in r]).reshape(-1, 3),
        ) if radar else None,
        epoch_jd=None if scenario.epoch is None else scenario_epoch_jd(scenario),
    )  # fmt: skip


def _measurement_model(site, filter_section) -> MeasurementModel:
    m = site.measurement
    if m.model == "full_state" and m.noise_std is None:
        return full_state(filter_section.measurement_noise_diag)
    return measurement_model(m.model, tuple(m.noise_std), m.measures_range_rate())


def sticky_custody(scenario: Scenario) -> bool:
    """Whether a target out of custody stays out for the rest of the episode.

    Args:
        scenario: the validated :class:`~ssa_marl.scenario.Scenario`.

    Returns:
        The scenario's ``custody_sticky``, or, when it is unset, whether its custody mask is
        on (``masks.custody``: a masked target is never measured again, so its custody is never
        regained; Sec. 5.3.3, the custody mask).

    Example:
        >>> from ssa_marl.scenario import load_scenario
        >>> sticky_custody(load_scenario("environment_encoding_study"))  # custody mask on
        True
        >>> sticky_custody(load_scenario("environment_encoding_study", {"custody_sticky": False}))
        False
    """
    if scenario.custody_sticky is not None:
        return scenario.custody_sticky
    return scenario.masks.custody
