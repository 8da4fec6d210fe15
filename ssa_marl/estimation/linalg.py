"""Symmetric matrices: the symmetric part that removes round-off asymmetry, batched solves with
them, and the tolerances that tell round-off from indefiniteness (shared by the filter and both
kernels)."""

from __future__ import annotations

import numpy as np

PSD_RTOL = 1e-9
"""Eigenvalues above ``-PSD_RTOL * max|eig|`` count as round-off, not indefiniteness."""
PD_FLOOR_RTOL = 1e-12
"""The eigenvalue floor (relative to the largest) where a positive definite matrix is needed."""


def symmetrise(P: np.ndarray) -> np.ndarray:
    """The symmetric part ``(P + P^T) / 2`` of matrices, which removes round-off asymmetry.

    Args:
        P: ``[..., n, n]`` matrices.

    Returns:
        ``[..., n, n]`` symmetric matrices.

    Example:
        >>> import numpy as np
        >>> symmetrise(np.array([[1.0, 2.0], [0.0, 1.0]])).tolist()
        [[1.0, 1.0], [1.0, 1.0]]
    """
    return 0.5 * (P + np.swapaxes(P, -1, -2))


def solve_symmetric(S: np.ndarray, *rhs: np.ndarray) -> list[np.ndarray]:
    """``S^-1 B`` for each ``B`` in ``rhs`` (batched), by one solve of the stacked right-hand
    sides; the pseudo-inverse where ``S`` is singular.

    Args:
        S: ``[..., m, m]`` symmetric matrices.
        rhs: right-hand sides ``[..., m, k_i]``.

    Returns:
        ``[S^-1 B_1, S^-1 B_2, ...]``, each of its right-hand side's shape.

    Example:
        >>> import numpy as np
        >>> S = np.array([[[2.0, 0.0], [0.0, 4.0]]])
        >>> [x.tolist() for x in solve_symmetric(S, np.eye(2)[None], np.ones((1, 2, 1)))]
        [[[[0.5, 0.0], [0.0, 0.25]]], [[[0.5], [0.25]]]]
    """
    stacked = np.concatenate(rhs, axis=-1)
    try:
        sol = np.linalg.solve(S, stacked)
    except np.linalg.LinAlgError:
        sol = np.linalg.pinv(S, hermitian=True) @ stacked
    widths = np.cumsum([b.shape[-1] for b in rhs])[:-1]
    return np.split(sol, widths, axis=-1)
