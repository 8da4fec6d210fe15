"""Physical constants, with units in the names and their sources."""

from __future__ import annotations

import math

EARTH_RADIUS_KM = 6378.1363
"""Equatorial radius of the Earth (dissertation, list of symbols; also EGM96 / Vallado)."""

EARTH_MU_KM3_S2 = 398600.4418
"""Geocentric gravitational parameter (EGM96 / WGS-84 value; Vallado, Fundamentals of
Astrodynamics, 4th ed., Table D-1)."""

EARTH_ROTATION_RATE_RAD_S = 7.27e-5
"""Earth rotation rate as used by the dissertation's code (``earth_rotation_rate`` in
github.com/dylan906/clockpunch), about 2 pi / 86400 s. The sidereal rate is 7.2921159e-5 rad/s
(Vallado 4th ed.); the 0.3 % difference moves a site by about 0.4 deg of longitude over an 8 h
episode. Kept for comparability with the published results."""

EARTH_J2 = 1.08262668e-3
"""The Earth's zonal harmonic J2 (unnormalised; EGM96 / WGS-84)."""

TWO_PI = 2.0 * math.pi
