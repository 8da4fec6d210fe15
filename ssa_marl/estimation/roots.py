"""The UKF's two square-root conventions and the factorisation behind them.

* :class:`SigmaWeights`: Merwe's scaled sigma-point weights;
* :class:`CholeskyRoot` (``square_root="cholesky"``, the correct filter) and
  :class:`DissertationRoot` (``"dissertation"``, the dissertation's): strategy classes that own
  every difference between the two (the sigma offsets, the point estimate, the update's cross
  covariance and posterior, the trace guard);
* :func:`psd_square_root`: batched square roots of symmetric positive semi-definite matrices,
  with the counted eigenvalue fallback when Cholesky fails (its kernels:
  :func:`ssa_marl.estimation.vectorised.square_roots` and its compiled twin).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ssa_marl._compat import moved_names
from ssa_marl.estimation.kernels import FilterKernels, filter_kernels

if not TYPE_CHECKING:  # the names of 0.5 that live elsewhere now (deprecated; not typed)
    __getattr__ = moved_names(__name__)


@dataclass(frozen=True)
class SigmaWeights:
    """Merwe scaled sigma-point weights for an ``n``-dimensional state.

    With ``lambda = alpha^2 (n + kappa) - n``: ``gamma = sqrt(n + lambda)`` scales the offsets
    of the ``2n + 1`` sigma points; ``wm[0] = lambda / (n + lambda)``, ``wc[0] = wm[0] + 1 -
    alpha^2 + beta`` and every other weight is ``1 / (2 (n + lambda))``.

    Attributes:
        n: the state dimension.
        alpha: the spread of the points (small: close to the mean).
        beta: the prior knowledge of the distribution (2 for a Gaussian).
        kappa: the secondary scaling (the dissertation's ``3 - n``).
        gamma: ``sqrt(n + lambda)`` (derived).
        wm: ``[2n + 1]`` the mean weights (derived).
        wc: ``[2n + 1]`` the covariance weights (derived).

    Raises:
        ValueError: ``alpha^2 (n + kappa) <= 0``.
    """

    n: int
    alpha: float
    beta: float
    kappa: float
    gamma: float = field(init=False)
    wm: np.ndarray = field(init=False)  # [2n+1]
    wc: np.ndarray = field(init=False)  # [2n+1]

    def __post_init__(self) -> None:
        n, a = self.n, self.alpha
        lam = a * a * (n + self.kappa) - n
        if not n + lam > 0:
            raise ValueError(
                f"sigma_points: alpha^2 (n + kappa) must be > 0 (alpha={a}, kappa={self.kappa})"
            )
        wm = np.full(2 * n + 1, 0.5 / (n + lam))
        wc = wm.copy()
        wm[0] = lam / (n + lam)
        wc[0] = wm[0] + 1.0 - a * a + self.beta
        object.__setattr__(self, "gamma", float(np.sqrt(n + lam)))
        object.__setattr__(self, "wm", wm)
        object.__setattr__(self, "wc", wc)


class CholeskyRoot:
    """The correct filter (``square_root="cholesky"``, the default): sigma-point offsets from
    the columns of the lower Cholesky factor ``L`` (``L L^T = P``), so that the points
    reconstruct ``P`` exactly; the weighted sigma mean as the estimate; the full-state update
    in a Joseph form whose trace may not grow (a larger posterior trace is a failed update).

    A strategy used as the class itself (its flags and static methods), never instantiated.

    Example:
        >>> import numpy as np
        >>> P = np.array([[[4.0, 2.0], [2.0, 3.0]]])
        >>> CholeskyRoot.cross_covariance(P, np.linalg.cholesky(P)) is P
        True
        >>> CholeskyRoot.columns, CholeskyRoot.guard_trace
        (True, True)
    """

    name = "cholesky"
    positive_definite = False  # a singular PSD P (R = 0) is factored exactly
    guard_trace = True  # information cannot increase uncertainty: a larger trace is a failure
    columns = True  # sigma offsets along the columns of L
    joseph = True  # (for the compiled kernel) P in the gain, the Joseph-form posterior

    @staticmethod
    def estimate(centre: np.ndarray, mean: np.ndarray) -> np.ndarray:
        """The predicted estimate ``[K, n]``: a copy of the weighted sigma mean ``mean``
        (``centre``, the propagated central point, unused)."""
        return mean.copy()

    @staticmethod
    def cross_covariance(P: np.ndarray, S: np.ndarray) -> np.ndarray:
        """The covariance ``[K, n, n]`` used in the gain: ``P`` itself (``S`` unused)."""
        return P

    @staticmethod
    def posterior(P, gain, innov_cov, resid_t, R) -> np.ndarray:
        """The Joseph-form posterior ``(R S^-1) P (R S^-1)^T + K R K^T`` ``[K, n, n]``.

        Args:
            P: ``[K, n, n]`` prior covariances.
            gain: ``[K, n, n]`` Kalman gains ``K``.
            innov_cov: ``[K, n, n]`` innovation covariances ``S`` (unused here).
            resid_t: ``[K, n, n]`` ``S^-1 R``, the transpose of ``R S^-1 = I - K``.
            R: ``[K, n, n]`` measurement noise covariances.

        Returns:
            ``[K, n, n]`` posterior covariances (not yet symmetrised).
        """
        a = np.swapaxes(resid_t, -1, -2)  # R S^-1 = I - K
        return a @ P @ np.swapaxes(a, -1, -2) + gain @ R @ np.swapaxes(gain, -1, -2)


class DissertationRoot:
    """The dissertation's filter (``square_root="dissertation"``, for compatibility):
    sigma-point offsets from the rows of ``L`` (the columns of the upper factor ``U = L^T``,
    whose outer products sum to ``U U^T != P`` when ``P`` is not diagonal), the propagated
    central point as the estimate, ``U U^T`` in the gain and filterpy's ``P - K S K^T``.

    A strategy used as the class itself (its flags and static methods), never instantiated.

    Example:
        >>> import numpy as np
        >>> P = np.array([[[4.0, 2.0], [2.0, 3.0]]])
        >>> DissertationRoot.cross_covariance(P, np.linalg.cholesky(P)).round(6).tolist()
        [[[5.0, 1.414214], [1.414214, 2.0]]]
    """

    name = "dissertation"
    positive_definite = True
    guard_trace = False
    columns = False  # sigma offsets along the rows of L = the columns of the upper factor L^T
    joseph = False  # (for the compiled kernel) U U^T in the gain, P - K S K^T

    @staticmethod
    def estimate(centre: np.ndarray, mean: np.ndarray) -> np.ndarray:
        """The predicted estimate ``[K, n]``: a copy of the propagated central sigma point
        ``centre`` (``mean`` unused)."""
        return centre.copy()

    @staticmethod
    def cross_covariance(P: np.ndarray, S: np.ndarray) -> np.ndarray:
        """The covariance ``[K, n, n]`` used in the gain: ``U U^T`` with ``U = L^T`` from the
        square roots ``S [K, n, n]`` (``P`` unused)."""
        return np.swapaxes(S, -1, -2) @ S  # U U^T with U = L^T

    @staticmethod
    def posterior(P, gain, innov_cov, resid_t, R) -> np.ndarray:
        """filterpy's posterior ``P - K S K^T`` ``[K, n, n]``.

        Args:
            P: ``[K, n, n]`` prior covariances.
            gain: ``[K, n, n]`` Kalman gains ``K``.
            innov_cov: ``[K, n, n]`` innovation covariances ``S``.
            resid_t: ``[K, n, n]`` ``S^-1 R`` (unused here).
            R: ``[K, n, n]`` measurement noise covariances (unused here).

        Returns:
            ``[K, n, n]`` posterior covariances (not yet symmetrised).
        """
        return P - gain @ innov_cov @ np.swapaxes(gain, -1, -2)


SQUARE_ROOT_MODES = {mode.name: mode for mode in (CholeskyRoot, DissertationRoot)}
"""The ``square_root=`` names and their strategy classes."""
SQUARE_ROOTS = tuple(SQUARE_ROOT_MODES)


def psd_square_root(
    P: np.ndarray, *, positive_definite: bool = False, kernels: FilterKernels | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Square roots ``S [N, n, n]`` with ``S S^T = P`` for a batch of symmetric matrices.

    Lower Cholesky factors where Cholesky succeeds; otherwise a symmetric eigendecomposition with
    negative eigenvalues clipped to zero (to a tiny positive floor, and then Cholesky, when
    ``positive_definite``).

    Args:
        P: ``[N, n, n]`` symmetric matrices.
        positive_definite: floor the eigenvalues at a tiny positive value (the dissertation's
            filter needs a positive definite factor).
        kernels: the implementation (default: the current choice).

    Returns:
        ``(S, P_used, fallback [N], repaired [N])``: ``P_used`` equals ``P`` except where
        eigenvalues were clipped; ``fallback`` marks the eigendecomposition path, ``repaired``
        the matrices whose negative eigenvalues were beyond round-off.

    Example:
        >>> import numpy as np
        >>> S, P_used, fallback, repaired = psd_square_root(np.zeros((1, 6, 6)))
        >>> fallback.tolist(), repaired.tolist(), float(abs(S).max())
        ([True], [False], 0.0)
    """
    return (kernels or filter_kernels()).square_roots(P, positive_definite)
