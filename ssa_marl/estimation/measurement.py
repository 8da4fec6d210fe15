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

import numpy as np

TWO_PI = 2.0 * np.pi
MODELS = ("full_state", "range_az_el", "ra_dec")


@dataclass(frozen=True)
class SiteFrame:
    """One site at one time, ECI: ``position [3]`` km, ``velocity [3]`` km/s, ``enu [3, 3]``
    (rows: east, north, up unit vectors)."""

    position: np.ndarray
    velocity: np.ndarray
    enu: np.ndarray


def site_frames(positions: np.ndarray, rotation_rate: float, up: np.ndarray) -> list[SiteFrame]:
    """Frames of sites at ECI ``positions [M, 3]`` on an Earth turning at ``rotation_rate``
    (rad/s) about z, with local vertical ``up [M, 3]`` (unit)."""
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
    """Angles to [-pi, pi)."""
    return (x + np.pi) % TWO_PI - np.pi


@dataclass(frozen=True)
class MeasurementModel:
    """A site's measurement model: ``name`` of :data:`MODELS`, noise standard deviations
    (one per component), ``range_rate`` for radar."""

    name: str
    noise_std: tuple[float, ...]
    range_rate: bool = False

    @property
    def linear(self) -> bool:
        return self.name == "full_state"

    @property
    def dim(self) -> int:
        return len(self.noise_std)

    @property
    def angles(self) -> tuple[int, ...]:
        """Components wrapped at 2 pi (azimuth, right ascension)."""
        return {"full_state": (), "range_az_el": (1,), "ra_dec": (0,)}[self.name]

    @property
    def R(self) -> np.ndarray:
        return np.diag(np.square(self.noise_std))

    def h(self, states: np.ndarray, site: SiteFrame) -> np.ndarray:
        """Noise-free measurements ``[..., p]`` of ECI states ``[..., 6]`` from ``site``."""
        if self.name == "full_state":
            return np.asarray(states, dtype=float)
        rho = states[..., :3] - site.position
        rng = np.linalg.norm(rho, axis=-1)
        if self.name == "ra_dec":
            ra = np.arctan2(rho[..., 1], rho[..., 0]) % TWO_PI
            dec = np.arcsin(np.clip(rho[..., 2] / rng, -1.0, 1.0))
            return np.stack([ra, dec], axis=-1)
        local = rho @ site.enu.T  # east, north, up
        az = np.arctan2(local[..., 0], local[..., 1]) % TWO_PI
        el = np.arcsin(np.clip(local[..., 2] / rng, -1.0, 1.0))
        parts = [rng, az, el]
        if self.range_rate:
            parts.append(np.einsum("...i,...i->...", rho, states[..., 3:] - site.velocity) / rng)
        return np.stack(parts, axis=-1)

    def residual(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """``a - b`` with the angle components wrapped to [-pi, pi)."""
        d = np.asarray(a, dtype=float) - b
        for i in self.angles:
            d[..., i] = wrap_angle(d[..., i])
        return d

    def measure(self, truth: np.ndarray, site: SiteFrame, rng: np.random.Generator) -> np.ndarray:
        """Noisy measurements ``[k, p]`` of true states ``[k, 6]`` (angles wrapped)."""
        z = self.h(truth, site) + rng.standard_normal((truth.shape[0], self.dim)) * np.asarray(
            self.noise_std
        )
        for i in self.angles:
            z[..., i] %= TWO_PI
        return z

    def reinitialise(
        self, z: np.ndarray, prior_x: np.ndarray, prior_P: np.ndarray, site: SiteFrame
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """State and covariance ``([k, 6], [k, 6, 6])`` rebuilt from measurements ``z [k, p]``,
        or ``None`` where the model cannot give a state (angles only)."""
        if self.name == "full_state":
            return z.copy(), np.broadcast_to(self.R, prior_P.shape).copy()
        if self.name == "ra_dec":
            return None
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


def full_state(measurement_noise_diag) -> MeasurementModel:
    """The dissertation's model with the filter's ``R`` diagonal."""
    return MeasurementModel("full_state", tuple(float(np.sqrt(v)) for v in measurement_noise_diag))
