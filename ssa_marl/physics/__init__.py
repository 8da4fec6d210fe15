"""Physics layer: constants, frames, two-body propagation, visibility. numpy only."""

from ssa_marl.physics.constants import (
    EARTH_MU_KM3_S2,
    EARTH_RADIUS_KM,
    EARTH_ROTATION_RATE_RAD_S,
)
from ssa_marl.physics.frames import (
    earth_rotation_angle_rad,
    ecef_to_eci,
    eci_to_lon_lat_deg,
    elements_to_state,
    geodetic_to_ecef,
)
from ssa_marl.physics.kepler import propagate, propagate_counted, stumpff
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
