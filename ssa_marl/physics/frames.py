"""Orbital elements, geodetic sites and the Earth-fixed to inertial rotation.

Frames: ECI is an Earth-centred inertial frame whose x axis points to the Greenwich meridian at
t = 0 rotated by ``greenwich_angle_rad``; ECEF rotates with the Earth about z at
:data:`EARTH_ROTATION_RATE_RAD_S`. The Earth is a sphere of radius :data:`EARTH_RADIUS_KM`
(dissertation Sec. 3.2), so geodetic and geocentric latitude coincide.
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
    """Classical elements -> ECI state ``[..., 6]`` (km, km/s).

    The anomaly is given as the argument of latitude ``u = argp + true anomaly`` so that
    circular and equatorial orbits (where argp and RAAN are undefined) need no special case:
    the perifocal construction below stays well defined for ``ecc = 0`` and ``inc = 0``.
    All inputs broadcast against each other. ``0 <= ecc < 1``.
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
    """Site on the spherical Earth -> ECEF position ``[..., 3]`` (km)."""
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
    """Angle of the Greenwich meridian from the ECI x axis at time ``t_s`` (constant rate)."""
    return greenwich_angle_rad + EARTH_ROTATION_RATE_RAD_S * np.asarray(t_s, dtype=float)


def ecef_to_eci(
    pos_ecef_km: np.ndarray, t_s: float, greenwich_angle_rad: float = 0.0
) -> np.ndarray:
    """Rotate Earth-fixed positions ``[..., 3]`` to ECI at time ``t_s`` (rotation about z)."""
    return rotate_z(pos_ecef_km, earth_rotation_angle_rad(t_s, greenwich_angle_rad))


def rotate_z(vectors: np.ndarray, angle: float) -> np.ndarray:
    """``[..., 3]`` vectors turned by ``angle`` (rad) about z: ECEF -> ECI for an Earth turned
    by ``angle``.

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
    """ECI positions ``[..., 3]`` -> ``[..., 2]`` geocentric (lon in [-180, 180), lat) degrees."""
    theta = earth_rotation_angle_rad(t_s, greenwich_angle_rad)
    lon = np.arctan2(pos_eci_km[..., 1], pos_eci_km[..., 0]) - theta
    lon = (lon + np.pi) % (2 * np.pi) - np.pi
    rho = np.hypot(pos_eci_km[..., 0], pos_eci_km[..., 1])
    lat = np.arctan2(pos_eci_km[..., 2], rho)
    return np.degrees(np.stack([lon, lat], axis=-1))
