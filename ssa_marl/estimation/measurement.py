"""Measurement models of a sensor site: what a tasked sensor measures of a target.

* ``full_state`` (the dissertation's, the default): ``z = x + N(0, R)`` with ``R`` the filter's
  ``measurement_noise_diag``; linear, so the bank's closed-form update is exact.
* ``range_az_el`` (radar): topocentric range (km), azimuth (rad, from north through east, in
  [0, 2 pi)) and elevation (rad) from the site, optionally with the range rate (km/s).
* ``ra_dec`` (optical): topocentric right ascension (rad, [0, 2 pi)) and declination (rad),
  i.e. the direction of the line of sight in the inertial frame.

Each model is a vectorised ``h(states [..., 6], site) -> [..., p]`` over targets and sigma
points, with the indices of its wrapped angles (residuals are taken modulo 2 pi there) and a
diagonal noise. The site geometry (:class:`SiteFrame`) is ECI at the time of the measurement:
position, velocity (the Earth's rotation) and the local east-north-up axes.

Re-initialisation from a measurement (:meth:`MeasurementModel.reinitialise`): a full state gives
the whole state; range, azimuth and elevation give the position (velocity and its covariance
kept from the prior); angles alone give no state, so a failed update there keeps the prior.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

TWO_PI = 2.0 * np.pi


@dataclass(frozen=True)
class SiteFrame:
    """One site at one time, ECI.

    Attributes:
        position: ``[3]`` the site's position (km).
        velocity: ``[3]`` its velocity (km/s), from the Earth's rotation.
        enu: ``[3, 3]`` its local axes, rows: the east, north and up unit vectors.
    """

    position: np.ndarray
    velocity: np.ndarray
    enu: np.ndarray


def site_frames(positions: np.ndarray, rotation_rate: float, up: np.ndarray) -> list[SiteFrame]:
    """The :class:`SiteFrame` of each site at one time, from its ECI position and vertical.

    East is ``z x up`` normalised (``+y`` at a pole, where it is undefined), north is
    ``up x east``; the velocity is that of a point turning with the Earth about z.

    Args:
        positions: ``[M, 3]`` ECI site positions (km).
        rotation_rate: the Earth's rotation rate about z (rad/s).
        up: ``[M, 3]`` the sites' unit local verticals (ECI).

    Returns:
        ``M`` frames, in site order.

    Example:
        >>> import numpy as np
        >>> (frame,) = site_frames(np.array([[6378.1363, 0, 0]]), 7.27e-5, np.array([[1.0, 0, 0]]))
        >>> frame.enu.round(6).tolist()  # east, north, up
        [[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]]
        >>> round(float(frame.velocity[1]), 6)  # km/s eastwards
        0.463691
    """
    z = np.array([0.0, 0.0, 1.0])
    frames = []
    for r, u in zip(positions, up, strict=True):
        east = np.cross(z, u)
        norm = np.linalg.norm(east)
        east = east / norm if norm > 1e-12 else np.array([0.0, 1.0, 0.0])  # at a pole
        north = np.cross(u, east)
        velocity = rotation_rate * np.array([-r[1], r[0], 0.0])
        frames.append(SiteFrame(r, velocity, np.stack([east, north, u])))
    return frames


def wrap_angle(x: np.ndarray) -> np.ndarray:
    """Angles wrapped to ``[-pi, pi)`` (for residuals of azimuth or right ascension).

    Args:
        x: angles (rad), any shape.

    Returns:
        The equal angles in ``[-pi, pi)`` (rad), of the shape of ``x``.

    Example:
        >>> import numpy as np
        >>> wrap_angle(np.array([1.5 * np.pi, np.pi, 0.5])).round(6).tolist()
        [-1.570796, -3.141593, 0.5]
    """
    return (x + np.pi) % TWO_PI - np.pi


@dataclass(frozen=True)
class MeasurementModel:
    """A site's measurement model: what it measures of a target and how noisily. One subclass
    per scenario model (:data:`MEASUREMENT_MODELS`): :class:`FullState`, :class:`RangeAzEl`,
    :class:`RaDec`; :func:`measurement_model` builds one by name.

    Attributes:
        noise_std: one noise standard deviation per measured component (km, rad, km/s).
        name: the scenario's name of the model (a class constant).
        linear: whether ``h`` is linear (``h(x) = x``), so that the bank's closed-form update
            (:meth:`~ssa_marl.estimation.ukf.UKFBank.update`) is exact (a class constant).
        angles: the components wrapped at 2 pi: azimuth, right ascension (a class constant).

    Example:
        >>> import numpy as np
        >>> (site,) = site_frames(np.array([[6378.1363, 0, 0]]), 7.27e-5, np.array([[1.0, 0, 0]]))
        >>> radar = measurement_model("range_az_el", (0.1, 1e-3, 1e-3))
        >>> type(radar).__name__, radar.dim, radar.linear, radar.angles
        ('RangeAzEl', 3, False, (1,))
        >>> radar.h(np.array([[6378.1363, 1000.0, 0, 0, 0, 0]]), site).round(6).tolist()
        [[1000.0, 1.570796, 0.0]]
    """

    noise_std: tuple[float, ...]

    name: ClassVar[str] = ""
    linear: ClassVar[bool] = False
    angles: ClassVar[tuple[int, ...]] = ()

    @property
    def dim(self) -> int:
        """The number ``p`` of measured components (one per noise standard deviation)."""
        return len(self.noise_std)

    @property
    def R(self) -> np.ndarray:
        """The measurement noise covariance ``[p, p]``: the diagonal of the squared
        ``noise_std``."""
        return np.diag(np.square(self.noise_std))

    def h(self, states: np.ndarray, site: SiteFrame) -> np.ndarray:
        """Noise-free measurements ``[..., p]`` of ECI states ``[..., 6]`` (km, km/s; e.g.
        ``[k, 2n + 1, 6]`` sigma points) made from ``site``."""
        raise NotImplementedError

    def residual(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Measurement residuals ``a - b`` (``[..., p]``, broadcast) with the angle components
        (:attr:`angles`) wrapped to ``[-pi, pi)``, so that 0.1 minus ``2 pi - 0.1`` is 0.2."""
        d = np.asarray(a, dtype=float) - b
        for i in self.angles:
            d[..., i] = wrap_angle(d[..., i])
        return d

    def measure(self, truth: np.ndarray, site: SiteFrame, rng: np.random.Generator) -> np.ndarray:
        """Noisy measurements of true states: ``h`` plus Gaussian noise of ``noise_std``.

        Args:
            truth: ``[k, 6]`` true ECI states (km, km/s).
            site: the measuring site.
            rng: the generator of the noise (``k * p`` standard normal draws).

        Returns:
            ``[k, p]`` measurements, angle components wrapped to ``[0, 2 pi)``.
        """
        z = self.h(truth, site) + rng.standard_normal((truth.shape[0], self.dim)) * np.asarray(
            self.noise_std
        )
        for i in self.angles:
            z[..., i] %= TWO_PI
        return z

    def reinitialise(
        self, z: np.ndarray, prior_x: np.ndarray, prior_P: np.ndarray, site: SiteFrame
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """A track re-initialised from its measurement, after a failed update.

        Args:
            z: ``[k, p]`` measurements.
            prior_x: ``[k, 6]`` the prior estimates (km, km/s).
            prior_P: ``[k, 6, 6]`` their covariances.
            site: the measuring site.

        Returns:
            ``(x [k, 6], P [k, 6, 6])``, or ``None`` where the model gives no state.
        """
        raise NotImplementedError


@dataclass(frozen=True)
class FullState(MeasurementModel):
    """The dissertation's model: the whole state, ``z = x + N(0, R)`` (linear). Re-initialised
    from a measurement: ``x = z``, ``P = R``."""

    name: ClassVar[str] = "full_state"
    linear: ClassVar[bool] = True

    def h(self, states: np.ndarray, site: SiteFrame) -> np.ndarray:
        """The states themselves, ``[..., 6]``."""
        return np.asarray(states, dtype=float)

    def reinitialise(self, z, prior_x, prior_P, site):
        """``x = z``, ``P = R``."""
        return z.copy(), np.broadcast_to(self.R, prior_P.shape).copy()


@dataclass(frozen=True)
class RangeAzEl(MeasurementModel):
    """A radar: topocentric range (km), azimuth (rad, from north through east, in
    ``[0, 2 pi)``) and elevation (rad), and with ``range_rate`` the range rate (km/s, relative to
    the turning site). Re-initialised from a measurement: the position from range and angles,
    with an isotropic positional variance ``max(sigma_r^2, (range sigma_angle)^2)`` and no
    position-velocity correlation; the velocity and its covariance kept from the prior.

    Attributes:
        range_rate: also measure the range rate (radar Doppler).
    """

    range_rate: bool = False

    name: ClassVar[str] = "range_az_el"
    angles: ClassVar[tuple[int, ...]] = (1,)

    def h(self, states: np.ndarray, site: SiteFrame) -> np.ndarray:
        """Range, azimuth, elevation (and range rate) ``[..., 3 or 4]``."""
        rho = states[..., :3] - site.position
        rng = np.linalg.norm(rho, axis=-1)
        local = rho @ site.enu.T  # east, north, up
        az = np.arctan2(local[..., 0], local[..., 1]) % TWO_PI
        el = np.arcsin(np.clip(local[..., 2] / rng, -1.0, 1.0))
        parts = [rng, az, el]
        if self.range_rate:
            parts.append(np.einsum("...i,...i->...", rho, states[..., 3:] - site.velocity) / rng)
        return np.stack(parts, axis=-1)

    def reinitialise(self, z, prior_x, prior_P, site):
        """The position from range and angles (class docstring); velocity kept."""
        rng, az, el = z[:, 0], z[:, 1], z[:, 2]
        local = np.stack([np.cos(el) * np.sin(az), np.cos(el) * np.cos(az), np.sin(el)], axis=-1)
        x = prior_x.copy()
        x[:, :3] = site.position + rng[:, None] * (local @ site.enu)
        sigma_r, sigma_a, sigma_e = self.noise_std[:3]
        var = np.maximum(sigma_r**2, (rng * max(sigma_a, sigma_e)) ** 2)  # isotropic bound
        P = prior_P.copy()
        P[:, :3, :] = 0.0
        P[:, :, :3] = 0.0
        P[:, :3, :3] = var[:, None, None] * np.eye(3)
        return x, P


@dataclass(frozen=True)
class RaDec(MeasurementModel):
    """An optical sensor: topocentric right ascension (rad, in ``[0, 2 pi)``) and declination
    (rad), the direction of the line of sight in the inertial frame. Angles alone give no
    state: a failed update keeps the prior."""

    name: ClassVar[str] = "ra_dec"
    angles: ClassVar[tuple[int, ...]] = (0,)

    def h(self, states: np.ndarray, site: SiteFrame) -> np.ndarray:
        """Right ascension and declination ``[..., 2]``."""
        rho = states[..., :3] - site.position
        rng = np.linalg.norm(rho, axis=-1)
        ra = np.arctan2(rho[..., 1], rho[..., 0]) % TWO_PI
        dec = np.arcsin(np.clip(rho[..., 2] / rng, -1.0, 1.0))
        return np.stack([ra, dec], axis=-1)

    def reinitialise(self, z, prior_x, prior_P, site):
        """``None``: no state from angles alone."""
        return None


MEASUREMENT_MODELS: dict[str, type[MeasurementModel]] = {
    m.name: m for m in (FullState, RangeAzEl, RaDec)
}
"""The scenario's measurement model names and their classes: a new model is one subclass here
and its pydantic model in :mod:`ssa_marl.scenario.kinds`."""
MODELS = tuple(MEASUREMENT_MODELS)


def measurement_model(
    name: str, noise_std: tuple[float, ...], range_rate: bool = False
) -> MeasurementModel:
    """The measurement model ``name`` with the given noise.

    Args:
        name: ``"full_state"``, ``"range_az_el"`` or ``"ra_dec"`` (:data:`MEASUREMENT_MODELS`).
        noise_std: one standard deviation per measured component (km, rad, km/s).
        range_rate: ``range_az_el`` only: also measure the range rate.

    Returns:
        A :class:`MeasurementModel` of that name.

    Raises:
        ValueError: an unknown name, or ``range_rate`` for another model.

    Example:
        >>> measurement_model("ra_dec", (1e-5, 1e-5))
        RaDec(noise_std=(1e-05, 1e-05))
    """
    if name not in MEASUREMENT_MODELS:
        raise ValueError(f"unknown measurement model {name!r}; allowed: {', '.join(MODELS)}")
    noise = tuple(float(v) for v in noise_std)
    if name == RangeAzEl.name:
        return RangeAzEl(noise, range_rate)
    if range_rate:
        raise ValueError(f"range_rate applies to {RangeAzEl.name} only, not {name}")
    return MEASUREMENT_MODELS[name](noise)


def full_state(measurement_noise_diag) -> MeasurementModel:
    """The dissertation's full-state model ``z = x + N(0, R)`` with the filter's ``R``
    diagonal.

    Args:
        measurement_noise_diag: the 6 variances of ``R`` (km^2, km^2/s^2), e.g. the
            scenario's ``filter.measurement_noise_diag``; may be 0.

    Returns:
        A :class:`FullState` model whose ``noise_std`` are their square roots.

    Example:
        >>> model = full_state([1.0, 4.0, 9.0, 0.01, 0.01, 0.01])
        >>> model.noise_std, model.dim, model.linear
        ((1.0, 2.0, 3.0, 0.1, 0.1, 0.1), 6, True)
    """
    return FullState(tuple(float(np.sqrt(v)) for v in measurement_noise_diag))
