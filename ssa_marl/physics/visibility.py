"""Line-of-sight visibility over a spherical Earth (dissertation Eq. 5.3: a target is visible
from a site when the straight line between them clears the Earth), the visibility of the
``dissertation`` Earth model (:class:`~ssa_marl.physics.earth.SphericalEarth`)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ssa_marl._compat import moved_names
from ssa_marl.physics.constants import EARTH_RADIUS_KM

if not TYPE_CHECKING:  # the names of 0.5 that live elsewhere now (deprecated; not typed)
    __getattr__ = moved_names(__name__)


def visibility_map(
    target_pos_km: np.ndarray, site_pos_km: np.ndarray, min_elevation_rad: float = 0.0
) -> np.ndarray:
    """Visibility function value ``v [N, M]`` (rad) of targets ``[N, 3]`` from sites ``[M, 3]``.

    Eq. 5.3 (the line of sight clears the Earth): ``v = acos(RE/|r_t|) + acos(RE/|r_s|) -
    angle(r_t, r_s)``, the sum of the two horizon angles minus the angle between the
    positions, positive when the line of sight clears the Earth. A minimum elevation ``e``
    shrinks the target's horizon angle to ``acos(RE cos(e) / |r_t|) - e``, so for ground sites
    ``v > 0`` exactly when the target is more than ``e`` above the site's horizon (and
    ``e = 0`` gives Eq. 5.3 unchanged). For a site above the ground the mask is applied from
    its geometric horizon (the dip angle ``acos(RE/|r_s|)``). Positions below the surface
    (possible for poor estimates) are never visible; both positions in the same (ECI or ECEF)
    frame.

    Args:
        target_pos_km: ``[N, 3]`` target positions (km).
        site_pos_km: ``[M, 3]`` site positions (km), in the targets' frame.
        min_elevation_rad: the elevation mask ``e`` (rad), ``0`` for the horizon.

    Returns:
        ``[N, M]`` visibility values (rad); ``v > 0`` means visible.

    Example:
        >>> import numpy as np
        >>> targets = np.array([[7000.0, 0, 0], [0, 7000.0, 0]])
        >>> site = np.array([[6378.1363, 0, 0]])
        >>> visibility_map(targets, site).round(6).tolist()  # overhead; a quarter orbit away
        [[0.4247], [-1.146096]]
        >>> visibility_map(targets, site, np.radians(10.0)).round(6).tolist()
        [[0.282604], [-1.288192]]
    """
    rt = np.asarray(target_pos_km, dtype=float)
    rs = np.asarray(site_pos_km, dtype=float)
    nt = np.maximum(np.linalg.norm(rt, axis=-1), 1e-12)
    ns = np.maximum(np.linalg.norm(rs, axis=-1), 1e-12)
    cos_e = np.cos(min_elevation_rad)
    target_horizon = np.arccos(np.clip(EARTH_RADIUS_KM * cos_e / nt, -1.0, 1.0)) - min_elevation_rad
    site_horizon = np.arccos(np.clip(EARTH_RADIUS_KM / ns, -1.0, 1.0))
    cos_sep = (rt @ rs.T) / (nt[:, None] * ns[None, :])
    separation = np.arccos(np.clip(cos_sep, -1.0, 1.0))
    v = target_horizon[:, None] + site_horizon[None, :] - separation
    # A position inside the Earth sees nothing: v <= 0 whatever the geometry.
    v = np.where((nt < EARTH_RADIUS_KM)[:, None], -separation - min_elevation_rad, v)
    return v
