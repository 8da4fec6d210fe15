"""Two-body propagation by a vectorised universal-variable Kepler solver.

The universal anomaly ``chi`` solves (Vallado, *Fundamentals of Astrodynamics*, Alg. 8;
Curtis, *Orbital Mechanics*, Sec. 3.7)

    F(chi) = (r0.v0 / sqrt(mu)) chi^2 C(z) + (1 - alpha r0) chi^3 S(z) + r0 chi - sqrt(mu) dt = 0,
    z = alpha chi^2,  alpha = 2 / r0 - v0^2 / mu,

for elliptic (alpha > 0), parabolic (alpha = 0) and hyperbolic (alpha < 0) states alike.
``F'(chi)`` is the radius ``r(chi) > 0``, so ``F`` is monotonic and the Laguerre-Conway
iteration used here converges from the short-step guess for every non-degenerate state.
The Lagrange coefficients then map the initial state to the final one.

A state is *degenerate* when the solver cannot produce a finite, converged answer: the orbit
passes through (or starts at) the origin, or the hyperbolic anomaly would overflow. Sigma points
of a hugely uncertain estimate can be like that. Degenerate states are advanced on a straight
line ``r + v dt`` (what two-body motion tends to far from the attractor) and reported, never NaN.
"""

from __future__ import annotations

import numpy as np

from ssa_marl.physics.constants import EARTH_MU_KM3_S2
from ssa_marl.physics.kernels import KERNELS, PhysicsKernels, physics_kernels, set_kernel

_MAX_ITERATIONS = 40
_TOLERANCE = 1e-14  # relative, on chi
_LAGUERRE_N = 5.0
_SERIES_LIMIT = 1.0  # |z| below which the Stumpff functions use their Taylor series
_Z_FLOOR = -4.0e4  # sqrt(-z) <= 200: cosh stays finite; a larger |z| means a degenerate state

# Taylor coefficients of C(z) = sum (-z)^k / (2k+2)!  and  S(z) = sum (-z)^k / (2k+3)!
_C_SERIES = np.array([(-1.0) ** k / np.prod(np.arange(1.0, 2 * k + 3)) for k in range(12)])
_S_SERIES = np.array([(-1.0) ** k / np.prod(np.arange(1.0, 2 * k + 4)) for k in range(12)])

__all__ = ["KERNELS", "propagate", "propagate_counted", "set_kernel", "stumpff"]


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
    c = _horner(_C_SERIES, z)
    s = _horner(_S_SERIES, z)
    big = np.abs(z) >= _SERIES_LIMIT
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


def propagate_counted(
    states_km_kms: np.ndarray,
    dt_s: float,
    mu_km3_s2: float = EARTH_MU_KM3_S2,
    kernels: PhysicsKernels | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Propagate ``[..., 6]`` ECI states by ``dt_s`` seconds of two-body motion.

    Args:
        states_km_kms: ``[..., 6]`` positions (km) and velocities (km/s), finite.
        dt_s: the time step (s); negative steps propagate backwards.
        mu_km3_s2: the gravitational parameter (the dissertation's Earth by default).
        kernels: the implementation (default: the current choice, :func:`set_kernel`).

    Returns:
        The new states (same shape) and a boolean ``[...]`` mask of degenerate states: those
        the solver cannot advance to a finite, converged answer (an orbit through the origin,
        an overflowing hyperbolic anomaly), which were moved on the straight line
        ``r + v dt`` with ``v`` unchanged instead.

    Raises:
        ValueError: a last axis other than 6, or a non-finite state.

    Example:
        >>> import numpy as np
        >>> states, degenerate = propagate_counted(np.array([[7000.0, 0, 0, 0, 7.5, 0]]), 60.0)
        >>> states.shape, degenerate.tolist()
        ((1, 6), [False])
    """
    states = np.asarray(states_km_kms, dtype=float)
    if states.shape[-1:] != (6,):
        raise ValueError(f"states must have shape [..., 6], got {states.shape}")
    if not np.isfinite(states).all():
        raise ValueError("states must be finite")
    batch_shape = states.shape[:-1]
    flat = states.reshape(-1, 6)
    dt = float(dt_s)
    if dt == 0.0 or flat.shape[0] == 0:
        return states.copy(), np.zeros(batch_shape, dtype=bool)
    out, degenerate = (kernels or physics_kernels()).kepler(flat, dt, float(mu_km3_s2))
    return out.reshape(states.shape), degenerate.reshape(batch_shape)


def kepler_numpy(flat: np.ndarray, dt: float, mu_km3_s2: float) -> tuple[np.ndarray, np.ndarray]:
    """The numpy kernel of :func:`propagate_counted`: the universal-variable Kepler solve by
    Laguerre-Conway iteration, vectorised over states.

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
        >>> out, degenerate = kepler_numpy(states, 60.0, 398600.4418)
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
        for _ in range(_MAX_ITERATIONS):
            if idx.size == 0:
                break
            x = chi[idx]
            a, s0, k0, rr = alpha[idx], sigma0[idx], one_minus_ar0[idx], r0[idx]
            z = np.maximum(a * x * x, _Z_FLOOR)
            c, s = stumpff(z)
            x2 = x * x
            f = s0 * x2 * c + k0 * x2 * x * s + rr * x - target
            fp = s0 * x * (1.0 - z * s) + k0 * x2 * c + rr  # = r(chi)
            fpp = s0 * (1.0 - z * c) + k0 * x * (1.0 - z * s)
            disc = np.sqrt(
                np.abs(
                    (_LAGUERRE_N - 1.0) ** 2 * fp * fp - _LAGUERRE_N * (_LAGUERRE_N - 1.0) * f * fpp
                )
            )
            step = _LAGUERRE_N * f / (fp + np.copysign(disc, fp))
            chi[idx] = x - step
            done = np.abs(step) <= _TOLERANCE * np.maximum(1.0, np.abs(x))
            bad = ~np.isfinite(step)
            converged[idx[done]] = True
            idx = idx[~(done | bad)]

        z = alpha * chi * chi
        c, s = stumpff(np.maximum(z, _Z_FLOOR))
        chi2 = chi * chi
        f = 1.0 - chi2 * c / r0
        g = dt - chi2 * chi * s / sqrt_mu
        r_new = f[:, None] * r0v + g[:, None] * v0v
        rn = np.sqrt(np.einsum("ij,ij->i", r_new, r_new))
        fdot = sqrt_mu / (rn * r0) * chi * (z * s - 1.0)
        gdot = 1.0 - chi2 * c / rn
        v_new = fdot[:, None] * r0v + gdot[:, None] * v0v
        out = np.concatenate([r_new, v_new], axis=1)

    degenerate = ~converged | (z < _Z_FLOOR) | ~np.isfinite(out).all(axis=1)
    if degenerate.any():
        out[degenerate, :3] = r0v[degenerate] + dt * v0v[degenerate]
        out[degenerate, 3:] = v0v[degenerate]
    return out, degenerate


def propagate(
    states_km_kms: np.ndarray, dt_s: float, mu_km3_s2: float = EARTH_MU_KM3_S2
) -> np.ndarray:
    """Propagate ``[..., 6]`` ECI states (km, km/s) by ``dt_s`` seconds of two-body motion
    (:func:`propagate_counted` without the mask of degenerate states).

    Args:
        states_km_kms: ``[..., 6]`` positions (km) and velocities (km/s), finite.
        dt_s: the time step (s); negative steps propagate backwards.
        mu_km3_s2: the gravitational parameter (km^3/s^2; the Earth's by default).

    Returns:
        The states after ``dt_s``, of the input's shape.

    Raises:
        ValueError: a last axis other than 6, or a non-finite state.

    Example:
        >>> import numpy as np
        >>> from ssa_marl.physics import propagate
        >>> r = 7000.0; v = np.sqrt(398600.4418 / r)
        >>> period = 2 * np.pi * np.sqrt(r**3 / 398600.4418)
        >>> out = propagate(np.array([r, 0, 0, 0, v, 0]), period)  # one whole orbit
        >>> bool(np.allclose(out, [r, 0, 0, 0, v, 0], atol=1e-8))
        True
    """
    return propagate_counted(states_km_kms, dt_s, mu_km3_s2)[0]
