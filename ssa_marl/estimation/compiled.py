"""Compiled (numba; the ``fast`` extra) kernels of the UKF bank, chosen with
:func:`ssa_marl.physics.kernels.set_kernel`: sigma points, the unscented transform's moments,
batched Cholesky factors, the full-state update and the information gain (Eq. 5.23, half the
log ratio of the prior and posterior covariance determinants), each one loop over targets
without numpy's temporaries. They compute what
:mod:`ssa_marl.estimation.ukf`'s numpy expressions compute (the moments about the propagated
central point, ``(P + P^T) / 2`` symmetrisation, the Joseph form, the trace guard), agreeing to
1e-12 relative (tested), not bit for bit. What a kernel cannot do the numpy way it reports per
target and leaves to the numpy path: a failed Cholesky factorisation (the eigendecomposition
fallback) and a singular innovation covariance (the pseudo-inverse).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ssa_marl.estimation import vectorised


@njit(cache=True, error_model="numpy")
def _sigma_points(x: np.ndarray, S: np.ndarray, gamma: float, columns: bool) -> np.ndarray:
    """``[K, 2n+1, n]``: ``x``, then ``x + gamma s_k``, then ``x - gamma s_k``, where ``s_k``
    is column ``k`` of ``S`` (``columns``) or row ``k``."""
    count, n = x.shape
    out = np.empty((count, 2 * n + 1, n))
    for i in range(count):
        for j in range(n):
            out[i, 0, j] = x[i, j]
        for k in range(n):
            for j in range(n):
                d = gamma * (S[i, j, k] if columns else S[i, k, j])
                out[i, 1 + k, j] = x[i, j] + d
                out[i, 1 + n + k, j] = x[i, j] - d
    return out


@njit(cache=True, error_model="numpy")
def _unscented_moments(
    moved: np.ndarray, wm: np.ndarray, wc: np.ndarray, Q: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Mean ``[K, n]`` and symmetrised covariance ``[K, n, n]`` (plus ``Q``, ``[1, n, n]`` or
    ``[K, n, n]``) of propagated sigma points ``moved [K, 2n+1, n]``, about the central point:
    ``dev = moved - moved[:, 0]``, ``mean = moved[:, 0] + wm . dev``,
    ``P = sum_s wc_s e_s e_s^T + Q`` with ``e = dev - wm . dev``."""
    count, points, n = moved.shape
    per_target = Q.shape[0] > 1
    mean = np.empty((count, n))
    P = np.empty((count, n, n))
    err = np.empty((points, n))
    for i in range(count):
        for j in range(n):
            c = moved[i, 0, j]
            shift = 0.0
            for s in range(points):
                err[s, j] = moved[i, s, j] - c
                shift += wm[s] * err[s, j]
            mean[i, j] = c + shift
            for s in range(points):
                err[s, j] -= shift
        for a in range(n):
            for b in range(a, n):
                acc = 0.0
                for s in range(points):
                    acc += wc[s] * err[s, a] * err[s, b]
                q = i if per_target else 0
                qab, qba = Q[q, a, b], Q[q, b, a]
                value = 0.5 * ((acc + qab) + (acc + qba))
                P[i, a, b] = value
                P[i, b, a] = value
    return mean, P


@njit(cache=True, error_model="numpy")
def cholesky_rows(P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lower Cholesky factors ``[K, n, n]`` of the lower triangles of ``P`` (as LAPACK's
    ``potrf``) and ``[K]`` success flags (a pivot that is not positive and finite fails; that
    target's factor is then undefined)."""
    count, n, _ = P.shape
    L = np.zeros_like(P)
    ok = np.ones(count, dtype=np.bool_)
    for i in range(count):
        for j in range(n):
            d = P[i, j, j]
            for k in range(j):
                d -= L[i, j, k] * L[i, j, k]
            if not (d > 0.0 and math.isfinite(d)):
                ok[i] = False
                break
            root = math.sqrt(d)
            L[i, j, j] = root
            for r in range(j + 1, n):
                v = P[i, r, j]
                for k in range(j):
                    v -= L[i, r, k] * L[i, j, k]
                L[i, r, j] = v / root
    return L, ok


@njit(cache=True, error_model="numpy", inline="always")
def _product(A: np.ndarray, B: np.ndarray, out: np.ndarray, transpose_b: bool) -> None:
    """``out = A @ B`` (``A @ B^T`` when ``transpose_b``) for square matrices."""
    n = A.shape[0]
    for a in range(n):
        for b in range(n):
            acc = 0.0
            for k in range(n):
                acc += A[a, k] * (B[b, k] if transpose_b else B[k, b])
            out[a, b] = acc


@njit(cache=True, error_model="numpy", inline="always")
def _eliminate(A: np.ndarray, rhs: np.ndarray) -> float:
    """Gaussian elimination with partial pivoting (LAPACK's ``getrf``): ``A`` becomes its upper
    factor, the same row operations applied to ``rhs``. Returns the row permutation's sign, or
    0.0 on a zero pivot (``A`` and ``rhs`` then undefined)."""
    n, width = A.shape[0], rhs.shape[1]
    sign = 1.0
    for col in range(n):
        pivot = col
        for row in range(col + 1, n):
            if abs(A[row, col]) > abs(A[pivot, col]):
                pivot = row
        if A[pivot, col] == 0.0:
            return 0.0
        if pivot != col:
            sign = -sign
            for b in range(n):
                A[col, b], A[pivot, b] = A[pivot, b], A[col, b]
            for b in range(width):
                rhs[col, b], rhs[pivot, b] = rhs[pivot, b], rhs[col, b]
        for row in range(col + 1, n):
            factor = A[row, col] / A[col, col]
            for b in range(col, n):
                A[row, b] -= factor * A[col, b]
            for b in range(width):
                rhs[row, b] -= factor * rhs[col, b]
    return sign


@njit(cache=True, error_model="numpy", inline="always")
def _solve(S: np.ndarray, rhs: np.ndarray) -> bool:
    """``rhs <- S^-1 rhs`` (LAPACK's ``gesv``; ``S`` is overwritten). False (and ``rhs``
    undefined) on a zero pivot."""
    if _eliminate(S, rhs) == 0.0:
        return False
    n, width = rhs.shape
    for col in range(n - 1, -1, -1):
        for b in range(width):
            v = rhs[col, b]
            for k in range(col + 1, n):
                v -= S[col, k] * rhs[k, b]
            rhs[col, b] = v / S[col, col]
    return True


@njit(cache=True, error_model="numpy")
def full_state_update(
    prior_x: np.ndarray,
    prior_P: np.ndarray,
    root: np.ndarray,
    z: np.ndarray,
    R: np.ndarray,
    joseph: bool,
    guard_trace: bool,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:meth:`ssa_marl.estimation.ukf.UKFBank.update`'s posterior of ``k`` targets: ``(x+ [k, n],
    P+ [k, n, n], singular [k], failed [k])``.
    ``joseph``: the default filter (``P`` in the gain, then ``(R S^-1) P (R S^-1)^T + K R K^T``);
    else the dissertation's (``U U^T``, from the square roots ``root``, in the gain, then
    ``P - K S K^T``). ``S^-1 [P~, R]`` by Gaussian elimination; a target whose ``S`` has a zero
    pivot is flagged ``singular`` (its outputs undefined) and left for the numpy path's
    pseudo-inverse. ``failed``: a non-finite posterior, or (``guard_trace``) a trace of ``P+``
    above the prior's."""
    count, n = prior_x.shape
    x_post = np.empty((count, n))
    P_post = np.empty((count, n, n))
    singular = np.zeros(count, dtype=np.bool_)
    failed = np.zeros(count, dtype=np.bool_)
    cross, innov, work = np.empty((n, n)), np.empty((n, n)), np.empty((n, n))
    gain, resid = np.empty((n, n)), np.empty((n, n))
    left, total = np.empty((n, n)), np.empty((n, n))
    rhs = np.empty((n, 2 * n))  # [P~ | R], then [S^-1 P~ | S^-1 R]
    for i in range(count):
        P, r = prior_P[i], R[i]
        if joseph:
            cross[:, :] = P
        else:  # U U^T with U = L^T
            _product(root[i].T, root[i].T, cross, True)
        for a in range(n):
            for b in range(n):
                innov[a, b] = 0.5 * ((cross[a, b] + r[a, b]) + (cross[b, a] + r[b, a]))
        work[:, :] = innov
        rhs[:, :n] = cross
        rhs[:, n:] = r
        if not _solve(work, rhs):
            singular[i] = True
            continue
        gain[:, :] = rhs[:, :n].T  # K = P~ S^-1
        resid[:, :] = rhs[:, n:].T  # R S^-1 = I - K
        for a in range(n):
            acc = 0.0
            for b in range(n):
                acc += gain[a, b] * (z[i, b] - prior_x[i, b])
            x_post[i, a] = prior_x[i, a] + acc
        if joseph:
            _product(resid, P, left, False)
            _product(left, resid, total, True)
            _product(gain, r, left, False)
            _product(left, gain, work, True)
            total += work
        else:
            _product(gain, innov, left, False)
            _product(left, gain, work, True)
            total[:, :] = P - work
        finite = True
        trace_prior = 0.0
        trace_post = 0.0
        for a in range(n):
            finite = finite and math.isfinite(x_post[i, a])
            trace_prior += P[a, a]
            for b in range(n):
                value = 0.5 * (total[a, b] + total[b, a])
                P_post[i, a, b] = value
                finite = finite and math.isfinite(value)
            trace_post += P_post[i, a, a]
        failed[i] = not finite or (guard_trace and trace_post > trace_prior * (1 + 1e-9) + 1e-12)
    return x_post, P_post, singular, failed


@njit(cache=True, error_model="numpy")
def information_gain(prior: np.ndarray, posterior: np.ndarray) -> np.ndarray:
    """:func:`ssa_marl.estimation.ukf.information_gain_nats` of ``[k, n, n]`` pairs: log
    determinants by LU with partial pivoting (LAPACK's ``getrf``, as ``slogdet``)."""
    count, n, _ = prior.shape
    out = np.empty(count)
    work, no_rhs = np.empty((n, n)), np.empty((n, 0))
    for i in range(count):
        work[:, :] = prior[i]
        _, logdet_prior = _log_determinant(work, no_rhs)
        work[:, :] = posterior[i]
        sign, logdet_post = _log_determinant(work, no_rhs)
        out[i] = 0.5 * (logdet_prior - logdet_post) if sign > 0 else np.inf
    return out


@njit(cache=True, error_model="numpy", inline="always")
def _log_determinant(A: np.ndarray, no_rhs: np.ndarray) -> tuple[float, float]:
    """``(sign, ln |det A|)`` of ``A`` (overwritten; ``no_rhs`` is ``[n, 0]``); ``(0, -inf)``
    when singular."""
    sign = _eliminate(A, no_rhs)
    if sign == 0.0:
        return 0.0, -np.inf
    logdet = 0.0
    for col in range(A.shape[0]):
        d = A[col, col]
        if d < 0:
            sign = -sign
        logdet += math.log(abs(d))
    return sign, logdet


# -- the numba FilterKernels (ssa_marl.estimation.kernels): the loops above, with the numpy
# path for what they hand back


def sigma_points(x: np.ndarray, S: np.ndarray, gamma: float, columns: bool) -> np.ndarray:
    """The numba twin of :func:`ssa_marl.estimation.vectorised.sigma_points`: the compiled loop
    on a C-contiguous ``S``.

    Args:
        x: ``[K, n]`` means.
        S: ``[K, n, n]`` square roots of their covariances.
        gamma: the offset scale.
        columns: offsets along the columns of ``S`` (the correct filter), else its rows.

    Returns:
        ``[K, 2n + 1, n]``: ``x``, then ``x + gamma s_k``, then ``x - gamma s_k``.
    """
    return _sigma_points(x, np.ascontiguousarray(S), gamma, columns)


def unscented_moments(
    moved: np.ndarray, wm: np.ndarray, wc: np.ndarray, Q: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The numba twin of :func:`ssa_marl.estimation.vectorised.unscented_moments` (about the
    propagated central point).

    Args:
        moved: ``[K, 2n + 1, n]`` propagated sigma points, the central one first.
        wm: ``[2n + 1]`` mean weights.
        wc: ``[2n + 1]`` covariance weights.
        Q: ``[n, n]`` (one for all targets) or ``[K, n, n]`` process noise.

    Returns:
        ``(mean [K, n], P [K, n, n])``, ``P`` symmetrised and including ``Q``.
    """
    return _unscented_moments(moved, wm, wc, Q if Q.ndim == 3 else Q[None])


def square_roots(
    P: np.ndarray, positive_definite: bool
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The numba twin of :func:`ssa_marl.estimation.vectorised.square_roots`: Cholesky row by
    row; the rows it fails on go to the eigendecomposition fallback
    (:func:`~ssa_marl.estimation.vectorised.eigen_square_root`).

    Args:
        P: ``[N, n, n]`` symmetric matrices.
        positive_definite: floor the fallback's eigenvalues at a tiny positive value.

    Returns:
        ``(S, P_used, fallback [N], repaired [N])``: square roots with ``S S^T = P_used``;
        ``P_used`` equals ``P`` except where eigenvalues were clipped; the rows of the
        eigendecomposition path, and those whose negative eigenvalues were beyond round-off.
    """
    no = np.zeros(P.shape[0], dtype=bool)
    S, ok = cholesky_rows(np.ascontiguousarray(P))
    if ok.all():
        return S, P, no, no
    bad = np.flatnonzero(~ok)
    P_used, fallback, repaired = P.copy(), no.copy(), no.copy()
    S[bad], P_used[bad], fallback[bad], repaired[bad] = vectorised.eigen_square_root(
        P[bad], positive_definite
    )
    return S, P_used, fallback, repaired


def linear_update(mode, prior_x, prior_P, root, z, R):
    """The numba twin of :func:`ssa_marl.estimation.vectorised.linear_update`
    (:func:`full_state_update`); the rows of a
    singular innovation covariance go to the numpy path's pseudo-inverse
    (:func:`~ssa_marl.estimation.vectorised.linear_update`).

    Args:
        mode: :class:`~ssa_marl.estimation.roots.CholeskyRoot` or
            :class:`~ssa_marl.estimation.roots.DissertationRoot` (its ``joseph`` and
            ``guard_trace`` flags).
        prior_x: ``[k, n]`` prior means.
        prior_P: ``[k, n, n]`` prior covariances.
        root: ``[k, n, n]`` their square roots.
        z: ``[k, n]`` measured states.
        R: ``[k, n, n]`` measurement noise covariances.

    Returns:
        ``(x+ [k, n], P+ [k, n, n], failed [k])``; ``failed``: a non-finite posterior or
        (``guard_trace``) a trace of ``P+`` above the prior's.
    """
    x_post, P_post, singular, bad = full_state_update(
        prior_x, prior_P, root, z, R, mode.joseph, mode.guard_trace
    )
    if singular.any():
        s = np.flatnonzero(singular)
        x_post[s], P_post[s], bad[s] = vectorised.linear_update(
            mode, prior_x[s], prior_P[s], root[s], z[s], R[s]
        )
    return x_post, P_post, bad
