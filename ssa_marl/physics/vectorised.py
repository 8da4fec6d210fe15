"""The numpy reference of the physics layer's hot loops, and the constants they need: the
universal-variable Kepler solve, the J2 integration, the spherical Earth's visibility and the
topocentric elevation above a mask. :mod:`ssa_marl.physics.kernels` chooses between these and
their compiled twins in :mod:`ssa_marl.physics.compiled`, which have the same names and take
their constants from here; the modules that propagate and see import only the chooser, so the
pair of implementations is a leaf of the layer, below everything that uses it.

The Kepler solve (Vallado, *Fundamentals of Astrodynamics*, Alg. 8; Curtis, *Orbital
Mechanics*, Sec. 3.7) iterates Laguerre-Conway on the universal anomaly from the short-step
guess; a state it cannot advance to a finite, converged answer is *degenerate* and moves on
the straight line ``r + v dt`` (:mod:`ssa_marl.physics.kepler`).
"""

from __future__ import annotations

import numpy as np

from ssa_marl.physics.constants import EARTH_J2, EARTH_MU_KM3_S2, EARTH_RADIUS_KM
from ssa_marl.physics.frames import rotate_z
from ssa_marl.physics.visibility import visibility_map

MAX_ITERATIONS = 40
"""The Laguerre-Conway iterations of the Kepler solve at the most."""
TOLERANCE = 1e-14  # relative, on chi
LAGUERRE_N = 5.0
SERIES_LIMIT = 1.0  # |z| below which the Stumpff functions use their Taylor series
Z_FLOOR = -4.0e4  # sqrt(-z) <= 200: cosh stays finite; a larger |z| means a degenerate state

# Taylor coefficients of C(z) = sum (-z)^k / (2k+2)!  and  S(z) = sum (-z)^k / (2k+3)!
C_SERIES = np.array([(-1.0) ** k / np.prod(np.arange(1.0, 2 * k + 3)) for k in range(12)])
S_SERIES = np.array([(-1.0) ** k / np.prod(np.arange(1.0, 2 * k + 4)) for k in range(12)])


def _horner(coeffs: np.ndarray, z: np.ndarray) -> np.ndarray:
    out = np.full_like(z, coeffs[-1])
    for c in coeffs[-2::-1]:
        out *= z
        out += c
    return out


def stumpff(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Stumpff functions ``C(z), S(z)`` of the universal-variable Kepler equation, any real
    ``z``: ``C = (1 - cos sqrt z) / z`` and ``S = (sqrt z - sin sqrt z) / sqrt z^3`` for
    ``z > 0`` (their hyperbolic forms for ``z < 0``), and their Taylor series for ``|z| < 1``
    (``C(0) = 1/2``, ``S(0) = 1/6``), where the closed forms lose precision.

    Args:
        z: the argument ``alpha chi^2`` (dimensionless), any shape ``[...]``.

    Returns:
        ``(C, S)``, each of the shape of ``z``.

    Example:
        >>> import numpy as np
        >>> c, s = stumpff(np.array([0.0, 1.0, -1.0]))
        >>> c.round(9).tolist(), s.round(9).tolist()
        ([0.5, 0.459697694, 0.543080635], [0.166666667, 0.158529015, 0.175201194])
    """
    z = np.asarray(z, dtype=float)
    c = _horner(C_SERIES, z)
    s = _horner(S_SERIES, z)
    big = np.abs(z) >= SERIES_LIMIT
    if big.any():
        zb = z[big]
        pos = zb > 0
        sq = np.sqrt(np.abs(zb))
        cb = np.empty_like(zb)
        sb = np.empty_like(zb)
        cb[pos] = (1.0 - np.cos(sq[pos])) / zb[pos]
        sb[pos] = (sq[pos] - np.sin(sq[pos])) / sq[pos] ** 3
        neg = ~pos
        cb[neg] = (np.cosh(sq[neg]) - 1.0) / -zb[neg]
        sb[neg] = (np.sinh(sq[neg]) - sq[neg]) / sq[neg] ** 3
        c[big] = cb
        s[big] = sb
    return c, s


def kepler(flat: np.ndarray, dt: float, mu_km3_s2: float) -> tuple[np.ndarray, np.ndarray]:
    """The numpy kernel of :func:`~ssa_marl.physics.kepler.propagate_counted`: the
    universal-variable Kepler solve by Laguerre-Conway iteration, vectorised over states.

    Args:
        flat: ``[K, 6]`` finite ECI states (km, km/s).
        dt: the time step (s), not 0.
        mu_km3_s2: the gravitational parameter (km^3/s^2).

    Returns:
        ``(states [K, 6], degenerate [K])``: the states after ``dt``; degenerate ones moved on
        a straight line.

    Example:
        >>> import numpy as np
        >>> states = np.array([[7000.0, 0, 0, 0, 7.5, 0], [0.0, 0, 0, 0, 0, 0]])
        >>> out, degenerate = kepler(states, 60.0, 398600.4418)
        >>> out.shape, degenerate.tolist()  # the state at the origin cannot be solved
        ((2, 6), [False, True])
    """
    r0v, v0v = flat[:, :3], flat[:, 3:]
    sqrt_mu = np.sqrt(mu_km3_s2)
    r0 = np.sqrt(np.einsum("ij,ij->i", r0v, r0v))
    v0sq = np.einsum("ij,ij->i", v0v, v0v)
    rv = np.einsum("ij,ij->i", r0v, v0v)
    with np.errstate(all="ignore"):
        alpha = 2.0 / r0 - v0sq / mu_km3_s2
        sigma0 = rv / sqrt_mu  # r0.v0 / sqrt(mu)
        one_minus_ar0 = 1.0 - alpha * r0
        # Initial guess: exact for circular orbits; the short-step guess otherwise.
        chi = np.where(alpha > 0, sqrt_mu * dt * alpha, sqrt_mu * dt / r0)
        target = sqrt_mu * dt
        active = np.isfinite(chi) & (r0 > 0)
        converged = np.zeros_like(active)
        idx = np.flatnonzero(active)
        for _ in range(MAX_ITERATIONS):
            if idx.size == 0:
                break
            x = chi[idx]
            a, s0, k0, rr = alpha[idx], sigma0[idx], one_minus_ar0[idx], r0[idx]
            z = np.maximum(a * x * x, Z_FLOOR)
            c, s = stumpff(z)
            x2 = x * x
            f = s0 * x2 * c + k0 * x2 * x * s + rr * x - target
            fp = s0 * x * (1.0 - z * s) + k0 * x2 * c + rr  # = r(chi)
            fpp = s0 * (1.0 - z * c) + k0 * x * (1.0 - z * s)
            disc = np.sqrt(
                np.abs(
                    (LAGUERRE_N - 1.0) ** 2 * fp * fp - LAGUERRE_N * (LAGUERRE_N - 1.0) * f * fpp
                )
            )
            step = LAGUERRE_N * f / (fp + np.copysign(disc, fp))
            chi[idx] = x - step
            done = np.abs(step) <= TOLERANCE * np.maximum(1.0, np.abs(x))
            bad = ~np.isfinite(step)
            converged[idx[done]] = True
            idx = idx[~(done | bad)]

        z = alpha * chi * chi
        c, s = stumpff(np.maximum(z, Z_FLOOR))
        chi2 = chi * chi
        f = 1.0 - chi2 * c / r0
        g = dt - chi2 * chi * s / sqrt_mu
        r_new = f[:, None] * r0v + g[:, None] * v0v
        rn = np.sqrt(np.einsum("ij,ij->i", r_new, r_new))
        fdot = sqrt_mu / (rn * r0) * chi * (z * s - 1.0)
        gdot = 1.0 - chi2 * c / rn
        v_new = fdot[:, None] * r0v + gdot[:, None] * v0v
        out = np.concatenate([r_new, v_new], axis=1)

    degenerate = ~converged | (z < Z_FLOOR) | ~np.isfinite(out).all(axis=1)
    if degenerate.any():
        out[degenerate, :3] = r0v[degenerate] + dt * v0v[degenerate]
        out[degenerate, 3:] = v0v[degenerate]
    return out, degenerate


J2_C = 1.5 * EARTH_J2 * EARTH_RADIUS_KM**2
"""The factor of the J2 acceleration, as :func:`~ssa_marl.physics.propagators.j2_acceleration`
computes it (km^2)."""


def _j2_acceleration_rows(r: np.ndarray, out: np.ndarray) -> np.ndarray:
    """:func:`~ssa_marl.physics.propagators.j2_acceleration` of positions ``r [3, K]`` (one row
    per coordinate) into ``out [3, K]``, in the same operations."""
    x, y, z = r[0], r[1], r[2]
    r2 = x * x + y * y + z * z
    k = EARTH_MU_KM3_S2 / (r2 * np.sqrt(r2))
    j = J2_C / r2
    zz = 5.0 * z * z / r2
    radial = k * (1.0 - j * (zz - 1.0))
    np.negative(np.multiply(radial, x, out=out[0]), out=out[0])
    np.negative(np.multiply(radial, y, out=out[1]), out=out[1])
    np.negative(np.multiply(k * (1.0 - j * (zz - 3.0)), z, out=out[2]), out=out[2])
    return out


def j2_rk4(states: np.ndarray, h: float, substeps: int) -> np.ndarray:
    """The numpy kernel of :func:`~ssa_marl.physics.propagators.j2`'s integration: ``substeps``
    classical Runge-Kutta (RK4) steps of ``h`` seconds under
    :func:`~ssa_marl.physics.propagators.j2_acceleration`, on one row per coordinate (the
    arithmetic of RK4 on the stacked state, element by element).

    Args:
        states: ``[K, 6]`` ECI states (km, km/s), away from the Earth's centre.
        h: the substep (s).
        substeps: how many.

    Returns:
        ``[K, 6]`` the states after ``substeps * h`` seconds.

    Example:
        >>> import numpy as np
        >>> x = j2_rk4(np.array([[7000.0, 0, 0, 0, 7.546053, 0]]), 10.0, 10)
        >>> x.shape, bool(abs(np.linalg.norm(x[0, :3]) - 7000.0) < 1.0)
        ((1, 6), True)
    """
    r, v = np.ascontiguousarray(states[:, :3].T), np.ascontiguousarray(states[:, 3:].T)
    a1, a2, a3, a4 = (np.empty_like(r) for _ in range(4))
    for _ in range(substeps):
        _j2_acceleration_rows(r, a1)
        r2, v2 = r + 0.5 * h * v, v + 0.5 * h * a1
        _j2_acceleration_rows(r2, a2)
        r3, v3 = r + 0.5 * h * v2, v + 0.5 * h * a2
        _j2_acceleration_rows(r3, a3)
        r4, v4 = r + h * v3, v + h * a3
        _j2_acceleration_rows(r4, a4)
        r = r + (h / 6.0) * (v + 2.0 * v2 + 2.0 * v3 + v4)
        v = v + (h / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    return np.concatenate([r.T, v.T], axis=1)


def elevation_margin(
    pos_km: np.ndarray, sites_km: np.ndarray, up: np.ndarray, min_elevation_rad: float
) -> np.ndarray:
    """The true topocentric elevation of targets above sites' horizons, minus the elevation
    mask: ``[N, M]`` (rad, > 0 visible).

    Args:
        pos_km: ``[N, 3]`` target positions (km).
        sites_km: ``[M, 3]`` site positions (km), in the targets' frame.
        up: ``[M, 3]`` the sites' unit verticals.
        min_elevation_rad: the elevation mask (rad).

    Returns:
        ``[N, M]`` elevation minus the mask (rad).

    Example:
        >>> import numpy as np
        >>> site, up = np.array([[6378.0, 0, 0]]), np.array([[1.0, 0, 0]])
        >>> targets = np.array([[6478.0, 0, 0], [6378.0, 100.0, 0]])  # overhead; on the horizon
        >>> np.degrees(elevation_margin(targets, site, up, np.radians(10.0))).round(6).tolist()
        [[80.0], [-10.0]]
    """
    los = pos_km[:, None, :] - sites_km[None, :, :]
    dist = np.maximum(np.linalg.norm(los, axis=-1), 1e-12)
    sin_el = np.einsum("nmi,mi->nm", los, up) / dist
    return np.arcsin(np.clip(sin_el, -1.0, 1.0)) - min_elevation_rad


def sphere_visibility(
    target_pos_km: np.ndarray, site_ecef_km: np.ndarray, angle_rad: float, min_elevation_rad: float
) -> np.ndarray:
    """The numpy kernel of the spherical Earth's visibility:
    :func:`~ssa_marl.physics.visibility.visibility_map` of ECI targets from Earth-fixed sites of
    an Earth turned by ``angle_rad``.

    Args:
        target_pos_km: ``[N, 3]`` ECI target positions (km).
        site_ecef_km: ``[M, 3]`` ECEF site positions (km).
        angle_rad: the Earth's rotation angle now (rad): the sites are turned by it about z.
        min_elevation_rad: the elevation mask (rad).

    Returns:
        ``[N, M]`` visibility values (rad, > 0 visible).

    Example:
        >>> import numpy as np
        >>> targets = np.array([[7000.0, 0, 0], [0, 7000.0, 0]])
        >>> site = np.array([[6378.1363, 0, 0]])
        >>> sphere_visibility(targets, site, np.pi / 2, 0.0).round(6).tolist()  # turned 90 deg
        [[-1.146096], [0.4247]]
    """
    return visibility_map(target_pos_km, rotate_z(site_ecef_km, angle_rad), min_elevation_rad)
