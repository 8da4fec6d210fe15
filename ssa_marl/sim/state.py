"""The world's state (:class:`WorldState`) and what one step did (:class:`StepEvents`), with
the two catalogue statistics every layer reads (:func:`trace_pos`, :func:`median`). The state
is a frozen dataclass: :func:`ssa_marl.sim.world.transition` returns a new one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ssa_marl.estimation.ukf import UKFBank
from ssa_marl.sim.config import WorldConfig
from ssa_marl.types import IntArray


@dataclass(frozen=True)
class WorldState:
    """Everything needed to step the simulation at one step: the time, the true states, the
    bank of filters (estimates and covariances), visibility, custody, staleness, the forecast
    tables and the counters. Treat it as immutable: :func:`transition` returns a new state and
    never modifies its input. Build one with :func:`initial_world`.

    Shapes: ``N`` targets, ``M`` sensors, ``T`` = ``horizon_steps``. Units: km, km/s, s, rad.
    In a batch of ``E`` episodes (:class:`ssa_marl.sim.batch.WorldBatch`) every ``[N, ...]``
    array below is ``[E * N, ...]`` (episode ``e``'s targets at ``e * N .. (e + 1) * N - 1``)
    and the two counters are ``[E]`` arrays; a single world's counters are ints. The sensors'
    ``pointing`` and ``on_target`` (:mod:`ssa_marl.sim.slew`; the zenith and -1 where no site
    has slew limits) gain a leading episode axis in a batch.

    The visibility values are Eq. 5.3's (rad, > 0 visible from the site), custody Eq. 5.1's
    (``tr(P_pos) < rho``), the forecast tables those of Algorithm 1 (windows remaining) and
    Algorithm 2 (time to the next window) of :mod:`ssa_marl.sim.forecast`.
    """

    config: WorldConfig
    step: int  # steps taken so far, 0..horizon_steps
    time_s: float  # step * dt_s
    truth: np.ndarray  # [N, 6] true ECI states, km and km/s
    bank: UKFBank  # estimates bank.x [N, 6], covariances bank.P [N, 6, 6]
    est_visibility: np.ndarray  # [N, M] Eq. 5.3 value from the estimates at time_s
    true_visibility: np.ndarray  # [N, M] Eq. 5.3 value from the truth at time_s
    prev_est_visibility: np.ndarray  # [N, M] est_visibility one step earlier (= current at 0)
    prev_covariance_diag: np.ndarray  # [N, 6] diag(P) one step earlier (= current at 0)
    custody: np.ndarray  # [N] bool, Eq. 5.1 (all True when custody is not tracked)
    last_measurement_s: np.ndarray  # [N] time of the last measurement (0: initial estimate)
    windows_remaining: np.ndarray  # [N, T+1] int, Algorithm 1 lookup table
    time_to_window_s: np.ndarray  # [N, T+1] float, Algorithm 2 lookup table (inf: none left)
    measurements: np.ndarray  # [N] int, measurements made of each target so far
    failed_observations: int | IntArray  # attempts on truly non-visible targets so far ([E])
    duplicate_taskings: int | IntArray  # extra sensors on an already-tasked target so far ([E])
    pointing: np.ndarray  # [M, 3] ([E, M, 3]) east-north-up unit vectors: where sensors point
    on_target: np.ndarray  # [M] ([E, M]) int, the target each sensor is on (-1: none)

    @property
    def num_targets(self) -> int:
        """``N``, the number of targets in the catalogue (``E * N`` in a batch's state)."""
        return self.truth.shape[0]

    @property
    def estimates(self) -> np.ndarray:
        """``[N, 6]`` current state estimates."""
        return self.bank.x

    @property
    def covariances(self) -> np.ndarray:
        """``[N, 6, 6]`` current covariances."""
        return self.bank.P

    @property
    def trace_pos_km2(self) -> np.ndarray:
        """``[N]`` trace of positional covariance ``tr(P_1:3)`` (km^2)."""
        return trace_pos(self.bank.P)

    @property
    def done(self) -> bool:
        """Whether the episode is over: ``horizon_steps`` steps have been taken (a
        :func:`transition` then raises)."""
        return self.step >= self.config.horizon_steps

    def windows_now(self) -> tuple[np.ndarray, np.ndarray]:
        """The forecast tables' columns at the current step (the last one once done).

        Returns:
            ``(windows, time_to_s)``, both ``[N]``: the visible steps left to the horizon
            (int) and the time to the next visible step (s; 0 visible now, ``inf`` none left).
        """
        k = min(self.step, self.config.horizon_steps)
        return self.windows_remaining[:, k], self.time_to_window_s[:, k]


@dataclass(frozen=True)
class StepEvents:
    """What happened in one :func:`transition`, for the rewards, the infos and the metrics:
    arrays by sensor ``[M]`` or by target ``[N]``. From :func:`step_world` (a batch of ``E``
    episodes) the sensor arrays are ``[E, M]``, the target arrays ``[E * N, ...]`` and
    ``degenerate_propagations`` is ``[E]``."""

    step: int  # index of the step taken (the state's step before the transition)
    time_s: float  # time of the measurements
    assignment: np.ndarray  # [M] int, 0 = null, n + 1 = target n
    active: np.ndarray  # [M] bool, sensor tasked a target
    failed: np.ndarray  # [M] bool, tasked target truly not visible (Eq. 5.30)
    duplicate: np.ndarray  # [M] bool, a lower-numbered sensor tasked the same target
    slewing: np.ndarray  # [M] bool, tasked but still slewing to the target: no measurement
    measured: np.ndarray  # [N] bool, target measured this step
    est_visibility: np.ndarray  # [N, M] what the sensors believed at time_s (Eq. 5.3)
    true_visibility: np.ndarray  # [N, M] truth at time_s
    prior_covariance: np.ndarray  # [N, 6, 6] P before the update (a priori of the step)
    posterior_covariance: np.ndarray  # [N, 6, 6] P after the update, before prediction
    information_gain_nats: np.ndarray  # [N] Eq. 5.23 term 0.5 ln(|P-| / |P+|); 0 if unmeasured
    degenerate_propagations: int | IntArray  # states/sigma points moved on a straight line ([E])


def trace_pos(P: np.ndarray) -> np.ndarray:
    """The trace of the positional block of covariances, ``tr(P_1:3)``: the uncertainty that
    custody, the rewards and the greedy heuristics use.

    Args:
        P: ``[..., 6, 6]`` covariances of ECI states (km^2 in the position block).

    Returns:
        ``[...]`` the sums of the first three diagonal entries (km^2).

    Example:
        >>> import numpy as np
        >>> trace_pos(np.diag([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])[None]).tolist()
        [6.0]
    """
    return P[..., 0, 0] + P[..., 1, 1] + P[..., 2, 2]


def median(values: np.ndarray) -> np.ndarray:
    """``np.median`` over the last axis, for finite values: the same values, from one sort
    (cheaper than numpy's partition at catalogue sizes).

    Args:
        values: ``[..., K]`` finite values (``K >= 1``).

    Returns:
        ``[...]`` the medians (the mean of the two middle values when ``K`` is even).

    Example:
        >>> import numpy as np
        >>> median(np.array([[3.0, 1.0, 2.0], [4.0, 1.0, 3.0]])).tolist()
        [2.0, 3.0]
        >>> float(median(np.array([4.0, 1.0, 3.0, 2.0])))
        2.5
    """
    ordered = np.sort(values, axis=-1)
    half = ordered.shape[-1] // 2
    if ordered.shape[-1] % 2:
        return ordered[..., half]
    return (ordered[..., half - 1] + ordered[..., half]) / 2.0
