"""The numpy reference of the UKF bank's hot loops: the sigma points, the unscented
transform's moments, the batched square roots (Cholesky, with the eigendecomposition fallback),
the full-state update and the information gain (Eq. 5.23). :mod:`ssa_marl.estimation.kernels`
chooses between these and their compiled twins in :mod:`ssa_marl.estimation.compiled`, which
have the same names (and hand what they cannot do back to this module); the filter imports only
the chooser, so the pair of implementations is a leaf of the layer.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ssa_marl.estimation.linalg import PD_FLOOR_RTOL, PSD_RTOL, solve_symmetric, symmetrise


def sigma_points(x: np.ndarray, S: np.ndarray, gamma: float, columns: bool) -> np.ndarray:
    """The numpy kernel of the sigma points
    (:attr:`~ssa_marl.estimation.kernels.FilterKernels.sigma_points`).

    Args:
        x: ``[K, n]`` means.
        S: ``[K, n, n]`` square roots of their covariances.
        gamma: the offset scale (:attr:`~ssa_marl.estimation.roots.SigmaWeights.gamma`).
        columns: offsets along the columns of ``S`` (the correct filter), else its rows.

    Returns:
        ``[K, 2n + 1, n]``: ``x``, then ``x + gamma s_k``, then ``x - gamma s_k``.

    Example:
        >>> import numpy as np
        >>> points = sigma_points(np.zeros((1, 2)), np.eye(2)[None], 2.0, True)
        >>> points.shape, points[0, 1].tolist(), points[0, 4].tolist()
        ((1, 5, 2), [2.0, 0.0], [0.0, -2.0])
    """
    offsets = gamma * (np.swapaxes(S, -1, -2) if columns else S)  # offset k along axis 1
    centre = x[:, None, :]
    return np.concatenate([centre, centre + offsets, centre - offsets], axis=1)


def unscented_moments(
    moved: np.ndarray, wm: np.ndarray, wc: np.ndarray, Q: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The numpy kernel of the unscented moments
    (:attr:`~ssa_marl.estimation.kernels.FilterKernels.unscented_moments`): about the propagated
    central point (mathematically the usual weighted mean and covariance; far less round-off
    when W0 ~ -1e6).

    Args:
        moved: ``[K, 2n + 1, n]`` propagated sigma points, the central one first.
        wm: ``[2n + 1]`` mean weights.
        wc: ``[2n + 1]`` covariance weights.
        Q: ``[n, n]`` or ``[K, n, n]`` process noise added to the covariance.

    Returns:
        ``(mean [K, n], P [K, n, n])``, ``P`` symmetrised.

    Example:
        >>> import numpy as np
        >>> from ssa_marl.estimation.roots import SigmaWeights
        >>> w = SigmaWeights(2, 1.0, 2.0, 1.0)
        >>> P = np.array([[[4.0, 2.0], [2.0, 3.0]]])
        >>> points = sigma_points(np.zeros((1, 2)), np.linalg.cholesky(P), w.gamma, True)
        >>> mean, P_back = unscented_moments(points, w.wm, w.wc, np.zeros((2, 2)))
        >>> bool(np.allclose(mean, 0.0)), bool(np.allclose(P_back, P))
        (True, True)
    """
    centre = moved[:, 0, :]
    dev = moved - centre[:, None, :]
    shift = np.einsum("s,nsj->nj", wm, dev)
    err = dev - shift[:, None, :]
    return centre + shift, symmetrise((np.swapaxes(err, 1, 2) * wc) @ err + Q)


def square_roots(
    P: np.ndarray, positive_definite: bool
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The numpy kernel of :func:`~ssa_marl.estimation.roots.psd_square_root`: one batched
    Cholesky, and when any matrix fails it, the eigendecomposition path for the batch
    (:func:`eigen_square_root`).

    Args:
        P: ``[N, n, n]`` symmetric matrices.
        positive_definite: floor the eigenvalues at a tiny positive value on the fallback.

    Returns:
        ``(S, P_used, fallback [N], repaired [N])`` as
        :func:`~ssa_marl.estimation.roots.psd_square_root`.

    Example:
        >>> import numpy as np
        >>> S, P_used, fallback, repaired = square_roots(np.array([[[4.0, 2.0], [2.0, 3.0]]]),
        ...                                               False)
        >>> S.round(6).tolist(), fallback.tolist()
        ([[[2.0, 0.0], [1.0, 1.414214]]], [False])
    """
    no = np.zeros(P.shape[0], dtype=bool)
    try:
        return np.linalg.cholesky(P), P, no, no
    except np.linalg.LinAlgError:
        pass
    return eigen_square_root(P, positive_definite)


def eigen_square_root(
    P: np.ndarray, positive_definite: bool
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`~ssa_marl.estimation.roots.psd_square_root` of matrices some of which Cholesky
    failed on (both kernels' fallback): matrices whose smallest eigenvalue is comfortably
    positive keep their Cholesky factor; the others get ``V sqrt(w)`` from their
    eigendecomposition with negative eigenvalues clipped to zero (or, ``positive_definite``,
    floored at a tiny positive value and then factored by Cholesky).

    Args:
        P: ``[N, n, n]`` symmetric matrices.
        positive_definite: floor the eigenvalues at a tiny positive value instead of 0.

    Returns:
        ``(S, P_used, fallback [N], repaired [N])``: ``S S^T = P_used``; ``P_used`` equals
        ``P`` except where eigenvalues were clipped; ``fallback`` marks the eigendecomposition
        path, ``repaired`` the matrices whose negative eigenvalues were beyond round-off.

    Example:
        >>> import numpy as np
        >>> S, P_used, fallback, repaired = eigen_square_root(np.array([[[1.0, 0], [0, -1.0]]]),
        ...                                                   False)
        >>> P_used.tolist(), (S @ S.swapaxes(1, 2)).round(9).tolist()
        ([[[1.0, 0.0], [0.0, 0.0]]], [[[1.0, 0.0], [0.0, 0.0]]])
        >>> fallback.tolist(), repaired.tolist()
        ([True], [True])
    """
    w, V = np.linalg.eigh(P)
    scale = np.maximum(np.abs(w).max(axis=-1), np.finfo(float).tiny)
    # Matrices whose smallest eigenvalue is comfortably positive keep their Cholesky factor.
    fallback = w[:, 0] <= 1e3 * PD_FLOOR_RTOL * scale
    S = np.empty_like(P)
    good = ~fallback
    if good.any():
        try:
            S[good] = np.linalg.cholesky(P[good])
        except np.linalg.LinAlgError:
            fallback[:] = True
            good[:] = False
    repaired = fallback & (w[:, 0] < -PSD_RTOL * scale)
    P_used = P.copy()
    if fallback.any():
        wf, Vf = w[fallback], V[fallback]
        floor = PD_FLOOR_RTOL * scale[fallback, None] if positive_definite else 0.0
        wf = np.maximum(wf, floor)
        P_used[fallback] = symmetrise((Vf * wf[:, None, :]) @ np.swapaxes(Vf, -1, -2))
        if positive_definite:
            S[fallback] = np.linalg.cholesky(P_used[fallback])
        else:
            S[fallback] = Vf * np.sqrt(wf)[:, None, :]
    return S, P_used, fallback, repaired


def linear_update(
    mode: Any,
    prior_x: np.ndarray,
    prior_P: np.ndarray,
    root: np.ndarray,
    z: np.ndarray,
    R: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The numpy kernel of the full-state update
    (:meth:`~ssa_marl.estimation.ukf.UKFBank.update`) in the square-root convention ``mode``.

    Args:
        mode: :class:`~ssa_marl.estimation.roots.CholeskyRoot` or
            :class:`~ssa_marl.estimation.roots.DissertationRoot`.
        prior_x: ``[k, n]`` prior means.
        prior_P: ``[k, n, n]`` prior covariances.
        root: ``[k, n, n]`` their square roots (used by the dissertation's ``U U^T``).
        z: ``[k, n]`` measured states.
        R: ``[k, n, n]`` measurement noise covariances (may be singular).

    Returns:
        ``(x+ [k, n], P+ [k, n, n], failed [k])``; ``failed``: a non-finite posterior or
        (``guard_trace``) a trace of ``P+`` above the prior's.

    Example:
        >>> import numpy as np
        >>> from ssa_marl.estimation.roots import CholeskyRoot
        >>> P = np.eye(2)[None] * 4.0
        >>> x, P_post, failed = linear_update(CholeskyRoot, np.zeros((1, 2)), P,
        ...                                      np.sqrt(P), np.ones((1, 2)), np.eye(2)[None])
        >>> x.round(6).tolist(), np.diagonal(P_post, axis1=1, axis2=2).round(6).tolist()
        ([[0.8, 0.8]], [[0.8, 0.8]])
        >>> failed.tolist()
        [False]
    """
    cross = mode.cross_covariance(prior_P, root)
    innov_cov = symmetrise(cross + R)
    gain_t, resid_t = solve_symmetric(innov_cov, cross, R)  # S^-1 P~, S^-1 R
    gain = np.swapaxes(gain_t, -1, -2)  # K = P~ S^-1
    x_post = prior_x + np.einsum("kij,kj->ki", gain, z - prior_x)
    P_post = symmetrise(mode.posterior(prior_P, gain, innov_cov, resid_t, R))
    bad = ~(np.isfinite(x_post).all(axis=1) & np.isfinite(P_post).all(axis=(1, 2)))
    if mode.guard_trace:
        tr_prior = np.trace(prior_P, axis1=1, axis2=2)
        bad |= np.trace(P_post, axis1=1, axis2=2) > tr_prior * (1 + 1e-9) + 1e-12
    return x_post, P_post, bad


def information_gain(prior: np.ndarray, posterior: np.ndarray) -> np.ndarray:
    """The numpy kernel of :func:`~ssa_marl.estimation.ukf.information_gain_nats` (``slogdet``).

    Args:
        prior: ``[K, n, n]`` covariances before the update.
        posterior: ``[K, n, n]`` after it.

    Returns:
        ``[K]`` gains (nats); ``inf`` where the posterior is singular.

    Example:
        >>> import numpy as np
        >>> prior = np.eye(2)[None] * 4.0
        >>> information_gain(prior, np.eye(2)[None]).round(6).tolist()  # ln 4
        [1.386294]
        >>> information_gain(prior, np.zeros((1, 2, 2))).tolist()
        [inf]
    """
    _, logdet_a = np.linalg.slogdet(prior)
    sign_b, logdet_b = np.linalg.slogdet(posterior)
    with np.errstate(invalid="ignore"):  # -inf - -inf when both are singular: inf below
        gain = 0.5 * (logdet_a - logdet_b)
    return np.where(sign_b > 0, gain, np.inf)
