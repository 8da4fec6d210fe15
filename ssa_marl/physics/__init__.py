"""Physics layer: constants, frames, orbit propagation, Earth models, visibility and TLEs.

* :mod:`~ssa_marl.physics.constants`: the Earth's radius, gravitational parameter and rotation
  rate of the dissertation;
* :mod:`~ssa_marl.physics.frames`: orbital elements to states, sites, the Earth-fixed to
  inertial rotation;
* :mod:`~ssa_marl.physics.kepler` and :mod:`~ssa_marl.physics.propagators`: two-body (Kepler)
  and J2 propagation;
* :mod:`~ssa_marl.physics.earth`: the Earth models (the dissertation's sphere and WGS84) and
  :mod:`~ssa_marl.physics.visibility`, the sphere's line-of-sight visibility;
* :mod:`~ssa_marl.physics.tle`: TLE files and their SGP4 ephemerides (the ``sgp4`` package);
* :mod:`~ssa_marl.physics.sun`: the Sun's position (a low-precision ephemeris), its elevation
  over a site, and the Earth's shadow (cylindrical or conical);
* :mod:`~ssa_marl.physics.kernels`: the choice of the hot loops' implementation, the numpy
  reference (:mod:`~ssa_marl.physics.vectorised`, the default) or its compiled numba twins
  (:mod:`~ssa_marl.physics.compiled`, the ``fast`` extra).

>>> import numpy as np
>>> from ssa_marl.physics import elements_to_state, propagate
>>> state = elements_to_state(7000.0, 0.0, 0.0, 0.0, 0.0, 0.0)
>>> propagate(state, 60.0).shape
(6,)
"""

from ssa_marl.physics.constants import EARTH_MU_KM3_S2, EARTH_RADIUS_KM, EARTH_ROTATION_RATE_RAD_S
from ssa_marl.physics.frames import (
    earth_rotation_angle_rad,
    ecef_to_eci,
    eci_to_lon_lat_deg,
    elements_to_state,
    geodetic_to_ecef,
)
from ssa_marl.physics.kepler import propagate, propagate_counted
from ssa_marl.physics.vectorised import stumpff
from ssa_marl.physics.visibility import visibility_map

__all__ = [
    "EARTH_MU_KM3_S2",
    "EARTH_RADIUS_KM",
    "EARTH_ROTATION_RATE_RAD_S",
    "earth_rotation_angle_rad",
    "ecef_to_eci",
    "eci_to_lon_lat_deg",
    "elements_to_state",
    "geodetic_to_ecef",
    "propagate",
    "propagate_counted",
    "stumpff",
    "visibility_map",
]
