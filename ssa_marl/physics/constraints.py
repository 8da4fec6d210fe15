"""What a sensor needs, beyond its elevation mask, to observe a target now: an optical site
needs darkness, a sunlit target and the Sun away from its line of sight; a radar needs the
target within its range and field of regard.

:class:`SensorConstraints` holds every site's constraints as arrays and answers, for ``N``
positions at one time, which sites may observe which targets (``[N, M]``), vectorised over
targets and over the sites of each kind. The world applies it on top of its Earth model's
visibility (:meth:`ssa_marl.sim.config.WorldConfig.visibility`), so masks, forecasts, features
and measurements share one rule.

Example:
    >>> import numpy as np
    >>> from datetime import datetime
    >>> from ssa_marl.physics.earth import EarthModel
    >>> earth = EarthModel.build("wgs84", [0.0, 0.0], [0.0, 0.0], [0.0, 0.0],
    ...     greenwich_angle_deg=0.0, epoch=datetime(2024, 3, 20, 12), min_elevation_deg=0.0)
    >>> radar = RadarSites(sites=np.array([1]), min_range_km=np.array([0.0]),
    ...                    max_range_km=np.array([1000.0]))
    >>> constraints = SensorConstraints(optical=OpticalSites.at(np.array([0])), radar=radar,
    ...                                 epoch_jd=2460390.0)
    >>> site, up = earth.sites_eci(0.0)  # noon at (0 N, 0 E): the optical site is in daylight
    >>> constraints.allowed(earth, site + np.array([[500.0], [2000.0]]) * up, 0.0).tolist()
    [[False, True], [False, False]]
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ssa_marl._compat import moved_names
from ssa_marl.physics.earth import EarthModel, gmst_rad
from ssa_marl.physics.frames import rotate_z
from ssa_marl.physics.sun import angle_between_rad, elevation_rad, illumination, sun_position_km

if not TYPE_CHECKING:  # the names of 0.5 that live elsewhere now (deprecated; not typed)
    __getattr__ = moved_names(__name__)


@dataclass(frozen=True)
class OpticalSites:
    """The optical sites and their constraints (one entry per site, ``[K]``).

    Attributes:
        sites: ``[K]`` the sites' indices in ``0..M-1``.
        max_sun_elevation_rad: the highest Sun elevation at which the site observes (rad).
        solar_exclusion_rad: the smallest angle between the line of sight and the Sun (rad).
        min_illumination: the smallest fraction of the Sun's disc a target must see past the
            Earth.
        shadow: the Earth-shadow model of each site (``"conical"`` or ``"cylindrical"``).
    """

    sites: np.ndarray  # [K] int
    max_sun_elevation_rad: np.ndarray  # [K]
    solar_exclusion_rad: np.ndarray  # [K]
    min_illumination: np.ndarray  # [K]
    shadow: tuple[str, ...]  # [K]

    @classmethod
    def at(cls, sites: np.ndarray) -> OpticalSites:
        """The default constraints (nautical night, 30 deg from the Sun, half the Sun's disc
        seen, conical shadow) at the sites ``sites [K]``."""
        count = len(sites)
        return cls(np.asarray(sites), np.full(count, np.radians(-12.0)),
                   np.full(count, np.radians(30.0)), np.full(count, 0.5),
                   ("conical",) * count)  # fmt: skip


@dataclass(frozen=True)
class RadarSites:
    """The radar sites and their constraints (one entry per site, ``[K]``; ``nan`` where a limit
    is not set).

    Attributes:
        sites: ``[K]`` the sites' indices in ``0..M-1``.
        min_range_km: the shortest range observed (km).
        max_range_km: the longest range observed (km; ``inf`` for none).
        azimuth_rad: ``[K, 2]`` the azimuth limits (rad clockwise from north; a low above the
            high wraps through north).
        elevation_rad: ``[K, 2]`` the elevation limits (rad).
        face_rad: ``[K, 3]`` a phased array's boresight azimuth and elevation and the half-angle
            of its cone (rad).
    """

    sites: np.ndarray  # [K] int
    min_range_km: np.ndarray  # [K]
    max_range_km: np.ndarray  # [K]
    azimuth_rad: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # [K, 2]
    elevation_rad: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # [K, 2]
    face_rad: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # [K, 3]

    def __post_init__(self) -> None:
        count = len(self.sites)
        for name, width in (("azimuth_rad", 2), ("elevation_rad", 2), ("face_rad", 3)):
            if getattr(self, name).shape[0] != count:  # not given: no such limit at any site
                object.__setattr__(self, name, np.full((count, width), np.nan))


def east_north(up: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The east and north unit vectors of sites with unit verticals ``up [..., 3]`` (east is
    ``z x up``; at a pole, where that vanishes, east is the x axis turned with ``up``).

    Args:
        up: ``[..., 3]`` unit verticals.

    Returns:
        ``(east, north)``, each ``[..., 3]``.

    Example:
        >>> import numpy as np
        >>> east, north = east_north(np.array([1.0, 0.0, 0.0]))
        >>> east.tolist(), north.tolist()
        ([0.0, 1.0, 0.0], [0.0, 0.0, 1.0])
    """
    up = np.asarray(up, dtype=float)
    east = np.cross(np.array([0.0, 0.0, 1.0]), up)
    norm = np.linalg.norm(east, axis=-1, keepdims=True)
    east = np.where(norm > 1e-12, east / np.maximum(norm, 1e-300), np.array([0.0, 1.0, 0.0]))
    return east, np.cross(up, east)


def enu_rotation(up: np.ndarray) -> np.ndarray:
    """The east-north-up axes of sites with unit verticals ``up [..., 3]`` as rows:
    ``[..., 3 (e n u), 3]`` (:func:`east_north`, then the vertical).

    Args:
        up: ``[..., 3]`` unit verticals.

    Returns:
        ``[..., 3, 3]``: ``basis @ v`` is ``v`` in east-north-up components.

    Example:
        >>> import numpy as np
        >>> (enu_rotation(np.array([1.0, 0.0, 0.0])) @ np.array([0.0, 0.0, 2.0])).tolist()
        [0.0, 2.0, 0.0]
    """
    up = np.asarray(up, dtype=float)
    east, north = east_north(up)
    return np.stack([east, north, up], axis=-2)


def _topocentric(
    site_km: np.ndarray, up: np.ndarray, points_km: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The lines of sight ``[N, M, 3]`` in each site's east-north-up axes, and their lengths
    ``[N, M]`` (km)."""
    line = np.asarray(points_km, dtype=float)[:, None, :] - np.asarray(site_km)[None]
    enu = np.einsum("nmj,mcj->nmc", line, enu_rotation(up))
    return enu, np.linalg.norm(enu, axis=-1)


def _azimuth_elevation(enu: np.ndarray, distance: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Azimuths (clockwise from north, ``[0, 2 pi)``) and elevations of east-north-up lines."""
    azimuth = np.mod(np.arctan2(enu[..., 0], enu[..., 1]), 2.0 * np.pi)
    elevation = np.arcsin(np.clip(enu[..., 2] / np.maximum(distance, 1e-300), -1.0, 1.0))
    return azimuth, elevation


def azimuth_elevation_rad(
    site_km: np.ndarray, up: np.ndarray, points_km: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The range, azimuth (clockwise from north, in ``[0, 2 pi)``) and elevation of points from
    sites.

    Args:
        site_km: ``[M, 3]`` site positions (km).
        up: ``[M, 3]`` their unit verticals.
        points_km: ``[N, 3]`` the points (km), in the sites' frame.

    Returns:
        ``(range_km, azimuth_rad, elevation_rad)``, each ``[N, M]``.

    Example:
        >>> import numpy as np
        >>> site, up = np.array([[6378.0, 0, 0]]), np.array([[1.0, 0, 0]])
        >>> r, az, el = azimuth_elevation_rad(site, up, np.array([[6378.0, 0, 100.0]]))
        >>> float(r[0, 0]), float(np.degrees(az[0, 0])), float(np.degrees(el[0, 0]))  # north
        (100.0, 0.0, 0.0)
    """
    enu, distance = _topocentric(site_km, up, points_km)
    return distance, *_azimuth_elevation(enu, distance)


def _within_azimuth(azimuth: np.ndarray, limits: np.ndarray) -> np.ndarray:
    """``azimuth [...]`` inside ``limits [..., 2]`` (wrapping through north when low > high;
    ``nan`` limits allow everything)."""
    low, high = np.mod(limits[..., 0], 2 * np.pi), np.mod(limits[..., 1], 2 * np.pi)
    full = np.isnan(limits[..., 0]) | (np.abs(limits[..., 1] - limits[..., 0]) >= 2 * np.pi)
    inside = np.where(
        low <= high, (azimuth >= low) & (azimuth <= high), (azimuth >= low) | (azimuth <= high)
    )
    return inside | full


def _pairs(where: np.ndarray | None, sites: np.ndarray, count: int) -> tuple[np.ndarray, ...]:
    """The (target, site of the group) pairs to decide: ``(n [P], k [P])``, ``k`` indexing
    ``sites``; every pair when ``where`` is ``None``."""
    if where is None:
        return np.repeat(np.arange(count), len(sites)), np.tile(np.arange(len(sites)), count)
    return np.nonzero(where[:, sites])


def _radar_allows(r: RadarSites, k: np.ndarray, line: np.ndarray, up: np.ndarray) -> np.ndarray:
    """``[P]`` whether radar ``k [P]`` (an index into ``r.sites``) may observe along the ECI
    line of sight ``line [P, 3]``; ``up [K, 3]`` the radars' verticals."""
    enu = np.einsum("pj,pcj->pc", line, enu_rotation(up)[k])
    distance = np.linalg.norm(enu, axis=-1)
    azimuth, elevation = _azimuth_elevation(enu, distance)
    ok = (distance >= r.min_range_km[k]) & (distance <= r.max_range_km[k])
    ok &= _within_azimuth(azimuth, r.azimuth_rad[k])
    low, high = r.elevation_rad[k, 0], r.elevation_rad[k, 1]
    ok &= (np.isnan(low) | (elevation >= low)) & (np.isnan(high) | (elevation <= high))
    face = r.face_rad[k]
    if not np.isnan(face[:, 2]).all():  # a phased array's cone about its boresight
        az, el, half = face[:, 0], face[:, 1], face[:, 2]
        boresight = np.stack(
            [np.cos(el) * np.sin(az), np.cos(el) * np.cos(az), np.sin(el)], axis=-1
        )  # [P, 3] east, north, up
        cos_off = np.sum(enu * boresight, axis=-1) / np.maximum(distance, 1e-300)
        ok &= np.isnan(half) | (cos_off >= np.cos(half))
    return ok


@dataclass(frozen=True)
class SensorConstraints:
    """Every site's constraints beyond the elevation mask, as arrays over the sites of each
    kind; a site in neither group has none.

    Attributes:
        optical: the optical sites, or ``None``.
        radar: the radar sites, or ``None``.
        epoch_jd: the Julian date (UTC) of t = 0, where the Sun is computed from (needed with
            optical sites).
    """

    optical: OpticalSites | None = None
    radar: RadarSites | None = None
    epoch_jd: float | None = None

    def sun_km(self, earth: EarthModel, time_s: float) -> np.ndarray:
        """The Sun's position ``[3]`` (km) in the Earth model's inertial frame at ``time_s``: the
        ephemeris (mean equator and equinox of date) turned to the Earth-fixed frame by the
        Greenwich sidereal angle of the date, then by the model's own rotation angle, so that the
        Sun stands where it does over every site whatever the model's frame."""
        if self.epoch_jd is None:
            raise ValueError("the Sun needs the epoch of t = 0 (epoch_jd)")
        jd = self.epoch_jd + time_s / 86400.0
        fixed = rotate_z(sun_position_km(jd), -gmst_rad(jd))
        return rotate_z(fixed, earth.rotation_angle_rad(time_s))

    def allowed(
        self,
        earth: EarthModel,
        pos_km: np.ndarray,
        time_s: float,
        where: np.ndarray | None = None,
    ) -> np.ndarray:
        """Which sites may observe which positions at ``time_s``, as far as the constraints go
        (the elevation mask is the Earth model's).

        Args:
            earth: the Earth model (the sites, their verticals and the rotation).
            pos_km: ``[N, 3]`` positions in the model's inertial frame (km).
            time_s: the time (s after t = 0).
            where: ``[N, M]`` bool, the pairs to decide (default: all); the others are left
                ``True``. The cost is that of the pairs decided.

        Returns:
            ``[N, M]`` bool: ``True`` where nothing but the elevation mask stands in the way.
        """
        pos = np.asarray(pos_km, dtype=float)
        sites, up = earth.sites_eci(time_s)
        allowed = np.ones((pos.shape[0], sites.shape[0]), dtype=bool)
        if self.optical is not None:
            o = self.optical
            n, k = _pairs(where, o.sites, pos.shape[0])
            if n.size:
                sun = self.sun_km(earth, time_s)
                dark = elevation_rad(sites[o.sites], up[o.sites], sun) <= o.max_sun_elevation_rad
                ok = dark[k]
                rows = np.unique(n)
                fraction = np.empty(pos.shape[0])
                for model in set(o.shadow):  # one shadow computation per model in use
                    uses = np.array([s == model for s in o.shadow])[k]
                    fraction[rows] = illumination(pos[rows], sun, model)  # type: ignore[arg-type]
                    ok &= ~uses | (fraction[n] >= o.min_illumination[k])
                line = pos[n] - sites[o.sites][k]
                ok &= angle_between_rad(line, (sun - sites[o.sites])[k]) >= o.solar_exclusion_rad[k]
                allowed[n, o.sites[k]] = ok
        if self.radar is not None:
            r = self.radar
            n, k = _pairs(where, r.sites, pos.shape[0])
            if n.size:
                allowed[n, r.sites[k]] = _radar_allows(
                    r, k, pos[n] - sites[r.sites][k], up[r.sites]
                )
        return allowed

    def apply(
        self, earth: EarthModel, visibility: np.ndarray, pos_km: np.ndarray, time_s: float
    ) -> np.ndarray:
        """The visibility values with the constraints: unchanged where they allow, at most 0
        (not visible) where they forbid.

        Args:
            earth: the Earth model.
            visibility: ``[N, M]`` the Earth model's values (rad, > 0 visible).
            pos_km: ``[N, 3]`` the positions they are of.
            time_s: the time (s after t = 0).

        Returns:
            ``[N, M]`` the values (rad): ``min(v, 0)`` where a constraint forbids, so ``0``
            says "above the elevation mask, but not observable now".
        """
        # Only where the Earth lets a site see does a constraint change anything.
        allowed = self.allowed(earth, pos_km, time_s, where=visibility > 0)
        return np.where(allowed, visibility, np.minimum(visibility, 0.0))
