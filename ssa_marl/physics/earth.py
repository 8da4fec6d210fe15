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

import numpy as np

from ssa_marl.physics.constants import EARTH_ROTATION_RATE_RAD_S
from ssa_marl.physics.frames import geodetic_to_ecef
from ssa_marl.physics.kernels import compiled
from ssa_marl.physics.visibility import visibility_map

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


def rotate_z(vectors: np.ndarray, angle: float) -> np.ndarray:
    """ECEF -> ECI for an Earth turned by ``angle`` about z (``[..., 3]``)."""
    c, s = np.cos(angle), np.sin(angle)
    x, y, z = vectors[..., 0], vectors[..., 1], vectors[..., 2]
    return np.stack([c * x - s * y, s * x + c * y, z], axis=-1)


@dataclass(frozen=True)
class EarthModel:
    """Sites, rotation and visibility of one Earth model (see the module docstring)."""

    name: str
    site_ecef_km: np.ndarray  # [M, 3]
    site_up_ecef: np.ndarray  # [M, 3] unit local verticals
    angle_at_zero_rad: float
    rotation_rate_rad_s: float
    min_elevation_rad: float

    @classmethod
    def build(cls, name: str, lat_deg, lon_deg, alt_km, *, greenwich_angle_deg: float,
              epoch: datetime | None, min_elevation_deg: float) -> EarthModel:  # fmt: skip
        lat, lon = np.radians(lat_deg), np.radians(lon_deg)
        alt = np.asarray(alt_km, dtype=float)
        if name == "dissertation":
            ecef = geodetic_to_ecef(lat, lon, alt)
            up = ecef / np.linalg.norm(ecef, axis=-1, keepdims=True)
            angle, rate = float(np.radians(greenwich_angle_deg)), EARTH_ROTATION_RATE_RAD_S
        elif name == "wgs84":
            if epoch is None:
                raise ValueError("earth.model wgs84 needs the scenario's epoch")
            ecef, up = wgs84_to_ecef(lat, lon, alt), geodetic_up(lat, lon)
            angle, rate = gmst_rad(julian_date(epoch)), IERS_ROTATION_RATE_RAD_S
        else:
            raise ValueError(f"unknown Earth model {name!r}")
        return cls(name, ecef, up, angle, rate, float(np.radians(min_elevation_deg)))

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
        if self.name == "dissertation":
            if compiled():  # the Earth's rotation and Eq. 5.3 in one compiled loop
                from ssa_marl.physics.compiled import visibility_rows

                angle = self.rotation_angle_rad(time_s)
                return visibility_rows(
                    np.ascontiguousarray(pos_km), self.site_ecef_km, angle, self.min_elevation_rad
                )
            return visibility_map(pos_km, self.sites_eci(time_s)[0], self.min_elevation_rad)
        sites, up = self.sites_eci(time_s)
        los = pos_km[:, None, :] - sites[None, :, :]
        dist = np.maximum(np.linalg.norm(los, axis=-1), 1e-12)
        sin_el = np.einsum("nmi,mi->nm", los, up) / dist
        return np.arcsin(np.clip(sin_el, -1.0, 1.0)) - self.min_elevation_rad
