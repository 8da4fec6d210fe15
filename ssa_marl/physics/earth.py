"""Earth models behind one seam (``earth.model``): where the sites are, how the Earth turns,
what is visible.

* ``dissertation``: a sphere of radius ``EARTH_RADIUS_KM`` (6378.1363 km) turning at
  :data:`EARTH_ROTATION_RATE_RAD_S` (7.27e-5 rad/s, about 0.3 % slow) from
  ``greenwich_angle_deg``; visibility from a ground site is the dissertation's Eq. 5.3, the
  line of sight from the site to the target clears the sphere (:func:`~ssa_marl.physics.
  visibility.visibility_map`), and from a site above the ground the topocentric elevation
  above the mask. The dissertation scenarios' model (their sites are on the ground),
  bit-identical to before.
* ``wgs84``: WGS84 geodetic sites, the IERS rotation rate 7.292115e-5 rad/s and the Greenwich
  mean sidereal angle (IAU 1982, Vallado Eq. 3-47) of the scenario's ``epoch`` (UTC taken for
  UT1, within 0.9 s); a target is visible when its true topocentric elevation above the
  site's geodetic horizon exceeds ``min_elevation_deg``, for a site at any altitude (the
  visibility value is ``elevation - min_elevation``, rad).
"""

from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime, timezone
from functools import cached_property
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from ssa_marl._compat import moved_names
from ssa_marl.physics.constants import EARTH_RADIUS_KM, EARTH_ROTATION_RATE_RAD_S
from ssa_marl.physics.frames import geodetic_to_ecef, rotate_z
from ssa_marl.physics.kernels import PhysicsKernels, physics_kernels

if not TYPE_CHECKING:  # the names of 0.5 that live elsewhere now (deprecated; not typed)
    __getattr__ = moved_names(__name__)

WGS84_A_KM = 6378.137
WGS84_F = 1.0 / 298.257223563
WGS84_E2 = WGS84_F * (2.0 - WGS84_F)
IERS_ROTATION_RATE_RAD_S = 7.292115e-5
J2000_JD = 2451545.0


def julian_date(moment: datetime) -> float:
    """Julian date of a UTC ``datetime``: days since noon of 1 January 4713 BC (Julian).

    Args:
        moment: the time; a naive ``datetime`` is taken as UTC, an aware one is converted to
            UTC first.

    Returns:
        The Julian date (days), e.g. ``2451545.0`` at J2000 (2000-01-01 12:00 UTC).

    Example:
        >>> from datetime import datetime, timezone
        >>> julian_date(datetime(2000, 1, 1, 12))
        2451545.0
        >>> julian_date(datetime(2024, 6, 1, tzinfo=timezone.utc))
        2460462.5
    """
    if moment.tzinfo is not None:
        moment = moment.astimezone(timezone.utc).replace(tzinfo=None)
    j2000 = datetime(2000, 1, 1, 12)
    return J2000_JD + (moment - j2000).total_seconds() / 86400.0


def gmst_rad(jd_ut1: float) -> float:
    """Greenwich mean sidereal angle: how far the Greenwich meridian has turned from the
    vernal equinox (the IAU 1982 model, Vallado, *Fundamentals of Astrodynamics*, Eq. 3-47).

    Args:
        jd_ut1: the Julian date in UT1 (days); UTC is close enough here (within 0.9 s).

    Returns:
        The angle (rad) in ``[0, 2 pi)``.

    Example:
        >>> round(gmst_rad(2451545.0), 6)  # J2000: 280.46 deg
        4.894961
    """
    t = (jd_ut1 - J2000_JD) / 36525.0
    seconds = 67310.54841 + (876600.0 * 3600.0 + 8640184.812866) * t
    seconds += 0.093104 * t**2 - 6.2e-6 * t**3
    return float(np.radians((seconds % 86400.0) / 240.0) % (2 * np.pi))


def wgs84_to_ecef(lat_rad: np.ndarray, lon_rad: np.ndarray, alt_km: np.ndarray) -> np.ndarray:
    """Earth-fixed (ECEF) positions of points given in WGS84 geodetic coordinates.

    Args:
        lat_rad: geodetic latitudes (rad), any shape ``[...]``.
        lon_rad: longitudes (rad), broadcast against ``lat_rad``.
        alt_km: heights above the ellipsoid (km), broadcast against ``lat_rad``.

    Returns:
        ``[..., 3]`` ECEF positions (km) on the WGS84 ellipsoid (equatorial radius 6378.137
        km, flattening 1 / 298.257223563).

    Example:
        >>> import numpy as np
        >>> wgs84_to_ecef(np.radians([0.0, 90.0]), 0.0, 0.0).round(6).tolist()
        [[6378.137, 0.0, 0.0], [0.0, 0.0, 6356.752314]]
    """
    lat, lon, alt = np.broadcast_arrays(
        *(np.asarray(a, dtype=float) for a in (lat_rad, lon_rad, alt_km))
    )
    n = WGS84_A_KM / np.sqrt(1.0 - WGS84_E2 * np.sin(lat) ** 2)
    return np.stack(
        [
            (n + alt) * np.cos(lat) * np.cos(lon),
            (n + alt) * np.cos(lat) * np.sin(lon),
            (n * (1.0 - WGS84_E2) + alt) * np.sin(lat),
        ],
        axis=-1,
    )


def geodetic_up(lat_rad: np.ndarray, lon_rad: np.ndarray) -> np.ndarray:
    """The local vertical of geodetic coordinates: the unit normal of the ellipsoid, ECEF.

    Args:
        lat_rad: geodetic latitudes (rad), any shape ``[...]``.
        lon_rad: longitudes (rad), broadcast against ``lat_rad``.

    Returns:
        ``[..., 3]`` unit vectors (ECEF) pointing up from the ellipsoid.

    Example:
        >>> import numpy as np
        >>> geodetic_up(0.0, np.pi / 2).round(12).tolist()
        [0.0, 1.0, 0.0]
    """
    lat, lon = np.broadcast_arrays(np.asarray(lat_rad, float), np.asarray(lon_rad, float))
    return np.stack([np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.sin(lat)], axis=-1)


@dataclass(frozen=True)
class EarthModel:
    """An Earth model: where the sensor sites are, how the Earth turns, what a site can see.

    One subclass per scenario ``earth.model`` (:data:`EARTH_MODELS`): :class:`SphericalEarth`
    (``dissertation``) and :class:`WGS84Earth` (``wgs84``); build one with :meth:`build`.

    Attributes:
        site_ecef_km: ``[M, 3]`` Earth-fixed site positions (km).
        site_up_ecef: ``[M, 3]`` the sites' unit local verticals (ECEF).
        angle_at_zero_rad: the Earth's rotation angle at t = 0 (rad).
        rotation_rate_rad_s: its rotation rate (rad/s).
        min_elevation_rad: the sensors' elevation mask (rad).
        kernels: the implementation of the hot loops (:class:`PhysicsKernels`).

    Example:
        >>> import numpy as np
        >>> earth = EarthModel.build("dissertation", [0.0, 45.0], [0.0, 0.0], [0.0, 0.0],
        ...                          greenwich_angle_deg=0.0, epoch=None, min_elevation_deg=0.0)
        >>> type(earth).__name__, earth.site_ecef_km.shape
        ('SphericalEarth', (2, 3))
        >>> (earth.visibility(np.array([[7000.0, 0, 0], [-7000.0, 0, 0]]), 0.0) > 0).tolist()
        [[True, False], [False, False]]
    """

    site_ecef_km: np.ndarray  # [M, 3]
    site_up_ecef: np.ndarray  # [M, 3] unit local verticals
    angle_at_zero_rad: float
    rotation_rate_rad_s: float
    min_elevation_rad: float
    kernels: PhysicsKernels

    name: ClassVar[str]

    @staticmethod
    def build(name: str, lat_deg, lon_deg, alt_km, *, greenwich_angle_deg: float,
              epoch: datetime | None, min_elevation_deg: float,
              kernels: PhysicsKernels | None = None) -> EarthModel:  # fmt: skip
        """The Earth model ``name`` (:data:`EARTH_MODELS`) with sites at geodetic ``lat_deg``,
        ``lon_deg`` (deg) and ``alt_km``.

        Args:
            name: ``"dissertation"`` or ``"wgs84"``.
            lat_deg: ``[M]`` geodetic site latitudes (deg).
            lon_deg: ``[M]`` site longitudes (deg).
            alt_km: ``[M]`` site altitudes (km).
            greenwich_angle_deg: the Earth's angle at t = 0 (deg; the dissertation's model).
            epoch: the UTC time of t = 0 (``wgs84``: its sidereal angle); may be ``None`` for
                ``dissertation``.
            min_elevation_deg: the sensors' elevation mask (deg).
            kernels: the implementation of the hot loops (default: the current choice).

        Returns:
            The model's subclass instance (:class:`SphericalEarth` or :class:`WGS84Earth`).

        Raises:
            ValueError: an unknown model, or ``wgs84`` without an epoch.
        """
        if name not in EARTH_MODELS:
            raise ValueError(f"unknown Earth model {name!r}; allowed: {', '.join(EARTH_MODELS)}")
        lat, lon = np.radians(lat_deg), np.radians(lon_deg)
        alt = np.asarray(alt_km, dtype=float)
        return EARTH_MODELS[name].from_sites(lat, lon, alt, greenwich_angle_deg, epoch,
                                             float(np.radians(min_elevation_deg)),
                                             kernels or physics_kernels())  # fmt: skip

    @classmethod
    def from_sites(
        cls, lat_rad, lon_rad, alt_km, greenwich_angle_deg, epoch, min_elevation_rad, kernels
    ) -> EarthModel:
        """The model with sites at the given coordinates (each subclass places them its way).

        Args:
            lat_rad: ``[M]`` geodetic site latitudes (rad).
            lon_rad: ``[M]`` site longitudes (rad).
            alt_km: ``[M]`` site altitudes (km).
            greenwich_angle_deg: the Earth's angle at t = 0 (deg), used by ``dissertation``.
            epoch: the UTC ``datetime`` of t = 0 (or ``None``), used by ``wgs84``.
            min_elevation_rad: the sensors' elevation mask (rad).
            kernels: the :class:`PhysicsKernels` to keep.

        Returns:
            An instance of the subclass.

        Raises:
            NotImplementedError: called on the base class.
        """
        raise NotImplementedError

    def rotation_angle_rad(self, time_s: float) -> float:
        """The Earth's rotation angle (rad) at ``time_s`` seconds after t = 0: the angle at
        t = 0 plus the rotation rate times the time (not wrapped to ``[0, 2 pi)``)."""
        return self.angle_at_zero_rad + self.rotation_rate_rad_s * time_s

    @cached_property
    def _site_vectors(self) -> np.ndarray:
        """``[2M, 3]``: the site positions, then their local verticals (ECEF), turned together."""
        return np.concatenate([self.site_ecef_km, self.site_up_ecef])

    def sites_eci(self, time_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Site positions (km) and unit local verticals, both ``[M, 3]`` in ECI at ``time_s``
        (s after t = 0): the Earth-fixed vectors turned by :meth:`rotation_angle_rad`."""
        turned = rotate_z(self._site_vectors, self.rotation_angle_rad(time_s))
        count = self.site_ecef_km.shape[0]
        return turned[:count], turned[count:]

    def visibility(self, pos_km: np.ndarray, time_s: float) -> np.ndarray:
        """How visible each target is from each site at ``time_s``.

        Args:
            pos_km: ``[N, 3]`` ECI target positions (km).
            time_s: the time (s after t = 0).

        Returns:
            ``[N, M]`` visibility values (rad); a target is visible from a site where its
            value is > 0.
        """
        raise NotImplementedError


@dataclass(frozen=True)
class SphericalEarth(EarthModel):
    """The dissertation's Earth: a sphere of radius 6378.1363 km turning at 7.27e-5 rad/s from
    ``greenwich_angle_deg``; visibility is Eq. 5.3 (the line of sight from the site to the
    target clears the sphere, with the elevation mask), computed by the kernels'
    ``sphere_visibility``. Geodetic and geocentric latitude coincide on it.

    Example:
        >>> import numpy as np
        >>> earth = EarthModel.build("dissertation", [0.0], [0.0], [0.0],
        ...                          greenwich_angle_deg=0.0, epoch=None, min_elevation_deg=0.0)
        >>> earth.site_ecef_km.round(4).tolist(), round(earth.rotation_angle_rad(100.0), 9)
        ([[6378.1363, 0.0, 0.0]], 0.00727)
    """

    name: ClassVar[str] = "dissertation"

    @classmethod
    def from_sites(
        cls, lat_rad, lon_rad, alt_km, greenwich_angle_deg, epoch, min_elevation_rad, kernels
    ) -> SphericalEarth:
        """Sites on the sphere (radial local verticals), the Earth at ``greenwich_angle_deg``
        (deg) at t = 0 turning at 7.27e-5 rad/s; ``epoch`` is ignored.

        Args:
            lat_rad: ``[M]`` site latitudes (rad).
            lon_rad: ``[M]`` site longitudes (rad).
            alt_km: ``[M]`` site altitudes (km) above the sphere.
            greenwich_angle_deg: the Earth's angle at t = 0 (deg).
            epoch: ignored.
            min_elevation_rad: the sensors' elevation mask (rad).
            kernels: the :class:`PhysicsKernels` to keep.

        Returns:
            The spherical Earth with those sites.
        """
        ecef = geodetic_to_ecef(lat_rad, lon_rad, alt_km)
        up = ecef / np.linalg.norm(ecef, axis=-1, keepdims=True)
        return cls(ecef, up, float(np.radians(greenwich_angle_deg)), EARTH_ROTATION_RATE_RAD_S,
                   min_elevation_rad, kernels)  # fmt: skip

    @cached_property
    def _elevated(self) -> np.ndarray:
        """``[M]`` bool: the sites above (or below) the sphere's surface."""
        return np.abs(np.linalg.norm(self.site_ecef_km, axis=1) - EARTH_RADIUS_KM) > 1e-9

    def visibility(self, pos_km: np.ndarray, time_s: float) -> np.ndarray:
        """Visibility values ``[N, M]`` (rad, > 0 visible) of ECI targets ``pos_km [N, 3]`` at
        ``time_s``. From a ground site, Eq. 5.3: the margin by which the line of sight clears
        the sphere with the elevation mask (:func:`~ssa_marl.physics.visibility.
        visibility_map`), positive exactly when the target is above the mask. From a site
        above the ground, the true topocentric elevation minus the mask
        (:func:`ssa_marl.physics.vectorised.elevation_margin`): Eq. 5.3 would apply the mask
        from the site's geometric horizon, below its local horizontal, and see targets under
        the mask."""
        pos = np.ascontiguousarray(pos_km)
        values = self.kernels.sphere_visibility(
            pos, self.site_ecef_km, self.rotation_angle_rad(time_s), self.min_elevation_rad
        )
        if self._elevated.any():
            sites, up = self.sites_eci(time_s)
            high = self._elevated
            values[:, high] = self.kernels.elevation_margin(
                pos, sites[high], up[high], self.min_elevation_rad
            )
        return values


@dataclass(frozen=True)
class WGS84Earth(EarthModel):
    """WGS84 geodetic sites, the IERS rotation rate and the Greenwich mean sidereal angle of the
    scenario's ``epoch``; visible above ``min_elevation_deg`` of the geodetic horizon.

    Example:
        >>> import numpy as np
        >>> from datetime import datetime
        >>> earth = EarthModel.build("wgs84", [0.0], [0.0], [0.0], greenwich_angle_deg=0.0,
        ...                          epoch=datetime(2024, 6, 1), min_elevation_deg=10.0)
        >>> site, up = earth.sites_eci(0.0)
        >>> round(float(earth.visibility(site + 500.0 * up, 0.0)[0, 0]), 6)  # 90 - 10 deg
        1.396263
    """

    name: ClassVar[str] = "wgs84"

    @classmethod
    def from_sites(
        cls, lat_rad, lon_rad, alt_km, greenwich_angle_deg, epoch, min_elevation_rad, kernels
    ) -> WGS84Earth:
        """Sites on the WGS84 ellipsoid (geodetic local verticals), the Earth at the Greenwich
        mean sidereal angle of ``epoch`` at t = 0, turning at the IERS rate 7.292115e-5 rad/s;
        ``greenwich_angle_deg`` is ignored.

        Args:
            lat_rad: ``[M]`` geodetic site latitudes (rad).
            lon_rad: ``[M]`` site longitudes (rad).
            alt_km: ``[M]`` site heights above the ellipsoid (km).
            greenwich_angle_deg: ignored.
            epoch: the UTC ``datetime`` of t = 0.
            min_elevation_rad: the sensors' elevation mask (rad).
            kernels: the :class:`PhysicsKernels` to keep.

        Returns:
            The WGS84 Earth with those sites.

        Raises:
            ValueError: ``epoch`` is ``None``.
        """
        if epoch is None:
            raise ValueError("earth.model wgs84 needs the scenario's epoch")
        return cls(wgs84_to_ecef(lat_rad, lon_rad, alt_km), geodetic_up(lat_rad, lon_rad),
                   gmst_rad(julian_date(epoch)), IERS_ROTATION_RATE_RAD_S, min_elevation_rad,
                   kernels)  # fmt: skip

    def visibility(self, pos_km: np.ndarray, time_s: float) -> np.ndarray:
        """Elevation above the elevation mask, ``[N, M]`` (rad, > 0 visible), of ECI targets
        ``pos_km [N, 3]`` at ``time_s``: the true topocentric elevation of each target above
        each site's geodetic horizon minus ``min_elevation_rad``."""
        sites, up = self.sites_eci(time_s)
        return self.kernels.elevation_margin(pos_km, sites, up, self.min_elevation_rad)


EARTH_MODELS: dict[str, type[EarthModel]] = {m.name: m for m in (SphericalEarth, WGS84Earth)}
"""The ``earth.model`` names and their classes: a new model is one subclass and its name in
the scenario schema."""
