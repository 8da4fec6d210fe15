"""Orbit propagators behind one seam: objects called as ``propagator(states [..., 6], dt_s) ->
(states, degenerate [...])``, vectorised over every leading axis (targets, sigma points), built
once from the scenario (``truth.propagator``, ``filter.dynamics``) with the kernels of the
world (:mod:`ssa_marl.physics.kernels`).

* ``two_body``: the universal-variable Kepler solution (:func:`~ssa_marl.physics.kepler.
  propagate_counted`), exact for a point-mass Earth; the dissertation's model.
* ``j2``: point mass plus the Earth's oblateness (zonal harmonic J2 about the ECI z axis, the
  spin axis), integrated with fixed-step classical Runge-Kutta (RK4) in substeps of at most
  :data:`J2_MAX_SUBSTEP_S`; metres over a 100 s step against a tight-tolerance DOP853 (tested).

:data:`PROPAGATORS` maps the scenario names to their classes; :func:`propagator` builds one.
A new propagator is one class here and its name in the scenario schema.
Non-finite states are refused; a state that cannot be propagated (at the Earth's centre) moves
on a straight line and is flagged ``degenerate``, as Kepler's does.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from ssa_marl._compat import moved_names
from ssa_marl.physics.constants import EARTH_J2, EARTH_MU_KM3_S2, EARTH_RADIUS_KM
from ssa_marl.physics.kepler import propagate_counted
from ssa_marl.physics.kernels import PhysicsKernels, physics_kernels

Propagator = Callable[[np.ndarray, float], tuple[np.ndarray, np.ndarray]]
"""``(states [..., 6] km and km/s ECI, dt_s) -> (states [..., 6], degenerate [...])``."""

J2_MAX_SUBSTEP_S = 10.0
_MIN_RADIUS_KM = 1.0  # below this the accelerations are meaningless: degenerate
if not TYPE_CHECKING:  # the names of 0.5 that live elsewhere now (deprecated; not typed)
    __getattr__ = moved_names(__name__)


def j2_acceleration(pos_km: np.ndarray) -> np.ndarray:
    """Gravitational acceleration of a point-mass Earth plus its oblateness (the zonal
    harmonic J2 about the ECI z axis, :data:`EARTH_J2`).

    Args:
        pos_km: ``[..., 3]`` ECI positions (km), away from the Earth's centre.

    Returns:
        ``[..., 3]`` accelerations (km/s^2).

    Example:
        >>> import numpy as np
        >>> a = j2_acceleration(np.array([[7000.0, 0, 0], [0, 0, 7000.0]]))
        >>> round(float(a[0, 0]), 9), round(float(a[1, 2]), 9)  # point mass: -0.008134703
        (-0.00814567, -0.008112768)
    """
    x, y, z = pos_km[..., 0], pos_km[..., 1], pos_km[..., 2]
    r2 = x * x + y * y + z * z
    r = np.sqrt(r2)
    k = EARTH_MU_KM3_S2 / (r2 * r)
    j = 1.5 * EARTH_J2 * EARTH_RADIUS_KM**2 / r2
    zz = 5.0 * z * z / r2
    radial = k * (1.0 - j * (zz - 1.0))
    return -np.stack([radial * x, radial * y, k * (1.0 - j * (zz - 3.0)) * z], axis=-1)


def j2(
    states: np.ndarray, dt_s: float, kernels: PhysicsKernels | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Propagate states under a point mass plus J2 (:func:`j2_acceleration`) by classical
    Runge-Kutta (RK4) in equal substeps of at most :data:`J2_MAX_SUBSTEP_S`.

    Args:
        states: ``[..., 6]`` finite ECI states (km, km/s).
        dt_s: the time step (s); negative steps propagate backwards, 0 returns a copy.
        kernels: the implementation of the integration (default: the current choice;
            :func:`ssa_marl.physics.vectorised.j2_rk4` or its compiled twin).

    Returns:
        ``(states [..., 6], degenerate [...])``: the states after ``dt_s``; a state within
        1 km of the Earth's centre is degenerate and moves on the straight line ``r + v dt``.

    Raises:
        ValueError: a last axis other than 6, or a non-finite state.

    Example:
        >>> import numpy as np
        >>> states, degenerate = j2(np.array([[7000.0, 0, 0, 0, 7.546053, 0]]), 100.0)
        >>> states.shape, degenerate.tolist()
        ((1, 6), [False])
    """
    y = np.array(states, dtype=float)
    if y.shape[-1:] != (6,):
        raise ValueError(f"states must have shape [..., 6], got {y.shape}")
    if not np.isfinite(y).all():
        raise ValueError("states must be finite")
    if dt_s == 0:
        return y, np.zeros(y.shape[:-1], dtype=bool)
    degenerate = np.linalg.norm(y[..., :3], axis=-1) < _MIN_RADIUS_KM
    y[degenerate] = 0.0  # propagated harmlessly, replaced below
    y[degenerate, 0] = EARTH_RADIUS_KM
    substeps = max(1, math.ceil(abs(dt_s) / J2_MAX_SUBSTEP_S))
    rk4 = (kernels or physics_kernels()).j2_rk4
    y = rk4(y.reshape(-1, 6), dt_s / substeps, substeps).reshape(y.shape)
    if degenerate.any():
        s = np.asarray(states, dtype=float)[degenerate]
        y[degenerate] = np.concatenate([s[..., :3] + dt_s * s[..., 3:], s[..., 3:]], axis=-1)
    return y, degenerate


class TwoBody:
    """The ``two_body`` propagator: a point-mass Earth, the Kepler solution
    (:func:`~ssa_marl.physics.kepler.propagate_counted`) in the given kernels. Called as
    ``propagator(states [..., 6], dt_s) -> (states, degenerate [...])``.

    Args:
        kernels: the implementation of the Kepler solve (default: the current choice).

    Example:
        >>> import numpy as np
        >>> states, degenerate = TwoBody()(np.array([[7000.0, 0, 0, 0, 7.5, 0]]), 60.0)
        >>> states.shape, degenerate.tolist()
        ((1, 6), [False])
    """

    name = "two_body"

    def __init__(self, kernels: PhysicsKernels | None = None) -> None:
        self.kernels = kernels or physics_kernels()

    def __call__(self, states: np.ndarray, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
        """``(states [..., 6], degenerate [...])`` of ECI ``states [..., 6]`` (km, km/s)
        after ``dt_s`` seconds of two-body motion."""
        return propagate_counted(states, dt_s, kernels=self.kernels)

    def __repr__(self) -> str:
        return f"TwoBody(kernels={self.kernels.name!r})"


class J2:
    """The ``j2`` propagator: a point mass plus the Earth's oblateness J2, integrated by RK4
    (:func:`j2`) in the given kernels. Called as ``propagator(states [..., 6], dt_s) ->
    (states, degenerate [...])``.

    Args:
        kernels: the implementation of the integration (default: the current choice).

    Example:
        >>> import numpy as np
        >>> states, degenerate = J2()(np.array([[7000.0, 0, 0, 0, 7.5, 0]]), 60.0)
        >>> states.shape, degenerate.tolist()
        ((1, 6), [False])
    """

    name = "j2"

    def __init__(self, kernels: PhysicsKernels | None = None) -> None:
        self.kernels = kernels or physics_kernels()

    def __call__(self, states: np.ndarray, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
        """``(states [..., 6], degenerate [...])`` of ECI ``states [..., 6]`` (km, km/s)
        after ``dt_s`` seconds under a point mass plus J2."""
        return j2(states, dt_s, self.kernels)

    def __repr__(self) -> str:
        return f"J2(kernels={self.kernels.name!r})"


PROPAGATORS: dict[str, type[TwoBody] | type[J2]] = {p.name: p for p in (TwoBody, J2)}
"""The scenario's propagator names and their classes."""


def propagator(name: str, kernels: PhysicsKernels | None = None) -> Propagator:
    """The propagator ``name`` of :data:`PROPAGATORS`, running on ``kernels``.

    Args:
        name: ``"two_body"`` or ``"j2"`` (the scenario's ``truth.propagator`` or
            ``filter.dynamics``).
        kernels: the implementation of the hot loops (default: the current choice).

    Returns:
        A :data:`Propagator`: a :class:`TwoBody` or :class:`J2` instance.

    Raises:
        ValueError: an unknown name.

    Example:
        >>> from ssa_marl.physics.kernels import physics_kernels
        >>> propagator("two_body", physics_kernels("numpy"))
        TwoBody(kernels='numpy')
        >>> propagator("j2", physics_kernels("numpy"))
        J2(kernels='numpy')
    """
    if name not in PROPAGATORS:
        raise ValueError(f"unknown propagator {name!r}; allowed: {', '.join(PROPAGATORS)}")
    return PROPAGATORS[name](kernels)


def two_body(states: np.ndarray, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Propagate states under a point-mass Earth: the Kepler solution in the current kernels
    (what ``TwoBody()`` does).

    Args:
        states: ``[..., 6]`` finite ECI states (km, km/s).
        dt_s: the time step (s).

    Returns:
        ``(states [..., 6], degenerate [...])``: the states after ``dt_s`` and the mask of
        those moved on a straight line instead.

    Raises:
        ValueError: a last axis other than 6, or a non-finite state.

    Example:
        >>> import numpy as np
        >>> states, degenerate = two_body(np.zeros((2, 3, 6)) + [7000.0, 0, 0, 0, 7.5, 0], 60.0)
        >>> states.shape, degenerate.shape
        ((2, 3, 6), (2, 3))
    """
    return propagate_counted(states, dt_s)
