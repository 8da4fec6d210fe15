"""Earth models behind one seam (``earth.model``): where the sites are, how the Earth turns,
what is visible.

* ``dissertation``: a sphere of radius ``EARTH_RADIUS_KM`` (6378.1363 km) turning at
  :data:`EARTH_ROTATION_RATE_RAD_S` (7.27e-5 rad/s, about 0.3 % slow) from
  ``greenwich_angle_deg``; visibility is Eq. 5.3 (:func:`~ssa_marl.physics.visibility.
  visibility_map`). The dissertation scenarios' model, bit-identical to before.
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
from typing import ClassVar

import numpy as np

from ssa_marl.physics.constants import EARTH_ROTATION_RATE_RAD_S
from ssa_marl.physics.frames import geodetic_to_ecef, rotate_z
from ssa_marl.physics.kernels import PhysicsKernels, physics_kernels

WGS84_A_KM = 6378.137
WGS84_F = 1.0 / 298.257223563
WGS84_E2 = WGS84_F * (2.0 - WGS84_F)
IERS_ROTATION_RATE_RAD_S = 7.292115e-5
J2000_JD = 2451545.0


def julian_date(moment: datetime) -> float:
    """Julian date of a UTC ``datetime`` (naive means UTC)."""
    if moment.tzinfo is not None:
        moment = moment.astimezone(timezone.utc).replace(tzinfo=None)
    j2000 = datetime(2000, 1, 1, 12)
    return J2000_JD + (moment - j2000).total_seconds() / 86400.0


def gmst_rad(jd_ut1: float) -> float:
    """Greenwich mean sidereal angle (IAU 1982; Vallado Eq. 3-47), rad in [0, 2 pi)."""
    t = (jd_ut1 - J2000_JD) / 36525.0
    seconds = 67310.54841 + (876600.0 * 3600.0 + 8640184.812866) * t
    seconds += 0.093104 * t**2 - 6.2e-6 * t**3
    return float(np.radians((seconds % 86400.0) / 240.0) % (2 * np.pi))


def wgs84_to_ecef(lat_rad: np.ndarray, lon_rad: np.ndarray, alt_km: np.ndarray) -> np.ndarray:
    """WGS84 geodetic coordinates -> ECEF ``[..., 3]`` (km)."""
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
    """Unit normal of the ellipsoid (local vertical) ``[..., 3]`` in ECEF."""
    lat, lon = np.broadcast_arrays(np.asarray(lat_rad, float), np.asarray(lon_rad, float))
    return np.stack([np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.sin(lat)], axis=-1)


@dataclass(frozen=True)
class EarthModel:
    """Sites, rotation and visibility of an Earth model (module docstring); one subclass per
    ``earth.model``, built by :meth:`build`."""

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
            lat_deg, lon_deg, alt_km: ``[M]`` site coordinates.
            greenwich_angle_deg: the Earth's angle at t = 0 (the dissertation's model).
            epoch: the UTC time of t = 0 (``wgs84``: its sidereal angle).
            min_elevation_deg: the sensors' elevation mask.
            kernels: the implementation of the hot loops (default: the current choice).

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
    def from_sites(cls, lat_rad, lon_rad, alt_km, greenwich_angle_deg, epoch,
                   min_elevation_rad, kernels) -> EarthModel:  # fmt: skip
        raise NotImplementedError

    def rotation_angle_rad(self, time_s: float) -> float:
        return self.angle_at_zero_rad + self.rotation_rate_rad_s * time_s

    @cached_property
    def _site_vectors(self) -> np.ndarray:
        """``[2M, 3]``: the site positions, then their local verticals (ECEF), turned together."""
        return np.concatenate([self.site_ecef_km, self.site_up_ecef])

    def sites_eci(self, time_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Site positions and local verticals ``[M, 3]`` in ECI at ``time_s``."""
        turned = rotate_z(self._site_vectors, self.rotation_angle_rad(time_s))
        count = self.site_ecef_km.shape[0]
        return turned[:count], turned[count:]

    def visibility(self, pos_km: np.ndarray, time_s: float) -> np.ndarray:
        """Visibility values ``[N, M]`` (> 0 visible) of ECI positions ``[N, 3]``."""
        raise NotImplementedError


@dataclass(frozen=True)
class SphericalEarth(EarthModel):
    """The dissertation's Earth: a sphere of radius 6378.1363 km turning at 7.27e-5 rad/s from
    ``greenwich_angle_deg``; visibility is Eq. 5.3 (the line of sight clears the sphere)."""

    name: ClassVar[str] = "dissertation"

    @classmethod
    def from_sites(cls, lat_rad, lon_rad, alt_km, greenwich_angle_deg, epoch,
                   min_elevation_rad, kernels) -> SphericalEarth:  # fmt: skip
        ecef = geodetic_to_ecef(lat_rad, lon_rad, alt_km)
        up = ecef / np.linalg.norm(ecef, axis=-1, keepdims=True)
        return cls(ecef, up, float(np.radians(greenwich_angle_deg)), EARTH_ROTATION_RATE_RAD_S,
                   min_elevation_rad, kernels)  # fmt: skip

    def visibility(self, pos_km: np.ndarray, time_s: float) -> np.ndarray:
        return self.kernels.sphere_visibility(np.ascontiguousarray(pos_km), self.site_ecef_km,
                                              self.rotation_angle_rad(time_s),
                                              self.min_elevation_rad)  # fmt: skip


@dataclass(frozen=True)
class WGS84Earth(EarthModel):
    """WGS84 geodetic sites, the IERS rotation rate and the Greenwich mean sidereal angle of the
    scenario's ``epoch``; visible above ``min_elevation_deg`` of the geodetic horizon."""

    name: ClassVar[str] = "wgs84"

    @classmethod
    def from_sites(cls, lat_rad, lon_rad, alt_km, greenwich_angle_deg, epoch,
                   min_elevation_rad, kernels) -> WGS84Earth:  # fmt: skip
        if epoch is None:
            raise ValueError("earth.model wgs84 needs the scenario's epoch")
        return cls(wgs84_to_ecef(lat_rad, lon_rad, alt_km), geodetic_up(lat_rad, lon_rad),
                   gmst_rad(julian_date(epoch)), IERS_ROTATION_RATE_RAD_S, min_elevation_rad,
                   kernels)  # fmt: skip

    def visibility(self, pos_km: np.ndarray, time_s: float) -> np.ndarray:
        sites, up = self.sites_eci(time_s)
        los = pos_km[:, None, :] - sites[None, :, :]
        dist = np.maximum(np.linalg.norm(los, axis=-1), 1e-12)
        sin_el = np.einsum("nmi,mi->nm", los, up) / dist
        return np.arcsin(np.clip(sin_el, -1.0, 1.0)) - self.min_elevation_rad


EARTH_MODELS: dict[str, type[EarthModel]] = {m.name: m for m in (SphericalEarth, WGS84Earth)}
"""The ``earth.model`` names and their classes: a new model is one subclass and its name in
the scenario schema."""
