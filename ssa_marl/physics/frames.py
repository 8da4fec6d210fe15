"""Orbital elements, geodetic sites and the Earth-fixed to inertial rotation.

Frames: ECI is an Earth-centred inertial frame whose x axis points to the Greenwich meridian at
t = 0 rotated by ``greenwich_angle_rad``; ECEF rotates with the Earth about z (at
:data:`EARTH_ROTATION_RATE_RAD_S` in the dissertation's model).

The functions here are those of the dissertation's Earth: a sphere of radius
:data:`EARTH_RADIUS_KM` (dissertation Sec. 3.2, the problem setting: an Earth-fixed ground
network on a spherical, uniformly turning Earth), on which geodetic and geocentric latitude
coincide. There are two Earth models now (``earth.model``, :mod:`ssa_marl.physics.earth`):
``dissertation``, this sphere, and ``wgs84``, with sites on the WGS84 ellipsoid
(:func:`~ssa_marl.physics.earth.wgs84_to_ecef`), the IERS rotation rate and the sidereal angle
of the scenario's epoch. :func:`rotate_z` serves both.
"""

from __future__ import annotations

import numpy as np

from ssa_marl.physics.constants import EARTH_MU_KM3_S2, EARTH_RADIUS_KM, EARTH_ROTATION_RATE_RAD_S


def elements_to_state(
    sma_km: np.ndarray,
    ecc: np.ndarray,
    inc_rad: np.ndarray,
    raan_rad: np.ndarray,
    argp_rad: np.ndarray,
    arg_lat_rad: np.ndarray,
    mu_km3_s2: float = EARTH_MU_KM3_S2,
) -> np.ndarray:
    """The ECI state (position and velocity) of classical orbital elements.

    The anomaly is given as the argument of latitude ``u = argp + true anomaly`` so that
    circular and equatorial orbits (where argp and RAAN are undefined) need no special case:
    the perifocal construction below stays well defined for ``ecc = 0`` and ``inc = 0``.
    All inputs broadcast against each other (shape ``[...]``).

    Args:
        sma_km: semi-major axes (km).
        ecc: eccentricities, ``0 <= ecc < 1``.
        inc_rad: inclinations (rad).
        raan_rad: right ascensions of the ascending node (rad).
        argp_rad: arguments of perigee (rad).
        arg_lat_rad: arguments of latitude ``u`` (rad).
        mu_km3_s2: the gravitational parameter (km^3/s^2; the Earth's by default).

    Returns:
        ``[..., 6]`` ECI states: position (km), then velocity (km/s).

    Example:
        >>> elements_to_state(7000.0, 0.0, 0.0, 0.0, 0.0, 0.0).round(6).tolist()
        [7000.0, 0.0, 0.0, 0.0, 7.546053, 0.0]
        >>> import numpy as np
        >>> elements_to_state(np.array([7000.0, 8000.0]), 0.0, 0.0, 0.0, 0.0, 0.0).shape
        (2, 6)
    """
    sma, ecc, inc, raan, argp, u = np.broadcast_arrays(
        *(
            np.asarray(a, dtype=float)
            for a in (sma_km, ecc, inc_rad, raan_rad, argp_rad, arg_lat_rad)
        )
    )
    nu = u - argp
    p = sma * (1.0 - ecc**2)
    r = p / (1.0 + ecc * np.cos(nu))
    sqrt_mu_p = np.sqrt(mu_km3_s2 / p)
    # Position and velocity in the orbital frame rotated by u (radial/along-track basis).
    cos_u, sin_u = np.cos(u), np.sin(u)
    cos_o, sin_o = np.cos(raan), np.sin(raan)
    cos_i, sin_i = np.cos(inc), np.sin(inc)
    # Unit vectors of the radial direction and the in-plane normal to it (direction of motion
    # for a circular orbit), expressed in ECI.
    rhat = np.stack(
        [
            cos_o * cos_u - sin_o * sin_u * cos_i,
            sin_o * cos_u + cos_o * sin_u * cos_i,
            sin_u * sin_i,
        ],
        axis=-1,
    )
    that = np.stack(
        [
            -cos_o * sin_u - sin_o * cos_u * cos_i,
            -sin_o * sin_u + cos_o * cos_u * cos_i,
            cos_u * sin_i,
        ],
        axis=-1,
    )
    v_radial = sqrt_mu_p * ecc * np.sin(nu)
    v_trans = sqrt_mu_p * (1.0 + ecc * np.cos(nu))
    pos = r[..., None] * rhat
    vel = v_radial[..., None] * rhat + v_trans[..., None] * that
    return np.concatenate([pos, vel], axis=-1)


def geodetic_to_ecef(lat_rad: np.ndarray, lon_rad: np.ndarray, alt_km: np.ndarray) -> np.ndarray:
    """Earth-fixed (ECEF) positions of sites on the dissertation's spherical Earth.

    Latitude is geocentric (equal to geodetic on the sphere); for the WGS84 ellipsoid see
    :func:`ssa_marl.physics.earth.wgs84_to_ecef`.

    Args:
        lat_rad: latitudes (rad), any shape ``[...]``.
        lon_rad: longitudes (rad), broadcast against ``lat_rad``.
        alt_km: altitudes above the sphere of radius :data:`EARTH_RADIUS_KM` (km), broadcast.

    Returns:
        ``[..., 3]`` ECEF positions (km).

    Example:
        >>> import numpy as np
        >>> geodetic_to_ecef(np.radians([0.0, 90.0]), 0.0, 0.0).round(6).tolist()
        [[6378.1363, 0.0, 0.0], [0.0, 0.0, 6378.1363]]
    """
    lat, lon, alt = np.broadcast_arrays(
        *(np.asarray(a, dtype=float) for a in (lat_rad, lon_rad, alt_km))
    )
    r = EARTH_RADIUS_KM + alt
    return np.stack(
        [r * np.cos(lat) * np.cos(lon), r * np.cos(lat) * np.sin(lon), r * np.sin(lat)], axis=-1
    )


def earth_rotation_angle_rad(
    t_s: float | np.ndarray, greenwich_angle_rad: float = 0.0
) -> np.ndarray:
    """Angle of the Greenwich meridian from the ECI x axis at time ``t_s``, for the
    dissertation's Earth turning at the constant :data:`EARTH_ROTATION_RATE_RAD_S`.

    Args:
        t_s: time(s) since t = 0 (s), a number or any array.
        greenwich_angle_rad: the angle at t = 0 (rad).

    Returns:
        The angle(s) (rad, not wrapped), an array of the shape of ``t_s`` (0-d for a number).

    Example:
        >>> import numpy as np
        >>> earth_rotation_angle_rad(np.array([0.0, 100.0]), 1.0).round(9).tolist()
        [1.0, 1.00727]
    """
    return greenwich_angle_rad + EARTH_ROTATION_RATE_RAD_S * np.asarray(t_s, dtype=float)


def ecef_to_eci(
    pos_ecef_km: np.ndarray, t_s: float, greenwich_angle_rad: float = 0.0
) -> np.ndarray:
    """ECI positions of Earth-fixed ones at time ``t_s`` on the dissertation's Earth: a
    rotation about z by :func:`earth_rotation_angle_rad`.

    Args:
        pos_ecef_km: ``[..., 3]`` ECEF positions (km).
        t_s: the time since t = 0 (s).
        greenwich_angle_rad: the Earth's angle at t = 0 (rad).

    Returns:
        ``[..., 3]`` ECI positions (km).

    Example:
        >>> import numpy as np
        >>> ecef_to_eci(np.array([6378.1363, 0.0, 0.0]), 0.0, np.pi / 2).round(6).tolist()
        [0.0, 6378.1363, 0.0]
    """
    return rotate_z(pos_ecef_km, earth_rotation_angle_rad(t_s, greenwich_angle_rad))


def rotate_z(vectors: np.ndarray, angle: float | np.ndarray) -> np.ndarray:
    """``[..., 3]`` vectors turned by ``angle`` (rad) about z: ECEF -> ECI for an Earth turned
    by ``angle`` (either Earth model).

    Args:
        vectors: ``[..., 3]`` vectors (any units).
        angle: the rotation angle (rad), a number or an array broadcast against
            ``vectors[..., 0]``; positive is counter-clockwise seen from +z.

    Returns:
        ``[..., 3]`` the turned vectors (same units).

    Example:
        >>> import numpy as np
        >>> rotate_z(np.array([1.0, 0.0, 0.5]), np.pi / 2).round(12).tolist()
        [0.0, 1.0, 0.5]
    """
    c, s = np.cos(angle), np.sin(angle)
    x, y, z = vectors[..., 0], vectors[..., 1], vectors[..., 2]
    return np.stack([c * x - s * y, s * x + c * y, z], axis=-1)


def eci_to_lon_lat_deg(
    pos_eci_km: np.ndarray, t_s: float, greenwich_angle_rad: float = 0.0
) -> np.ndarray:
    """Geocentric longitude and latitude of ECI positions on the dissertation's Earth at
    time ``t_s`` (the sub-satellite points, e.g. for ground tracks).

    Args:
        pos_eci_km: ``[..., 3]`` ECI positions (km).
        t_s: the time since t = 0 (s).
        greenwich_angle_rad: the Earth's angle at t = 0 (rad).

    Returns:
        ``[..., 2]`` longitude in ``[-180, 180)`` and geocentric latitude in ``[-90, 90]``
        (deg).

    Example:
        >>> import numpy as np
        >>> positions = np.array([[0.0, 7000.0, 0.0], [0.0, 0.0, 7000.0]])
        >>> eci_to_lon_lat_deg(positions, 0.0).round(9).tolist()
        [[90.0, 0.0], [0.0, 90.0]]
    """
    theta = earth_rotation_angle_rad(t_s, greenwich_angle_rad)
    lon = np.arctan2(pos_eci_km[..., 1], pos_eci_km[..., 0]) - theta
    lon = (lon + np.pi) % (2 * np.pi) - np.pi
    rho = np.hypot(pos_eci_km[..., 0], pos_eci_km[..., 1])
    lat = np.arctan2(pos_eci_km[..., 2], rho)
    return np.degrees(np.stack([lon, lat], axis=-1))
