"""Linear covariance analysis along a reference trajectory: how a covariance will grow, and what
a measurement at a future step leaves at a later one, without running the filter.

Along the estimates' orbits the filter's prediction is, to first order, ``P <- F P F^T + Q``
with ``F`` the one-step state transition matrix (STM) of its dynamics. With the STMs of every
step ahead (:func:`transition_matrices`, by central differences of the dynamics, so any
propagator works), a planner can predict every target's covariance at every future step
(:func:`predict_covariances`), the covariance a full-state fix would leave
(:func:`full_state_posterior`; a radar's or a telescope's, linearised by its measurement
Jacobians: :func:`measurement_jacobians`, :func:`measurement_posterior`) and the trace that
reaches the horizon from it (:func:`horizon_maps`, :func:`trace_at_horizon`): batched over
targets and steps, thousands of times cheaper than simulating each option with the unscented
filter. For the covariances of the bundled scenarios the two agree to about 1 % (tested against
:class:`~ssa_marl.estimation.ukf.UKFBank`).
"""

from __future__ import annotations

import numpy as np

from ssa_marl.physics.propagators import Propagator

STEP_SIZES = np.array([1e-2, 1e-2, 1e-2, 1e-5, 1e-5, 1e-5])
"""The central-difference perturbations of :func:`transition_matrices`: 10 m and 1 cm/s."""


def transition_matrices(
    dynamics: Propagator, states: np.ndarray, dt_s: float, steps: int
) -> np.ndarray:
    """The one-step STMs ``F_k = d x_{k+1} / d x_k`` along the states moved ahead.

    Args:
        dynamics: ``(states [..., 6], dt_s) -> (states, degenerate)``, the filter's.
        states: ``[N, 6]`` ECI states (km, km/s) at the first step.
        dt_s: the time step (s).
        steps: ``K``, the steps ahead.

    Returns:
        ``[K, N, 6, 6]``: ``F_k`` maps a deviation at step ``k`` (from the first) to step
        ``k + 1``.

    Example:
        >>> import numpy as np
        >>> from ssa_marl.physics.propagators import TwoBody
        >>> x = np.array([[7000.0, 0, 0, 0, 7.546053, 0]])
        >>> F = transition_matrices(TwoBody(), x, 10.0, 2)
        >>> F.shape, round(float(F[0, 0, 0, 3]), 3)  # d x / d vx ~ dt
        ((2, 1, 6, 6), 10.0)
    """
    count = states.shape[0]
    offsets = np.diag(STEP_SIZES)
    out = np.empty((steps, count, 6, 6))
    x = np.asarray(states, dtype=float)
    for k in range(steps):
        both = np.concatenate([x[:, None] + offsets, x[:, None] - offsets], axis=1)  # [N, 12, 6]
        moved = dynamics(both.reshape(-1, 6), dt_s)[0].reshape(count, 12, 6)
        columns = (moved[:, :6] - moved[:, 6:]) / (2.0 * STEP_SIZES)[None, :, None]
        out[k] = np.swapaxes(columns, 1, 2)  # row i: d x_i(k+1); column j: d x_j(k)
        x = dynamics(x, dt_s)[0]
    return out


def predict_covariances(F: np.ndarray, P: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """The covariances ``P_k`` at every step of ``F`` without a measurement.

    Args:
        F: ``[K, N, 6, 6]`` one-step STMs (:func:`transition_matrices`).
        P: ``[N, 6, 6]`` the covariances at the first step.
        Q: ``[6, 6]`` the process noise added at each step.

    Returns:
        ``[K + 1, N, 6, 6]``: ``P_0 = P``, ``P_{k+1} = F_k P_k F_k^T + Q``.

    Example:
        >>> import numpy as np
        >>> F = np.broadcast_to(np.eye(6), (2, 1, 6, 6))
        >>> predict_covariances(F, np.eye(6)[None], np.eye(6))[:, 0, 0, 0].tolist()
        [1.0, 2.0, 3.0]
    """
    out = np.empty((F.shape[0] + 1, *P.shape))
    out[0] = P
    for k in range(F.shape[0]):
        out[k + 1] = F[k] @ out[k] @ np.swapaxes(F[k], -1, -2) + Q
    return out


def full_state_posterior(P: np.ndarray, R: np.ndarray) -> np.ndarray:
    """The covariance after a full-state measurement ``z = x + N(0, R)``:
    ``P - P (P + R)^-1 P`` (what :meth:`~ssa_marl.estimation.ukf.UKFBank.update` leaves).

    Args:
        P: ``[..., 6, 6]`` prior covariances.
        R: ``[6, 6]`` the measurement noise.

    Returns:
        ``[..., 6, 6]`` posterior covariances.

    Example:
        >>> import numpy as np
        >>> round(float(full_state_posterior(4.0 * np.eye(6), np.eye(6))[0, 0]), 12)
        0.8
    """
    return P - P @ np.linalg.solve(P + R, P)


def measurement_posterior(P: np.ndarray, H: np.ndarray, R: np.ndarray) -> np.ndarray:
    """The covariance after a measurement linearised as ``z = H x + N(0, R)``:
    ``P - P H^T (H P H^T + R)^-1 H P`` (a radar's or telescope's fix, to first order).

    Args:
        P: ``[..., 6, 6]`` prior covariances.
        H: ``[..., p, 6]`` the measurement Jacobians (:func:`measurement_jacobians`); a row of
            zeros with a noise variance of 1 measures nothing (padding).
        R: ``[..., p, p]`` the measurement noise.

    Returns:
        ``[..., 6, 6]`` posterior covariances; with ``H = I`` the full-state posterior
        (:func:`full_state_posterior`).

    Example:
        >>> import numpy as np
        >>> H = np.eye(6)[:1]  # x alone, with a variance of 1
        >>> post = measurement_posterior(4.0 * np.eye(6), H, np.eye(1))
        >>> round(float(post[0, 0]), 12), float(post[1, 1])  # the rest is not measured
        (0.8, 4.0)
    """
    PHt = P @ np.swapaxes(H, -1, -2)  # [..., 6, p]
    S = H @ PHt + R
    return P - PHt @ np.linalg.solve(S, np.swapaxes(PHt, -1, -2))


def measurement_jacobians(model, states: np.ndarray, site) -> np.ndarray:
    """The Jacobians ``d h / d x`` of a measurement model at states, by central differences
    (the steps of :data:`STEP_SIZES`; angle residuals wrapped, so azimuth near north works).

    Args:
        model: a :class:`~ssa_marl.estimation.measurement.MeasurementModel` (its ``h`` and
            ``residual``).
        states: ``[N, 6]`` ECI states (km, km/s).
        site: the measuring :class:`~ssa_marl.estimation.measurement.SiteFrame`.

    Returns:
        ``[N, p, 6]``: row ``i``, column ``j`` is ``d h_i / d x_j``.

    Example:
        >>> import numpy as np
        >>> from ssa_marl.estimation.measurement import measurement_model, site_frames
        >>> (site,) = site_frames(np.array([[6378.1363, 0, 0]]), 7.27e-5, np.array([[1.0, 0, 0]]))
        >>> radar = measurement_model("range_az_el", (0.1, 1e-3, 1e-3))
        >>> H = measurement_jacobians(radar, np.array([[7378.1363, 0, 0, 0, 7.0, 0]]), site)
        >>> H[0, 0].round(6).tolist()  # the range grows with x, straight overhead
        [1.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    """
    x = np.asarray(states, dtype=float)
    offsets = np.diag(STEP_SIZES)
    both = np.concatenate([x[:, None] + offsets, x[:, None] - offsets], axis=1)  # [N, 12, 6]
    z = model.h(both, site)  # [N, 12, p]
    columns = model.residual(z[:, :6], z[:, 6:]) / (2.0 * STEP_SIZES)[None, :, None]
    return np.swapaxes(columns, 1, 2)


def horizon_maps(F: np.ndarray, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """What reaches the last step of ``F`` from each step: the position rows of the STM to it
    and the positional trace of the process noise added on the way.

    Args:
        F: ``[K, N, 6, 6]`` one-step STMs.
        Q: ``[6, 6]`` the process noise added at each step.

    Returns:
        ``(A [K + 1, N, 3, 6], c [K + 1, N])``: a covariance ``P`` at step ``k`` reaches step
        ``K`` with ``tr(P_1:3) = tr(A_k P A_k^T) + c_k`` (:func:`trace_at_horizon`); ``A_K`` is
        the identity's position rows and ``c_K = 0``.

    Example:
        >>> import numpy as np
        >>> A, c = horizon_maps(np.broadcast_to(np.eye(6), (2, 1, 6, 6)), np.eye(6))
        >>> A.shape, c[:, 0].tolist()  # 3 position variances of Q per step to go
        ((3, 1, 3, 6), [6.0, 3.0, 0.0])
    """
    steps, count = F.shape[:2]
    A = np.empty((steps + 1, count, 3, 6))
    A[steps] = np.eye(6)[:3]
    c = np.zeros((steps + 1, count))
    for k in range(steps - 1, -1, -1):
        c[k] = c[k + 1] + np.einsum("nij,jl,nil->n", A[k + 1], Q, A[k + 1])
        A[k] = A[k + 1] @ F[k]
    return A, c


def trace_at_horizon(A: np.ndarray, c: np.ndarray, P: np.ndarray) -> np.ndarray:
    """``tr(A P A^T) + c``: the positional trace at the horizon of covariances ``P``.

    Args:
        A: ``[..., 3, 6]`` position rows of the STMs to the horizon (:func:`horizon_maps`).
        c: ``[...]`` the process noise's positional trace on the way.
        P: ``[..., 6, 6]`` the covariances.

    Returns:
        ``[...]`` traces (km^2).

    Example:
        >>> import numpy as np
        >>> float(trace_at_horizon(np.eye(6)[:3], np.array(1.0), 2.0 * np.eye(6)))
        7.0
    """
    return np.einsum("...ij,...jl,...il->...", A, P, A) + c
