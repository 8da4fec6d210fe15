"""Filter consistency: the normalised estimation error squared (NEES) and its chi-square bounds.

For a consistent filter the error ``e = x_hat - x`` of each target is ``N(0, P)``, so its NEES
``e^T P^-1 e`` is chi-square with ``n = 6`` degrees of freedom: mean 6. The average over ``K``
independent samples (ANEES) times ``K`` is then chi-square with ``K n`` degrees of freedom, which
gives the two-sided 95 % bounds of :func:`anees_bounds` (Bar-Shalom, Li and Kirubarajan,
*Estimation with Applications to Tracking and Navigation*, Sec. 5.4). Above the upper bound the
filter is overconfident, below the lower one conservative (its P larger than its errors).
"""

from __future__ import annotations

import numpy as np
from scipy.stats import chi2


def nees(estimates: np.ndarray, covariances: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """The NEES ``e^T P^-1 e`` of every target's estimate.

    Args:
        estimates: ``[N, 6]`` estimated states (km, km/s).
        covariances: ``[N, 6, 6]`` their covariances.
        truth: ``[N, 6]`` the true states at the same time.

    Returns:
        ``[N]`` NEES values; NaN where ``P`` is not positive definite (e.g. right after an
        ``R = 0`` fix), where the NEES is undefined.

    Example:
        >>> import numpy as np
        >>> P = np.broadcast_to(np.eye(6), (2, 6, 6))
        >>> nees(np.ones((2, 6)), P, np.zeros((2, 6))).tolist()
        [6.0, 6.0]
    """
    e = np.asarray(estimates) - np.asarray(truth)
    P = np.asarray(covariances)
    out = np.full(e.shape[0], np.nan)
    eig_min = np.linalg.eigvalsh(P)[:, 0]
    ok = eig_min > 1e-12 * np.abs(np.trace(P, axis1=1, axis2=2))
    solved = np.linalg.solve(P[ok], e[ok][..., None])[..., 0]
    out[ok] = np.einsum("ni,ni->n", e[ok], solved)
    return out


def anees_bounds(samples: int, dof: int = 6, level: float = 0.95) -> tuple[float, float]:
    """Two-sided ``level`` bounds of the ANEES (the average NEES) of ``samples`` independent
    ``dof``-dimensional errors of a consistent filter: the chi-square quantiles with
    ``samples * dof`` degrees of freedom, divided by ``samples``.

    Args:
        samples: the number ``K`` of independent NEES values averaged (e.g. targets times
            episodes), >= 1.
        dof: the dimension of each error (6 for a position and velocity).
        level: the probability between the bounds (0.95: 2.5 % outside on each side).

    Returns:
        ``(low, high)``: an ANEES above ``high`` means an overconfident filter, below ``low``
        a conservative one.

    Example:
        >>> low, high = anees_bounds(100)
        >>> round(low, 4), round(high, 4)
        (5.3402, 6.6977)
    """
    tail = (1.0 - level) / 2.0
    low, high = chi2.ppf([tail, 1.0 - tail], samples * dof)
    return float(low / samples), float(high / samples)
