"""Two-body propagation by a universal-variable Kepler solver (the solve itself:
:func:`ssa_marl.physics.vectorised.kepler` and its compiled twin, chosen by
:mod:`ssa_marl.physics.kernels`).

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

from typing import TYPE_CHECKING

import numpy as np

from ssa_marl._compat import moved_names
from ssa_marl.physics.constants import EARTH_MU_KM3_S2
from ssa_marl.physics.kernels import PhysicsKernels, physics_kernels

__all__ = ["propagate", "propagate_counted"]
if not TYPE_CHECKING:  # the names of 0.5 that live elsewhere now (deprecated; not typed)
    __getattr__ = moved_names(__name__)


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
        kernels: the implementation (default: the current choice,
            :func:`~ssa_marl.physics.kernels.set_kernel`; the solve itself is
            :func:`ssa_marl.physics.vectorised.kepler` or its compiled twin).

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
