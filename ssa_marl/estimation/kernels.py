"""The UKF bank's hot loops as a strategy object (:class:`FilterKernels`), one per kernel
choice (:func:`ssa_marl.physics.kernels.set_kernel`); a bank keeps the one it was built with.

``numpy`` is the reference (:mod:`ssa_marl.estimation.vectorised`); ``numba`` runs its
compiled twins of the same names (:mod:`ssa_marl.estimation.compiled`), which hand what they
cannot do (a failed Cholesky factorisation, a singular innovation covariance) to the numpy path,
row by row. The filter imports only this chooser.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ssa_marl.physics.kernels import KernelChoice


@dataclass(frozen=True)
class FilterKernels:
    """The filter's hot loops, one implementation each (shapes: ``K`` targets, state size
    ``n``)."""

    name: str
    sigma_points: Callable[[np.ndarray, np.ndarray, float, bool], np.ndarray]
    """``(x [K, n], S [K, n, n], gamma, columns) -> [K, 2n + 1, n]``: ``x``, ``x + gamma s_k``,
    ``x - gamma s_k`` with ``s_k`` column (``columns``) or row ``k`` of ``S``."""
    unscented_moments: Callable[..., tuple[np.ndarray, np.ndarray]]
    """``(moved [K, 2n + 1, n], wm, wc, Q [n, n] | [K, n, n]) -> (mean [K, n], P [K, n, n])``,
    about the propagated central point, ``P`` symmetrised."""
    square_roots: Callable[..., tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]
    """``(P [K, n, n], positive_definite) -> (S, P_used, fallback [K], repaired [K])``
    (:func:`~ssa_marl.estimation.roots.psd_square_root`)."""
    linear_update: Callable[..., tuple[np.ndarray, np.ndarray, np.ndarray]]
    """``(mode, x [K, n], P, root, z [K, n], R [K, n, n]) -> (x+, P+, failed [K])`` of the
    full-state update (:meth:`~ssa_marl.estimation.ukf.UKFBank.update`)."""
    information_gain: Callable[[np.ndarray, np.ndarray], np.ndarray]
    """``(prior [K, n, n], posterior [K, n, n]) -> [K]`` ``0.5 ln(|P-| / |P+|)`` (nats; inf for
    a singular posterior)."""


def _numpy() -> FilterKernels:
    from ssa_marl.estimation import vectorised as v

    return FilterKernels("numpy", v.sigma_points, v.unscented_moments, v.square_roots,
                         v.linear_update, v.information_gain)  # fmt: skip


def _numba() -> FilterKernels:
    from ssa_marl.estimation import compiled as c  # numba: imported when first chosen

    return FilterKernels("numba", c.sigma_points, c.unscented_moments, c.square_roots,
                         c.linear_update, c.information_gain)  # fmt: skip


filter_kernels = KernelChoice({"numpy": _numpy, "numba": _numba})
"""The :class:`FilterKernels` of a kernel name (default: the current choice):
``filter_kernels("numpy").name == "numpy"``."""
