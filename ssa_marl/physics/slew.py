"""How long a sensor takes to turn from where it points to a new line of sight, and where it
points after turning for a while: the geometry of slewing, vectorised over any batch axes.

A sensor's pointing is a unit vector in its site's east-north-up axes (a mount fixed to the
ground holds its azimuth and elevation). Turning from pointing ``p`` to a line of sight ``q``
takes ``angle(p, q) / rate + settle``: the slew along the great circle at ``rate``, then the
time the mount needs to settle before it measures.

Example:
    >>> import numpy as np
    >>> zenith, east = np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0])
    >>> float(slew_time_s(zenith, east, np.radians(2.0), 5.0))  # 90 deg at 2 deg/s, 5 s settle
    50.0
    >>> turn_towards(zenith, east, np.radians(30.0)).round(6).tolist()  # 30 deg of the way
    [0.5, 0.0, 0.866025]
"""

from __future__ import annotations

import numpy as np

from ssa_marl.physics.sun import angle_between_rad


def slew_time_s(
    pointing: np.ndarray, line: np.ndarray, rate_rad_s: np.ndarray | float, settle_s
) -> np.ndarray:
    """The time to slew from ``pointing`` onto ``line`` and settle.

    Args:
        pointing: ``[..., 3]`` where the sensors point (any length; only directions count).
        line: ``[..., 3]`` the new lines of sight, broadcast against ``pointing``.
        rate_rad_s: the slew rates (rad/s, broadcast against the angles); ``inf`` turns at once.
        settle_s: the settling times (s), broadcast likewise.

    Returns:
        ``[...]`` times (s): ``angle / rate + settle``.

    Example:
        >>> import numpy as np
        >>> float(slew_time_s(np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, 1.0]), np.inf, 3.0))
        3.0
    """
    return angle_between_rad(pointing, line) / rate_rad_s + settle_s


def turn_towards(pointing: np.ndarray, line: np.ndarray, max_angle_rad) -> np.ndarray:
    """Where a sensor points after turning from ``pointing`` towards ``line`` along the great
    circle by at most ``max_angle_rad``: on ``line`` if it is nearer than that.

    Args:
        pointing: ``[..., 3]`` unit vectors.
        line: ``[..., 3]`` the directions turned to (any length), broadcast against ``pointing``.
        max_angle_rad: ``[...]`` the largest turn (rad), broadcast likewise.

    Returns:
        ``[..., 3]`` unit vectors. From exactly opposite ``line`` the turn goes up, towards the
        zenith (from the zenith or the nadir, towards the east).

    Example:
        >>> import numpy as np
        >>> turn_towards(np.array([0.0, 0.0, 1.0]), np.array([0.0, 5.0, 0.0]), 4.0).tolist()
        [0.0, 1.0, 0.0]
    """
    p = np.asarray(pointing, dtype=float)
    q = np.asarray(line, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    p, q = np.broadcast_arrays(p, q)
    angle = angle_between_rad(p, q)
    step = np.minimum(np.asarray(max_angle_rad, dtype=float), angle)[..., None]
    across = q - np.sum(p * q, axis=-1, keepdims=True) * p  # q's part normal to p
    norm = np.linalg.norm(across, axis=-1, keepdims=True)
    if np.any(norm <= 1e-12):  # opposite (or equal) directions: any normal will do
        fallback = np.cross(p, np.cross(np.array([0.0, 0.0, 1.0]), p))
        fallback = np.where(
            np.linalg.norm(fallback, axis=-1, keepdims=True) > 1e-12, fallback, [1.0, 0.0, 0.0]
        )
        across = np.where(norm > 1e-12, across, fallback)
        norm = np.linalg.norm(across, axis=-1, keepdims=True)
    turned = np.cos(step) * p + np.sin(step) * across / norm
    turned = np.where(step >= angle[..., None], q, turned)
    return turned / np.linalg.norm(turned, axis=-1, keepdims=True)
