"""Compiled (numba; the ``fast`` extra) twins of the numpy kernels of
:mod:`ssa_marl.physics.vectorised`, with the same names, chosen with
:func:`ssa_marl.physics.kernels.set_kernel`, as loops without numpy's temporaries: the
universal-variable Kepler solve (:func:`kepler`); the visibility of Eq. 5.3 with the Earth's
rotation (:func:`sphere_visibility`); the topocentric elevation above the mask
(:func:`elevation_margin`); and the RK4 integration of a point mass plus J2 (:func:`j2_rk4`, in
the same operations). The solver has the numpy solver's guess, Laguerre-Conway iteration,
tolerance, Stumpff functions and degenerate-state rule (its constants are
:mod:`~ssa_marl.physics.vectorised`'s); it steps all states in lockstep, coordinate by
coordinate and branch-free, so that the compiler vectorises the loops. Results agree with the
numpy path to 1e-12 relative (tested), not bit for bit.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ssa_marl.physics.constants import EARTH_MU_KM3_S2, EARTH_RADIUS_KM
from ssa_marl.physics.vectorised import (
    C_SERIES,
    J2_C,
    LAGUERRE_N,
    MAX_ITERATIONS,
    S_SERIES,
    SERIES_LIMIT,
    TOLERANCE,
    Z_FLOOR,
)

_TERMS = C_SERIES.size


@njit(cache=True, error_model="numpy", inline="always")
def _series(z: float) -> tuple[float, float]:
    """The Stumpff functions' Taylor series (a fixed number of terms: the compiler unrolls it)."""
    c = C_SERIES[_TERMS - 1]
    s = S_SERIES[_TERMS - 1]
    for k in range(_TERMS - 2, -1, -1):
        c = c * z + C_SERIES[k]
        s = s * z + S_SERIES[k]
    return c, s


@njit(cache=True, error_model="numpy")
def _stumpff(z: float) -> tuple[float, float]:
    if abs(z) < SERIES_LIMIT:
        return _series(z)
    sq = math.sqrt(abs(z))
    if z > 0:
        return (1.0 - math.cos(sq)) / z, (sq - math.sin(sq)) / sq**3
    return (math.cosh(sq) - 1.0) / -z, (math.sinh(sq) - sq) / sq**3


@njit(cache=True, error_model="numpy", inline="always")
def _laguerre(x, z, c, s, sigma0, k0, r0, target):
    """One Laguerre-Conway step from ``x`` (``z = max(alpha x^2, floor)``, ``C(z), S(z)``)."""
    x2 = x * x
    lag = LAGUERRE_N
    f = sigma0 * x2 * c + k0 * x2 * x * s + r0 * x - target
    fp = sigma0 * x * (1.0 - z * s) + k0 * x2 * c + r0  # = r(chi)
    fpp = sigma0 * (1.0 - z * c) + k0 * x * (1.0 - z * s)
    disc = math.sqrt(abs((lag - 1.0) ** 2 * fp * fp - lag * (lag - 1.0) * f * fpp))
    return lag * f / (fp + math.copysign(disc, fp))


@njit(cache=True, error_model="numpy", inline="always")
def _lagrange(cols, i, chi, z, c, s, r0, dt, sqrt_mu, converged):
    """State ``i`` (of ``cols [6, K]``) after ``dt`` from the solved ``chi`` (``z = alpha
    chi^2``, ``C, S`` at ``max(z, floor)``), the straight line when degenerate: ``(degenerate,
    x, y, z, vx, vy, vz)``. Branch-free (selects), so that a loop over states vectorises."""
    rx, ry, rz = cols[0, i], cols[1, i], cols[2, i]
    vx, vy, vz = cols[3, i], cols[4, i], cols[5, i]
    chi2 = chi * chi
    f = 1.0 - chi2 * c / r0
    g = dt - chi2 * chi * s / sqrt_mu
    nx, ny, nz = f * rx + g * vx, f * ry + g * vy, f * rz + g * vz
    rn = math.sqrt(nx * nx + ny * ny + nz * nz)
    fdot = sqrt_mu / (rn * r0) * chi * (z * s - 1.0)
    gdot = 1.0 - chi2 * c / rn
    wx, wy, wz = fdot * rx + gdot * vx, fdot * ry + gdot * vy, fdot * rz + gdot * vz
    finite = abs(nx + ny + nz + wx + wy + wz) < np.inf
    d = (not converged) | (z < Z_FLOOR) | (not finite)
    return (d, rx + dt * vx if d else nx, ry + dt * vy if d else ny, rz + dt * vz if d else nz,
            vx if d else wx, vy if d else wy, vz if d else wz)  # fmt: skip


@njit(cache=True, error_model="numpy")
def _kepler_rows(flat: np.ndarray, dt: float, mu: float) -> tuple[np.ndarray, np.ndarray]:
    """``[K, 6]`` states -> (``[K, 6]`` states after ``dt``, ``[K]`` degenerate flags).

    All rows iterate in lockstep (branch-free loops the compiler vectorises; a row that has
    converged, failed or run out of iterations stops changing). A row whose ``z`` leaves the
    Stumpff series' range is solved again on its own with the trigonometric branches."""
    count = flat.shape[0]
    cols = np.ascontiguousarray(flat.T)  # [6, K]: coordinate by coordinate, for the vector loops
    degenerate = np.zeros(count, dtype=np.bool_)
    sqrt_mu = math.sqrt(mu)
    target = sqrt_mu * dt
    r0 = np.empty(count)
    alpha = np.empty(count)
    sigma0 = np.empty(count)
    k0 = np.empty(count)
    chi = np.empty(count)
    live = np.empty(count, dtype=np.bool_)  # still iterating
    converged = np.zeros(count, dtype=np.bool_)
    alone = np.zeros(count, dtype=np.bool_)  # needs the trigonometric Stumpff branches
    for i in range(count):
        rx, ry, rz = cols[0, i], cols[1, i], cols[2, i]
        vx, vy, vz = cols[3, i], cols[4, i], cols[5, i]
        r = math.sqrt(rx * rx + ry * ry + rz * rz)
        a = 2.0 / r - (vx * vx + vy * vy + vz * vz) / mu
        r0[i], alpha[i], k0[i] = r, a, 1.0 - a * r
        sigma0[i] = (rx * vx + ry * vy + rz * vz) / sqrt_mu
        # Initial guess: exact for circular orbits; the short-step guess otherwise.
        chi[i] = target * a if a > 0 else target / r
        live[i] = math.isfinite(chi[i]) and r > 0
    for _ in range(MAX_ITERATIONS):
        remaining = 0
        for i in range(count):
            x = chi[i]
            z = max(alpha[i] * x * x, Z_FLOOR)
            c, s = _series(z)
            step = _laguerre(x, z, c, s, sigma0[i], k0[i], r0[i], target)
            in_series = abs(z) < SERIES_LIMIT
            moving = live[i] and in_series
            done = abs(step) <= TOLERANCE * max(1.0, abs(x))
            chi[i] = x - step if moving else x
            converged[i] = converged[i] or (moving and done)
            alone[i] = alone[i] or (live[i] and not in_series)
            live[i] = moving and not done and math.isfinite(step)
            remaining += live[i]
        if remaining == 0:
            break
    moved = np.empty((6, count))
    for i in range(count):
        z = alpha[i] * chi[i] * chi[i]
        zc = max(z, Z_FLOOR)
        c, s = _series(zc)
        d, x, y, zz, vx, vy, vz = _lagrange(
            cols, i, chi[i], z, c, s, r0[i], dt, sqrt_mu, converged[i]
        )
        degenerate[i] = d
        moved[0, i], moved[1, i], moved[2, i] = x, y, zz
        moved[3, i], moved[4, i], moved[5, i] = vx, vy, vz
        alone[i] = alone[i] | (converged[i] & (abs(zc) >= SERIES_LIMIT))
    out = np.ascontiguousarray(moved.T)
    for row in np.flatnonzero(alone):
        x = target * alpha[row] if alpha[row] > 0 else target / r0[row]
        done = False
        for _ in range(MAX_ITERATIONS):
            z = max(alpha[row] * x * x, Z_FLOOR)
            c, s = _stumpff(z)
            step = _laguerre(x, z, c, s, sigma0[row], k0[row], r0[row], target)
            previous, x = x, x - step
            if abs(step) <= TOLERANCE * max(1.0, abs(previous)):
                done = True
                break
            if not math.isfinite(step):
                break
        z = alpha[row] * x * x
        c, s = _stumpff(max(z, Z_FLOOR))
        (degenerate[row], out[row, 0], out[row, 1], out[row, 2], out[row, 3], out[row, 4],
         out[row, 5]) = _lagrange(cols, row, x, z, c, s, r0[row], dt, sqrt_mu, done)  # fmt: skip
    return out, degenerate


def kepler(flat: np.ndarray, dt: float, mu: float) -> tuple[np.ndarray, np.ndarray]:
    """The numba twin of :func:`ssa_marl.physics.vectorised.kepler`: the compiled Kepler solve
    of a C-contiguous copy of ``flat`` if needed.

    Args:
        flat: ``[K, 6]`` finite ECI states (km, km/s).
        dt: the time step (s), not 0.
        mu: the gravitational parameter (km^3/s^2).

    Returns:
        ``(states [K, 6], degenerate [K])``: the states after ``dt``; degenerate ones moved on
        the straight line ``r + v dt``.
    """
    return _kepler_rows(np.ascontiguousarray(flat), dt, mu)


@njit(cache=True, error_model="numpy")
def sphere_visibility(
    targets: np.ndarray, sites_ecef: np.ndarray, angle: float, min_elevation: float
) -> np.ndarray:
    """The numba twin of :func:`ssa_marl.physics.vectorised.sphere_visibility`:
    :func:`ssa_marl.physics.visibility.visibility_map` of ``[N, 3]`` ECI targets from the
    ``[M, 3]`` ECEF sites of an Earth turned by ``angle`` about z
    (:func:`~ssa_marl.physics.frames.rotate_z`), as one loop."""
    count, num_sites = targets.shape[0], sites_ecef.shape[0]
    out = np.empty((count, num_sites))
    cos_e = math.cos(min_elevation)
    c, s = math.cos(angle), math.sin(angle)
    sites = np.empty((num_sites, 3))
    site_norm = np.empty(num_sites)
    site_horizon = np.empty(num_sites)
    for m in range(num_sites):
        x, y = sites_ecef[m, 0], sites_ecef[m, 1]
        sites[m, 0], sites[m, 1], sites[m, 2] = c * x - s * y, s * x + c * y, sites_ecef[m, 2]
        ns = max(math.sqrt(sites[m, 0] ** 2 + sites[m, 1] ** 2 + sites[m, 2] ** 2), 1e-12)
        site_norm[m] = ns
        site_horizon[m] = math.acos(min(max(EARTH_RADIUS_KM / ns, -1.0), 1.0))
    for i in range(count):
        x, y, z = targets[i, 0], targets[i, 1], targets[i, 2]
        nt = max(math.sqrt(x * x + y * y + z * z), 1e-12)
        horizon = math.acos(min(max(EARTH_RADIUS_KM * cos_e / nt, -1.0), 1.0)) - min_elevation
        for m in range(num_sites):
            dot = x * sites[m, 0] + y * sites[m, 1] + z * sites[m, 2]
            cos_sep = dot / (nt * site_norm[m])
            separation = math.acos(min(max(cos_sep, -1.0), 1.0))
            if nt < EARTH_RADIUS_KM:  # inside the Earth: never visible
                out[i, m] = -separation - min_elevation
            else:
                out[i, m] = horizon + site_horizon[m] - separation
    return out


@njit(cache=True, error_model="numpy", inline="always")
def _j2_acceleration(x: float, y: float, z: float, mu: float, c: float):
    """:func:`~ssa_marl.physics.propagators.j2_acceleration` of one position, ``c`` being
    ``1.5 J2 R^2``, in the same operations."""
    r2 = x * x + y * y + z * z
    r = math.sqrt(r2)
    k = mu / (r2 * r)
    j = c / r2
    zz = 5.0 * z * z / r2
    radial = k * (1.0 - j * (zz - 1.0))
    return -(radial * x), -(radial * y), -(k * (1.0 - j * (zz - 3.0)) * z)


@njit(cache=True, error_model="numpy")
def _j2_rows(states: np.ndarray, h: float, substeps: int, mu: float, c: float) -> np.ndarray:
    # One array per coordinate and the rows innermost: the compiler vectorises the row loop.
    rx, ry, rz = states[:, 0].copy(), states[:, 1].copy(), states[:, 2].copy()
    vx, vy, vz = states[:, 3].copy(), states[:, 4].copy(), states[:, 5].copy()
    half, sixth = 0.5 * h, h / 6.0
    for _ in range(substeps):
        for i in range(states.shape[0]):
            x, y, z, u, v, w = rx[i], ry[i], rz[i], vx[i], vy[i], vz[i]
            a1x, a1y, a1z = _j2_acceleration(x, y, z, mu, c)
            v2x, v2y, v2z = u + half * a1x, v + half * a1y, w + half * a1z
            a2x, a2y, a2z = _j2_acceleration(x + half * u, y + half * v, z + half * w, mu, c)
            v3x, v3y, v3z = u + half * a2x, v + half * a2y, w + half * a2z
            a3x, a3y, a3z = _j2_acceleration(x + half * v2x, y + half * v2y, z + half * v2z, mu, c)
            v4x, v4y, v4z = u + h * a3x, v + h * a3y, w + h * a3z
            a4x, a4y, a4z = _j2_acceleration(x + h * v3x, y + h * v3y, z + h * v3z, mu, c)
            rx[i] = x + sixth * (u + 2.0 * v2x + 2.0 * v3x + v4x)
            ry[i] = y + sixth * (v + 2.0 * v2y + 2.0 * v3y + v4y)
            rz[i] = z + sixth * (w + 2.0 * v2z + 2.0 * v3z + v4z)
            vx[i] = u + sixth * (a1x + 2.0 * a2x + 2.0 * a3x + a4x)
            vy[i] = v + sixth * (a1y + 2.0 * a2y + 2.0 * a3y + a4y)
            vz[i] = w + sixth * (a1z + 2.0 * a2z + 2.0 * a3z + a4z)
    out = np.empty_like(states)
    out[:, 0], out[:, 1], out[:, 2], out[:, 3], out[:, 4], out[:, 5] = rx, ry, rz, vx, vy, vz
    return out


def j2_rk4(states: np.ndarray, h: float, substeps: int) -> np.ndarray:
    """The numba twin of :func:`ssa_marl.physics.vectorised.j2_rk4`: the same RK4
    steps and operations, each substep one vectorised loop over the states (no temporaries).

    Args:
        states: ``[K, 6]`` ECI states (km, km/s), away from the Earth's centre.
        h: the substep (s).
        substeps: how many.

    Returns:
        ``[K, 6]`` the states after ``substeps * h`` seconds.
    """
    return _j2_rows(np.ascontiguousarray(states, dtype=float), h, substeps, EARTH_MU_KM3_S2, J2_C)


@njit(cache=True, error_model="numpy")
def _elevation_rows(
    pos: np.ndarray, sites: np.ndarray, up: np.ndarray, min_elevation: float
) -> np.ndarray:
    count = pos.shape[0]
    out = np.empty((sites.shape[0], count))  # site-major: the target loop vectorises
    px, py, pz = pos[:, 0].copy(), pos[:, 1].copy(), pos[:, 2].copy()
    for m in range(sites.shape[0]):
        sx, sy, sz = sites[m, 0], sites[m, 1], sites[m, 2]
        ux, uy, uz = up[m, 0], up[m, 1], up[m, 2]
        row = out[m]
        for i in range(count):
            dx, dy, dz = px[i] - sx, py[i] - sy, pz[i] - sz
            dist = max(math.sqrt(dx * dx + dy * dy + dz * dz), 1e-12)
            sin_el = (dx * ux + dy * uy + dz * uz) / dist
            row[i] = math.asin(min(max(sin_el, -1.0), 1.0)) - min_elevation
    return out.T.copy()


def elevation_margin(
    pos: np.ndarray, sites: np.ndarray, up: np.ndarray, min_elevation: float
) -> np.ndarray:
    """The numba twin of :func:`ssa_marl.physics.vectorised.elevation_margin`: the topocentric
    elevation of targets above sites' horizons minus the mask, as one loop.

    Args:
        pos: ``[N, 3]`` target positions (km).
        sites: ``[M, 3]`` site positions (km), in the targets' frame.
        up: ``[M, 3]`` the sites' unit verticals.
        min_elevation: the elevation mask (rad).

    Returns:
        ``[N, M]`` elevation minus the mask (rad).
    """

    def c(a: np.ndarray) -> np.ndarray:
        return np.ascontiguousarray(a, dtype=float)

    return _elevation_rows(c(pos), c(sites), c(up), float(min_elevation))
