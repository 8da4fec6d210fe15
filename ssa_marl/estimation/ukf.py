"""A bank of unscented Kalman filters, one per target, stepped together as numpy batches.

State ``x = [r, v]`` (km, km/s, ECI); covariance ``P`` in the same units. Every operation works
on all targets at once: the sigma points of the whole catalogue are one ``[N, 2n+1, n]`` array
pushed through the vectorised propagator (two-body by default; ``dynamics=``, e.g. J2).

Two square-root conventions (``square_root=``), each a small strategy class
(:class:`~ssa_marl.estimation.roots.CholeskyRoot`,
:class:`~ssa_marl.estimation.roots.DissertationRoot`):

``"cholesky"`` (default, correct)
    Merwe scaled sigma points ``x +- gamma * L[:, k]`` from the *columns* of the lower Cholesky
    factor ``L`` (``L L^T = P``), exactly as filterpy's ``MerweScaledSigmaPoints`` (which uses
    the rows of the upper factor ``L^T``), so the points reconstruct ``P`` exactly. Because the
    measurement is the full state (``h(x) = x``, linear), the sigma-point update equals the
    Kalman update in closed form; it is computed in a Joseph form that stays symmetric
    positive semi-definite even for ``R = 0`` or a hopeless prior (see :meth:`UKFBank.update`).

``"dissertation"`` (compatibility)
    Reproduces the dissertation's filter: offsets from the *columns of the upper* factor
    ``U = L^T`` (the rows of ``L``), whose outer products sum to ``U U^T != P`` when ``P`` is not
    diagonal; the update redraws those sigma points around the predicted mean and covariance
    (as filterpy 2.0 does) and uses filterpy's ``P - K S K^T``; a target that is not measured
    keeps the propagated central sigma point as its estimate instead of the weighted mean.

Safeguards (each counted per target, never silent):

* ``sqrt_fallbacks``: Cholesky failed, so the square root came from a symmetric eigen-
  decomposition (exact for a singular PSD matrix, e.g. ``P = 0`` after an ``R = 0`` update).
* ``psd_repairs``: ``P`` had a negative eigenvalue (beyond round-off) that was clipped to zero.
* ``degenerate_propagations``: a sigma point could not be propagated by the Kepler solver and
  moved on a straight line (see :mod:`ssa_marl.physics.kepler`).
* ``reinitialisations``: an update produced a non-finite or uncertainty-increasing posterior, so
  the track was re-initialised from the measurement where its model allows it (full state:
  ``x = z``, ``P = R``; range, azimuth and elevation: the position,
  :meth:`~ssa_marl.estimation.measurement.MeasurementModel.reinitialise`);
* ``rejected_updates``: such a failed update of a model that gives no state (angles only): the
  prior is kept.

Non-linear measurement models (:mod:`ssa_marl.estimation.measurement`) are fused by
:meth:`UKFBank.update_nonlinear`: the prior's sigma points pushed through ``h(x, site)``, angle
residuals wrapped, the standard unscented update ``K = Pxz Pzz^-1``, ``P+ = P - K Pzz K^T``.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np

from ssa_marl._compat import moved_names
from ssa_marl.estimation.kernels import FilterKernels, filter_kernels
from ssa_marl.estimation.linalg import PSD_RTOL, solve_symmetric, symmetrise
from ssa_marl.estimation.roots import SQUARE_ROOT_MODES, SQUARE_ROOTS, SigmaWeights
from ssa_marl.physics.kepler import propagate_counted

if not TYPE_CHECKING:  # the names of 0.5 that live elsewhere now (deprecated; not typed)
    __getattr__ = moved_names(__name__)

SquareRoot = str  # "cholesky" | "dissertation"
Dynamics = Callable[[np.ndarray, float], tuple[np.ndarray, np.ndarray]]
"""``f(states [..., 6], dt_s) -> (states [..., 6], degenerate [...])``: a propagator of
:mod:`ssa_marl.physics.propagators`."""

_STATE_ARRAYS = (
    "x",
    "P",
    "_sqrt",
    "x_mean",
    "sqrt_fallbacks",
    "psd_repairs",
    "degenerate_propagations",
    "reinitialisations",
    "rejected_updates",
)


class UKFBank:
    """Unscented Kalman filters of ``N`` targets, stepped together as numpy batches.

    :meth:`predict` pushes every target's sigma points through ``dynamics``. Measurements are
    fused by :meth:`update` (full-state measurements ``h(x) = x``, the dissertation's, by the
    exact closed-form update) or by :meth:`update_nonlinear` (a non-linear model of
    :mod:`ssa_marl.estimation.measurement`: radar range, azimuth and elevation, optionally
    range rate, or optical right ascension and declination, by the unscented update).

    Args:
        x0: ``[N, 6]`` initial estimates (km, km/s, ECI).
        P0: ``[N, 6, 6]`` initial covariances (km^2, km^2/s, km^2/s^2).
        Q: ``[6, 6]`` or ``[N, 6, 6]`` process noise added at every :meth:`predict`.
        alpha: Merwe sigma-point spread (:class:`SigmaWeights`).
        beta: Merwe prior-distribution parameter (2 for a Gaussian).
        kappa: Merwe secondary scaling.
        square_root: ``"cholesky"`` (correct, default;
            :class:`~ssa_marl.estimation.roots.CholeskyRoot`) or
            ``"dissertation"`` (the dissertation's filter;
            :class:`~ssa_marl.estimation.roots.DissertationRoot`).
        dynamics: ``f(states [..., 6], dt_s) -> (states, degenerate [...])``; two-body by
            default (:func:`~ssa_marl.physics.kepler.propagate_counted`).
        kernels: the implementation of the hot loops (default: the current choice).

    Attributes:
        x: ``[N, 6]`` the current estimates.
        P: ``[N, 6, 6]`` their covariances.
        x_mean: ``[N, 6]`` the prior mean of the next update (the weighted sigma mean; equal
            to ``x`` except in dissertation mode, where ``x`` of an unmeasured target is the
            propagated central sigma point).
        sqrt_fallbacks: ``[N]`` times Cholesky failed and the square root came from an
            eigendecomposition.
        psd_repairs: ``[N]`` times a negative eigenvalue (beyond round-off) was clipped.
        degenerate_propagations: ``[N]`` predictions in which a sigma point could not be
            propagated and moved on a straight line.
        reinitialisations: ``[N]`` failed updates after which the track was re-initialised
            from the measurement (full state; range, azimuth and elevation).
        rejected_updates: ``[N]`` failed updates of a model that gives no state (angles
            only), after which the prior was kept.

    The counters are ``int64`` arrays, counting per target and never reset by the bank.

    Raises:
        ValueError: ``x0`` not ``[N, n]``, ``P0`` not ``[N, n, n]``, ``Q`` of another shape,
            an unknown ``square_root`` or ``alpha^2 (n + kappa) <= 0``.

    Example:
        >>> import numpy as np
        >>> from ssa_marl.estimation.measurement import measurement_model, site_frames
        >>> x0 = np.array([[7000.0, 0, 0, 0, 7.546053, 0], [0, 7000.0, 0, -7.546053, 0, 0]])
        >>> bank = UKFBank(x0, np.broadcast_to(np.eye(6), (2, 6, 6)), np.zeros((6, 6)),
        ...                alpha=1e-3, beta=2.0, kappa=-3.0)
        >>> bank.predict(100.0)
        >>> bank.count, bank.x.shape, bank.P.shape
        (2, (2, 6), (2, 6, 6))
        >>> bank.update(np.array([0]), bank.x[:1].copy(), 0.01 * np.eye(6))  # a full state
        >>> (site,) = site_frames(np.array([[6378.1363, 0, 0]]), 7.27e-5, np.array([[1.0, 0, 0]]))
        >>> radar = measurement_model("range_az_el", (0.1, 1e-3, 1e-3))
        >>> bank.update_nonlinear(np.array([1]), radar.h(bank.x[1:], site), radar, site)
        >>> [round(float(np.trace(P[:3, :3])), 1) for P in bank.P]  # km^2, was 30003.4
        [0.0, 149.0]
        >>> bank.reinitialisations.tolist(), bank.rejected_updates.tolist()
        ([0, 0], [0, 0])
    """

    def __init__(
        self,
        x0: np.ndarray,
        P0: np.ndarray,
        Q: np.ndarray,
        *,
        alpha: float,
        beta: float,
        kappa: float,
        square_root: SquareRoot = "cholesky",
        dynamics: Dynamics = propagate_counted,
        kernels: FilterKernels | None = None,
    ) -> None:
        x0 = np.array(x0, dtype=float)
        P0 = np.array(P0, dtype=float)
        if x0.ndim != 2:
            raise ValueError(f"x0 must be [N, n], got shape {x0.shape}")
        count, n = x0.shape
        if P0.shape != (count, n, n):
            raise ValueError(f"P0 must be [N, n, n] = {(count, n, n)}, got {P0.shape}")
        Q = np.array(Q, dtype=float)
        if Q.shape not in ((n, n), (count, n, n)):
            raise ValueError(f"Q must be [n, n] or [N, n, n], got {Q.shape}")
        if square_root not in SQUARE_ROOTS:
            raise ValueError(f"square_root must be one of {SQUARE_ROOTS}, got {square_root!r}")
        self.weights = SigmaWeights(n, alpha, beta, kappa)
        self.square_root = square_root
        self.mode = SQUARE_ROOT_MODES[square_root]
        self.dynamics = dynamics
        self.kernels = kernels or filter_kernels()
        self.Q = Q
        self.x = x0
        self.sqrt_fallbacks = np.zeros(count, dtype=np.int64)
        self.psd_repairs = np.zeros(count, dtype=np.int64)
        self.degenerate_propagations = np.zeros(count, dtype=np.int64)
        self.reinitialisations = np.zeros(count, dtype=np.int64)
        self.rejected_updates = np.zeros(count, dtype=np.int64)
        self.P, self._sqrt = self._factor(symmetrise(P0), np.arange(count))
        # Prior mean of the next update: the weighted sigma-point mean. Equal to ``x`` except in
        # dissertation mode, where ``x`` of an unmeasured target is the central sigma point.
        self.x_mean = self.x.copy()

    # -- internals ---------------------------------------------------------------------------

    @property
    def count(self) -> int:
        """The number ``N`` of targets in the bank."""
        return self.x.shape[0]

    def _factor(self, P: np.ndarray, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Square roots of ``P`` (targets ``rows``), counting safeguards; returns ``(P, S)``."""
        S, P_used, fallback, repaired = self.kernels.square_roots(P, self.mode.positive_definite)
        if fallback.any():
            np.add.at(self.sqrt_fallbacks, rows[fallback], 1)
            np.add.at(self.psd_repairs, rows[repaired], 1)
        return P_used, S

    def _sigma_points(self, x: np.ndarray, S: np.ndarray) -> np.ndarray:
        """Sigma points ``[K, 2n+1, n]`` about ``x [K, n]`` from square roots ``S [K, n, n]``."""
        return self.kernels.sigma_points(x, S, self.weights.gamma, self.mode.columns)

    def sigma_points(self) -> np.ndarray:
        """Current sigma points ``[N, 2n+1, n]`` (central point first, then +offsets, -offsets)."""
        return self._sigma_points(self.x, self._sqrt)

    def copy(self) -> UKFBank:
        """An independent copy (state arrays copied, configuration shared)."""
        new = copy.copy(self)
        for name in _STATE_ARRAYS:
            setattr(new, name, getattr(self, name).copy())
        return new

    def take(self, indices: np.ndarray) -> UKFBank:
        """A bank of the targets ``indices`` (state arrays copied, configuration shared)."""
        new = copy.copy(self)
        for name in _STATE_ARRAYS:
            setattr(new, name, getattr(self, name)[indices])
        if self.Q.ndim == 3:
            new.Q = self.Q[indices]
        return new

    @staticmethod
    def stack(banks: Sequence[UKFBank]) -> UKFBank:
        """One bank of every target of ``banks`` in order (they share their configuration:
        the first bank's)."""
        new = copy.copy(banks[0])
        for name in _STATE_ARRAYS:
            setattr(new, name, np.concatenate([getattr(b, name) for b in banks]))
        if banks[0].Q.ndim == 3:
            new.Q = np.concatenate([b.Q for b in banks])
        return new

    # -- filter steps ------------------------------------------------------------------------

    def predict(self, dt_s: float) -> None:
        """Propagate every target's sigma points by ``dt_s`` seconds through ``dynamics`` and
        re-form mean and covariance (plus ``Q``), counting degenerate propagations."""
        count, n = self.x.shape
        w = self.weights
        sigmas = self.sigma_points()
        moved, degenerate = self.dynamics(sigmas.reshape(-1, n), dt_s)
        moved = moved.reshape(count, 2 * n + 1, n)
        self.degenerate_propagations += degenerate.reshape(count, -1).any(axis=1)
        # Unscented transform about the propagated central point (mathematically the usual
        # weighted mean and covariance; far less round-off when W0 ~ -1e6).
        centre = moved[:, 0, :]
        self.x_mean, P = self.kernels.unscented_moments(moved, w.wm, w.wc, self.Q)
        self.x = self.mode.estimate(centre, self.x_mean)
        self.P, self._sqrt = self._factor(P, np.arange(count))

    def update(self, indices: np.ndarray, z: np.ndarray, R: np.ndarray) -> None:
        """Fuse full-state measurements ``z [k, n]`` of targets ``indices [k]`` (distinct).

        ``R`` is ``[n, n]`` or ``[k, n, n]`` (may be singular, e.g. zero). Default mode, with
        ``S = P + R``, ``K = P S^-1`` and ``I - K = R S^-1`` (exact because ``h`` is linear):
        ``x+ = x + K (z - x)``, ``P+ = (R S^-1) P (R S^-1)^T + K R K^T`` (Joseph form written
        without the cancellation in ``I - K``, so a prior of 1e13 km^2 against a 0.1 km^2
        measurement still gives an accurate, PSD posterior). Dissertation mode: the sigma
        covariance ``P~ = U U^T`` replaces ``P`` in ``S``, ``K`` and the cross covariance and
        ``P+ = P - K S K^T`` (filterpy's formula).

        A non-finite posterior (or, default mode, one whose trace grew) re-initialises the
        track: ``x = z``, ``P = R``, counted in ``reinitialisations``.

        Args:
            indices: ``[k]`` distinct target indices.
            z: ``[k, n]`` measured states (km, km/s).
            R: ``[n, n]`` or ``[k, n, n]`` measurement noise covariances.

        Raises:
            ValueError: repeated indices.
        """
        idx = _distinct(indices)
        if idx.size == 0:
            return
        n = self.x.shape[1]
        z = np.asarray(z, dtype=float).reshape(idx.size, n)
        R = np.asarray(R, dtype=float)
        R = np.repeat(R[None], idx.size, axis=0) if R.ndim == 2 else R.reshape(idx.size, n, n)
        prior_x, prior_P, root = self.x_mean[idx], self.P[idx], self._sqrt[idx]
        x_post, P_post, bad = self.kernels.linear_update(self.mode, prior_x, prior_P, root, z, R)
        if bad.any():
            x_post[bad] = z[bad]
            P_post[bad] = R[bad]
            self.reinitialisations[idx[bad]] += 1
        self._store(idx, x_post, P_post)

    def _store(self, idx: np.ndarray, x_post: np.ndarray, P_post: np.ndarray) -> None:
        """Posterior estimates of targets ``idx``, factored (counting safeguards)."""
        P_post, S_post = self._factor(P_post, idx)
        self.x[idx] = x_post
        self.x_mean[idx] = x_post
        self.P[idx] = P_post
        self._sqrt[idx] = S_post

    def update_nonlinear(self, indices: np.ndarray, z: np.ndarray, model, site) -> None:
        """Fuse measurements of a non-linear model (radar or optical) made by one site.

        The prior's sigma points are pushed through ``model.h(x, site)``; angle residuals are
        wrapped; the standard unscented update ``K = Pxz Pzz^-1``, ``P+ = P - K Pzz K^T``. A
        non-finite posterior or one with a negative variance has failed: the track is
        re-initialised from the measurement where the model gives a state (counted in
        ``reinitialisations``), else the prior is kept (``rejected_updates``).

        Args:
            indices: ``[k]`` distinct target indices.
            z: ``[k, p]`` measurements (km, rad, km/s as the model measures).
            model: the site's :class:`~ssa_marl.estimation.measurement.MeasurementModel`.
            site: the :class:`~ssa_marl.estimation.measurement.SiteFrame` at the time of the
                measurement.

        Raises:
            ValueError: repeated indices.
        """
        idx = _distinct(indices)
        if idx.size == 0:
            return
        w = self.weights
        z = np.asarray(z, dtype=float).reshape(idx.size, model.dim)
        prior_x, prior_P = self.x_mean[idx], self.P[idx]
        sigmas = self._sigma_points(prior_x, self._sqrt[idx])
        Z = model.h(sigmas, site)  # [k, 2n+1, p]
        z_mean = Z[:, 0] + np.einsum("s,ksj->kj", w.wm, model.residual(Z, Z[:, :1]))
        dz = model.residual(Z, z_mean[:, None, :])
        dx = sigmas - prior_x[:, None, :]
        innov_cov = symmetrise((np.swapaxes(dz, 1, 2) * w.wc) @ dz + model.R)
        cross = (np.swapaxes(dx, 1, 2) * w.wc) @ dz  # Pxz [k, n, p]
        (gain_t,) = solve_symmetric(innov_cov, np.swapaxes(cross, 1, 2))
        gain = np.swapaxes(gain_t, -1, -2)  # K = Pxz Pzz^-1
        x_post = prior_x + np.einsum("kij,kj->ki", gain, model.residual(z, z_mean))
        P_post = symmetrise(prior_P - gain @ innov_cov @ np.swapaxes(gain, -1, -2))
        bad = ~(np.isfinite(x_post).all(axis=1) & np.isfinite(P_post).all(axis=(1, 2)))
        ok = np.flatnonzero(~bad)
        eig_min = np.linalg.eigvalsh(P_post[ok]).min(axis=1)
        scale = np.abs(np.linalg.eigvalsh(prior_P[ok])).max(axis=1)
        bad[ok] = eig_min < -PSD_RTOL * scale  # a negative variance: the update failed
        if bad.any():
            rebuilt = model.reinitialise(z[bad], prior_x[bad], prior_P[bad], site)
            if rebuilt is None:
                x_post[bad], P_post[bad] = prior_x[bad], prior_P[bad]
                self.rejected_updates[idx[bad]] += 1
            else:
                x_post[bad], P_post[bad] = rebuilt
                self.reinitialisations[idx[bad]] += 1
        self._store(idx, x_post, P_post)


def _distinct(indices) -> np.ndarray:
    idx = np.asarray(indices, dtype=np.intp).reshape(-1)
    if len(set(idx.tolist())) != idx.size:
        raise ValueError("update indices must be distinct")
    return idx


def information_gain_nats(
    prior: np.ndarray, posterior: np.ndarray, kernels: FilterKernels | None = None
) -> np.ndarray:
    """Eq. 5.23 per matrix, the information gain of an update: ``0.5 ln(|P-| / |P+|)``
    (nats), half the log ratio of the covariance determinants before and after it, the
    information a measurement added.

    Args:
        prior: ``[K, n, n]`` covariances before the update.
        posterior: ``[K, n, n]`` after it.
        kernels: the implementation (default: the current choice).

    Returns:
        ``[K]`` gains; ``inf`` for a singular posterior (a perfect measurement).

    Example:
        >>> import numpy as np
        >>> prior = np.eye(6)[None] * 4.0
        >>> round(float(information_gain_nats(prior, prior / 4.0)[0]), 6)  # 0.5 ln 4^6
        4.158883
    """
    return (kernels or filter_kernels()).information_gain(prior, posterior)
