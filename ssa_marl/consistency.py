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

from ssa_marl.world import WorldState


def nees(state: WorldState) -> np.ndarray:
    """``[N]`` NEES of every target's estimate against the truth at the state's time; NaN
    where P is not positive definite (e.g. right after an ``R = 0`` fix), where it is
    undefined."""
    e = state.bank.x - state.truth
    P = state.bank.P
    out = np.full(e.shape[0], np.nan)
    eig_min = np.linalg.eigvalsh(P)[:, 0]
    ok = eig_min > 1e-12 * np.abs(np.trace(P, axis1=1, axis2=2))
    solved = np.linalg.solve(P[ok], e[ok][..., None])[..., 0]
    out[ok] = np.einsum("ni,ni->n", e[ok], solved)
    return out


def anees_bounds(samples: int, dof: int = 6, level: float = 0.95) -> tuple[float, float]:
    """Two-sided ``level`` bounds of the ANEES of ``samples`` independent ``dof``-dimensional
    errors of a consistent filter."""
    tail = (1.0 - level) / 2.0
    low, high = chi2.ppf([tail, 1.0 - tail], samples * dof)
    return float(low / samples), float(high / samples)
