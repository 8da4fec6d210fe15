"""The universal-variable Kepler solver of :mod:`ssa_marl.physics.kepler` as one compiled loop
(numba; the ``fast`` extra): the same guess, Laguerre-Conway iteration, tolerance, Stumpff
functions and degenerate-state rule, row by row, without numpy's temporaries. Results agree
with the numpy path to 1e-12 relative (tested), not bit for bit (libm and SIMD differ), so it
is chosen explicitly (:func:`ssa_marl.physics.kepler.set_kernel`) and the dissertation
scenarios' reference episodes stay on the numpy path.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ssa_marl.physics.kepler import (
    _C_SERIES,
    _LAGUERRE_N,
    _MAX_ITERATIONS,
    _S_SERIES,
    _SERIES_LIMIT,
    _TOLERANCE,
    _Z_FLOOR,
)


@njit(cache=True, error_model="numpy")
def _stumpff(z: float, c_series: np.ndarray, s_series: np.ndarray) -> tuple[float, float]:
    if abs(z) < _SERIES_LIMIT:
        c = c_series[-1]
        s = s_series[-1]
        for k in range(c_series.size - 2, -1, -1):
            c = c * z + c_series[k]
            s = s * z + s_series[k]
        return c, s
    sq = math.sqrt(abs(z))
    if z > 0:
        return (1.0 - math.cos(sq)) / z, (sq - math.sin(sq)) / sq**3
    return (math.cosh(sq) - 1.0) / -z, (math.sinh(sq) - sq) / sq**3


@njit(cache=True, error_model="numpy")
def propagate_rows(
    flat: np.ndarray, dt: float, mu: float, c_series: np.ndarray, s_series: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """``[K, 6]`` states -> (``[K, 6]`` states after ``dt``, ``[K]`` degenerate flags)."""
    count = flat.shape[0]
    out = np.empty_like(flat)
    degenerate = np.zeros(count, dtype=np.bool_)
    sqrt_mu = math.sqrt(mu)
    target = sqrt_mu * dt
    lag = _LAGUERRE_N
    for i in range(count):
        rx, ry, rz, vx, vy, vz = (
            flat[i, 0],
            flat[i, 1],
            flat[i, 2],
            flat[i, 3],
            flat[i, 4],
            flat[i, 5],
        )
        r0 = math.sqrt(rx * rx + ry * ry + rz * rz)
        v0sq = vx * vx + vy * vy + vz * vz
        rv = rx * vx + ry * vy + rz * vz
        alpha = 2.0 / r0 - v0sq / mu
        sigma0 = rv / sqrt_mu
        k0 = 1.0 - alpha * r0
        chi = sqrt_mu * dt * alpha if alpha > 0 else sqrt_mu * dt / r0
        converged = False
        if math.isfinite(chi) and r0 > 0:
            for _ in range(_MAX_ITERATIONS):
                x = chi
                z = max(alpha * x * x, _Z_FLOOR)
                c, s = _stumpff(z, c_series, s_series)
                x2 = x * x
                f = sigma0 * x2 * c + k0 * x2 * x * s + r0 * x - target
                fp = sigma0 * x * (1.0 - z * s) + k0 * x2 * c + r0
                fpp = sigma0 * (1.0 - z * c) + k0 * x * (1.0 - z * s)
                disc = math.sqrt(abs((lag - 1.0) ** 2 * fp * fp - lag * (lag - 1.0) * f * fpp))
                step = lag * f / (fp + math.copysign(disc, fp))
                chi = x - step
                if abs(step) <= _TOLERANCE * max(1.0, abs(x)):
                    converged = True
                    break
                if not math.isfinite(step):
                    break
        z = alpha * chi * chi
        c, s = _stumpff(max(z, _Z_FLOOR), c_series, s_series)
        chi2 = chi * chi
        f = 1.0 - chi2 * c / r0
        g = dt - chi2 * chi * s / sqrt_mu
        nx, ny, nz = f * rx + g * vx, f * ry + g * vy, f * rz + g * vz
        rn = math.sqrt(nx * nx + ny * ny + nz * nz)
        fdot = sqrt_mu / (rn * r0) * chi * (z * s - 1.0)
        gdot = 1.0 - chi2 * c / rn
        row = (nx, ny, nz, fdot * rx + gdot * vx, fdot * ry + gdot * vy, fdot * rz + gdot * vz)
        finite = True
        for k in range(6):
            out[i, k] = row[k]
            finite = finite and math.isfinite(row[k])
        if not converged or z < _Z_FLOOR or not finite:
            degenerate[i] = True
            out[i, 0], out[i, 1], out[i, 2] = rx + dt * vx, ry + dt * vy, rz + dt * vz
            out[i, 3], out[i, 4], out[i, 5] = vx, vy, vz
    return out, degenerate


def propagate_compiled(flat: np.ndarray, dt: float, mu: float) -> tuple[np.ndarray, np.ndarray]:
    return propagate_rows(np.ascontiguousarray(flat), dt, mu, _C_SERIES, _S_SERIES)
