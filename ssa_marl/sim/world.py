"""World state and transition: the only place simulation state changes.

A :class:`WorldState` holds everything needed to step the simulation: time, true states, the
shared UKF bank, custody, staleness, forecast tables and counters. :func:`transition` advances
it by one time step for a joint assignment of sensors to targets and returns the new state and
the :class:`StepEvents` that rewards and metrics are computed from.

Step order (time ``t`` to ``t + dt``):

1. every sensor with ``assignment[m] = n + 1`` attempts target ``n`` at time ``t``; the attempt
   fails (Eq. 5.30) if the target is *truly* not visible from that sensor (unless the scenario
   sets ``sensors.measurement_requires_visibility: false``, as the dissertation's Ch. 3 code);
2. each target with at least one successful attempt is measured: by full-state sites once,
   ``z = x_true + N(0, R)`` (several sensors on one target still give one measurement, Sec 3.2;
   the extra sensors are counted as duplicates); by a site with another measurement model
   (radar, optical: ``sensors.sites[i].measurement``) once per successful sensor;
3. the measured targets are updated in the UKF bank (non-linear models one sensor after another,
   in sensor order);
4. truth propagates (``truth.propagator``; with ``truth.process_noise`` then perturbed by
   N(0, Q)) and the bank predicts (``filter.dynamics``) to ``t + dt``; custody, visibility and
   (closed-loop) forecasts, made with the filter's dynamics, are refreshed there.

(The dissertation's code advances time and truth first and measures at ``t + dt``; see
``docs/design.md``.)

Custody (Eq. 5.1): ``tr(P_pos) < rho``. Sticky custody (the scenario's ``custody_sticky``;
unset, as its custody mask implies, Sec. 5.3.3) keeps a lost target lost for the episode.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from ssa_marl.errors import ActionError
from ssa_marl.estimation.ukf import UKFBank, information_gain_nats
from ssa_marl.physics.tle import ephemeris
from ssa_marl.scenario import Scenario, sample_initial_conditions
from ssa_marl.scenario.sampling import check_propagated, epoch_julian_date
from ssa_marl.sim.config import WorldConfig, sticky_custody  # noqa: F401 (re-exported)
from ssa_marl.types import agent_name


@dataclass(frozen=True)
class WorldState:
    """Everything needed to step the simulation (treat as immutable; :func:`transition` copies).

    In a batch of ``E`` episodes (:class:`ssa_marl.sim.batch.WorldBatch`) every ``[N, ...]`` array
    below is ``[E * N, ...]`` (episode ``e``'s targets at ``e * N .. (e + 1) * N - 1``) and the
    two counters are ``[E]`` arrays."""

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
    failed_observations: int  # attempts on truly non-visible targets so far
    duplicate_taskings: int  # extra sensors on an already-tasked target so far

    @property
    def num_targets(self) -> int:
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
        return self.step >= self.config.horizon_steps

    def windows_now(self) -> tuple[np.ndarray, np.ndarray]:
        """Forecast lookups at the current step: windows remaining ``[N]``, time to next ``[N]``."""
        k = min(self.step, self.config.horizon_steps)
        return self.windows_remaining[:, k], self.time_to_window_s[:, k]


@dataclass(frozen=True)
class StepEvents:
    """What happened in one :func:`transition` (arrays by sensor ``[M]`` or target ``[N]``)."""

    step: int  # index of the step taken (the state's step before the transition)
    time_s: float  # time of the measurements
    assignment: np.ndarray  # [M] int, 0 = null, n + 1 = target n
    active: np.ndarray  # [M] bool, sensor tasked a target
    failed: np.ndarray  # [M] bool, tasked target truly not visible (Eq. 5.30)
    duplicate: np.ndarray  # [M] bool, a lower-numbered sensor tasked the same target
    measured: np.ndarray  # [N] bool, target measured this step
    est_visibility: np.ndarray  # [N, M] what the sensors believed at time_s (Eq. 5.3)
    true_visibility: np.ndarray  # [N, M] truth at time_s
    prior_covariance: np.ndarray  # [N, 6, 6] P before the update (a priori of the step)
    posterior_covariance: np.ndarray  # [N, 6, 6] P after the update, before prediction
    information_gain_nats: np.ndarray  # [N] Eq. 5.23 term 0.5 ln(|P-| / |P+|); 0 if unmeasured
    degenerate_propagations: int  # true states or sigma points moved on a straight line


def trace_pos(P: np.ndarray) -> np.ndarray:
    """Trace of the positional block ``[..., 6, 6] -> [...]``."""
    return P[..., 0, 0] + P[..., 1, 1] + P[..., 2, 2]


def median(values: np.ndarray) -> np.ndarray:
    """``np.median`` over the last axis of finite values: the same values, from one sort
    (cheaper than numpy's partition at catalogue sizes)."""
    ordered = np.sort(values, axis=-1)
    half = ordered.shape[-1] // 2
    if ordered.shape[-1] % 2:
        return ordered[..., half]
    return (ordered[..., half - 1] + ordered[..., half]) / 2.0


def initial_world(scenario: Scenario, rng: np.random.Generator) -> WorldState:
    """Sample initial conditions from ``scenario`` with ``rng`` and build the step-0 state."""
    return dataclasses.replace(
        initial_worlds(scenario, [rng]), failed_observations=0, duplicate_taskings=0
    )


def initial_worlds(scenario: Scenario, rngs: Sequence[np.random.Generator]) -> WorldState:
    """The step-0 states of ``len(rngs)`` episodes, stacked as :mod:`ssa_marl.sim.batch` does
    (episode ``e`` sampled with ``rngs[e]``); filter, visibility and forecasts computed once
    for all. A batch's state: ``failed_observations`` and ``duplicate_taskings`` are ``[E]``
    arrays (:func:`initial_world` makes them a single world's ints)."""
    config = WorldConfig.from_scenario(scenario)
    ics = [sample_initial_conditions(scenario, rng) for rng in rngs]
    if scenario.truth.propagator == "sgp4":
        times = np.arange(config.horizon_steps + 1) * config.dt_s
        tables = []
        for ic in ics:
            table, errors = ephemeris(list(ic.catalogue), epoch_julian_date(scenario), times)
            check_propagated(ic.catalogue, errors, scenario.targets.tle_file)
            tables.append(table)
        config = dataclasses.replace(config, truth_ephemeris=np.concatenate(tables))
    truth = np.concatenate([ic.true_states for ic in ics])
    bank = UKFBank(
        np.concatenate([ic.estimates for ic in ics]),
        np.concatenate([ic.covariances for ic in ics]),
        config.Q,
        alpha=config.alpha,
        beta=config.beta,
        kappa=config.kappa,
        square_root=config.square_root,
        dynamics=config.filter_dynamics,
        kernels=config.filter_kernels,
    )
    count = truth.shape[0]
    est_vis, true_vis = _visibilities(config, bank.x, truth, 0.0)
    windows, time_to = config.forecast(bank.x, 0)
    return WorldState(
        config=config,
        step=0,
        time_s=0.0,
        truth=truth,
        bank=bank,
        est_visibility=est_vis,
        true_visibility=true_vis,
        prev_est_visibility=est_vis,
        prev_covariance_diag=np.diagonal(bank.P, axis1=1, axis2=2).copy(),
        custody=_custody(config, bank.P, np.ones(count, dtype=bool)),
        last_measurement_s=np.zeros(count),
        windows_remaining=windows,
        time_to_window_s=time_to,
        measurements=np.zeros(count, dtype=np.int64),
        failed_observations=np.zeros(len(rngs), dtype=np.int64),
        duplicate_taskings=np.zeros(len(rngs), dtype=np.int64),
    )


def _visibilities(
    cfg: WorldConfig, estimates: np.ndarray, truth: np.ndarray, time_s: float
) -> tuple[np.ndarray, np.ndarray]:
    """Visibility ``[N, M]`` of the estimated and of the true positions at ``time_s``, in one
    call (one Earth rotation, one site computation)."""
    both = cfg.visibility(np.concatenate([estimates[:, :3], truth[:, :3]]), time_s)
    return both[: truth.shape[0]], both[truth.shape[0] :]


def _custody(config: WorldConfig, P: np.ndarray, previous: np.ndarray) -> np.ndarray:
    if config.custody_threshold_km2 is None:
        return np.ones(P.shape[0], dtype=bool)
    now = trace_pos(P) < config.custody_threshold_km2
    return now & previous if config.custody_sticky else now


def _measure_by_site(
    cfg: WorldConfig,
    bank: UKFBank,
    state: WorldState,
    tasking: Tasking,
    rngs: Sequence[np.random.Generator],
) -> None:
    """Each successful sensor, in sensor order, measures its target with its own model and the
    bank fuses the measurements one after another (sequential updates). Full-state sensors on
    a target already measured in full this step add nothing (one measurement, Sec. 3.2). In a
    batch, episode by episode, each with its own random stream."""
    frames = cfg.site_frames(state.time_s)
    for e, rng in enumerate(rngs):
        full_done: set[int] = set()
        for m in np.flatnonzero(tasking.success[e]):
            n, model = int(tasking.target[e, m]), cfg.measurement_models[m]
            if model.linear:
                if n in full_done:
                    continue
                full_done.add(n)
                z = model.measure(state.truth[[n]], frames[m], rng)
                bank.update(np.array([n]), z, model.R)
            else:
                z = model.measure(state.truth[[n]], frames[m], rng)
                bank.update_nonlinear(np.array([n]), z, model, frames[m])


def action_problem(value: Any, num_targets: int) -> str | None:
    """What is wrong with one sensor's action ``value``, or ``None``: an action is an integer
    (a Python or numpy integer, or a float with an integral value; never a bool) in
    ``0..num_targets``."""
    if type(value) is int:  # the common case, checked cheaply
        ok = 0 <= value <= num_targets
    else:
        arr = np.asarray(value)
        ok = (
            arr.shape == ()
            and not isinstance(value, (bool, np.bool_))
            and (
                np.issubdtype(arr.dtype, np.integer)
                or (arr.dtype.kind == "f" and bool(np.isfinite(arr)) and float(arr) == int(arr))
            )
            and 0 <= int(arr) <= num_targets
        )
    if ok:
        return None
    return (
        f"action must be an integer in 0..{num_targets} (0 = null, n + 1 = target n), got {value!r}"
    )


def validate_assignment(
    assignment: Any, num_sensors: int, num_targets: int, episodes: int | None = None,
    lead: str = "episode",
) -> np.ndarray:  # fmt: skip
    """The one rule for actions, for the world, a batch and every environment.

    Args:
        assignment: ``[M]`` actions, one per sensor (``[E, M]`` given ``episodes``); 0 is the
            null action, ``n + 1`` target ``n``.
        num_sensors: ``M``.
        num_targets: ``N``.
        episodes: ``E`` for a batch, else ``None``.
        lead: what the message calls an entry of the batch axis (``"copy"`` for a vector env).

    Returns:
        An int64 copy of ``assignment``.

    Raises:
        ActionError: a wrong shape, or an entry that is not an integer in ``0..N`` (see
            :func:`action_problem`); the message names the sensor (``sensor_1``, or
            ``episode 2: sensor_1``).

    Example:
        >>> validate_assignment([0, 2.0, 12], 3, 12).tolist()
        [0, 2, 12]
        >>> validate_assignment([0, 13, 0], 3, 12)
        Traceback (most recent call last):
        ...
        ssa_marl.errors.ActionError: sensor_1: action must be an integer in 0..12 ... got 13
    """
    shape = (num_sensors,) if episodes is None else (episodes, num_sensors)
    if (  # the parallel env's common case: M Python ints in range, checked cheaply
        episodes is None
        and isinstance(assignment, list)
        and len(assignment) == num_sensors
        and all(type(v) is int and 0 <= v <= num_targets for v in assignment)
    ):
        return np.array(assignment, dtype=np.int64)
    # A list keeps its items as they are (numpy would turn [0, True] into [0, 1]).
    a = np.asarray(assignment, dtype=object if isinstance(assignment, list) else None)
    if a.shape != shape:
        raise ActionError(
            f"actions must have shape {shape} (one per sensor"
            f"{'' if episodes is None else f' of each {lead}'}), got {a.shape}"
        )
    if a.dtype.kind in "iu" and a.size and a.min() >= 0 and a.max() <= num_targets:
        return a.astype(np.int64)  # the common case: one vectorised check
    for index in np.ndindex(shape):
        value = a[index]
        problem = action_problem(value.item() if isinstance(value, np.generic) else value,
                                 num_targets)  # fmt: skip
        if problem is not None:
            where = agent_name(index[-1])
            if episodes is not None:
                where = f"{lead} {index[0]}: {where}"
            raise ActionError(f"{where}: {problem}")
    return a.astype(np.int64)


class Tasking(NamedTuple):
    """Stage 1 of a step: what the assignment does. Arrays by episode and sensor ``[E, M]``
    (``E = 1`` for a single world); targets are indices into the world's (stacked) catalogue."""

    assignment: np.ndarray  # [E, M] validated, 0 = null
    active: np.ndarray  # [E, M] sensor tasked a target
    target: np.ndarray  # [E, M] index of the tasked target in the stacked catalogue (-1: null)
    success: np.ndarray  # [E, M] the attempt yields a measurement
    failed: np.ndarray  # [E, M] tasked target truly not visible (Eq. 5.30)
    duplicate: np.ndarray  # [E, M] a lower-numbered sensor tasked the same target
    measured: np.ndarray  # [E * N] target measured this step
    measured_index: np.ndarray  # the measured targets' indices, ascending


@functools.cache
def _earlier(num_sensors: int) -> np.ndarray:
    """``[m, k]``: sensor ``k`` comes before sensor ``m`` in the list."""
    return np.tri(num_sensors, k=-1, dtype=bool)


def _tasking(state: WorldState, a: np.ndarray) -> Tasking:
    cfg = state.config
    episodes, num_sensors = a.shape
    count = state.num_targets // episodes  # per episode
    active = a > 0
    target = np.where(active, a - 1 + np.arange(0, episodes * count, count)[:, None], -1)
    rows, sensors = np.nonzero(active)
    truly_visible = np.zeros(a.shape, dtype=bool)
    # The dissertation's Ch. 3 code measures whatever is tasked, visible or not.
    truly_visible[rows, sensors] = (
        state.true_visibility[target[rows, sensors], sensors] > 0
        if cfg.measurement_requires_visibility
        else True
    )
    # Duplicate: an earlier sensor in the list already tasked this target.
    same = a[:, :, None] == a[:, None, :]  # [E, m, k]
    duplicate = active & (same & _earlier(num_sensors)).any(axis=2)
    success = active & truly_visible
    measured = np.zeros(state.num_targets, dtype=bool)
    measured[target[success]] = True
    return Tasking(a, active, target, success, active & ~truly_visible, duplicate, measured,
                   np.flatnonzero(measured))  # fmt: skip


def _measure_and_update(
    state: WorldState,
    tasking: Tasking,
    bank: UKFBank,
    rngs: Sequence[np.random.Generator],
) -> None:
    """Stages 2-3: measurements of the measured targets, fused into ``bank``."""
    cfg = state.config
    if not cfg.full_state_only:
        _measure_by_site(cfg, bank, state, tasking, rngs)
        return
    idx = tasking.measured_index  # one full-state measurement per target (Sec. 3.2)
    if not idx.size:
        return
    std = np.sqrt(np.diagonal(cfg.R))
    if len(rngs) == 1:
        noise = rngs[0].standard_normal((idx.size, 6)) * std
    else:  # each episode draws its own targets' noise, in target order, as a single world
        count = state.num_targets // len(rngs)
        per_episode = np.bincount(idx // count, minlength=len(rngs))
        noise = np.concatenate(
            [rng.standard_normal((k, 6)) * std for rng, k in zip(rngs, per_episode, strict=True)]
        )
    bank.update(idx, state.truth[idx] + noise, cfg.R)


def _propagate_truth(
    state: WorldState, rngs: Sequence[np.random.Generator]
) -> tuple[np.ndarray, np.ndarray]:
    """Stage 4 (truth): the true states at the next step and how many were degenerate
    (``[E * N]`` flags)."""
    cfg = state.config
    if cfg.truth_ephemeris is not None:
        truth, flags = cfg.truth_ephemeris[:, state.step + 1], np.zeros(state.num_targets, bool)
    else:
        truth, flags = cfg.truth_propagator(state.truth, cfg.dt_s)
    if cfg.truth_noise_std is not None:  # the truth follows the model the filter assumes
        count = state.num_targets // len(rngs)
        noise = np.concatenate([rng.standard_normal((count, 6)) for rng in rngs])
        truth = truth + noise * cfg.truth_noise_std
    return truth, flags


def _per_episode(values: np.ndarray, episodes: int) -> np.ndarray:
    """``[E * N]`` or ``[E, M]`` counts -> ``[E]`` sums."""
    return values.reshape(episodes, -1).sum(axis=1)


def _refresh(state: WorldState, tasking: Tasking, truth: np.ndarray, bank: UKFBank) -> WorldState:
    """Stage 5: the state at the next step (visibility, custody, forecasts, counters)."""
    cfg = state.config
    step = state.step + 1
    time_s = step * cfg.dt_s
    idx = tasking.measured_index
    last = state.last_measurement_s.copy()
    last[idx] = state.time_s
    windows, time_to = state.windows_remaining, state.time_to_window_s
    if cfg.closed_loop_forecast and step <= cfg.horizon_steps:
        windows, time_to = windows.copy(), time_to.copy()
        w_new, u_new = cfg.forecast(bank.x, step)
        windows[:, step:] = w_new[:, step:]
        time_to[:, step:] = u_new[:, step:]
    measurements = state.measurements.copy()
    measurements[idx] += 1
    episodes = tasking.assignment.shape[0]
    est_visibility, true_visibility = _visibilities(cfg, bank.x, truth, time_s)
    failed = _per_episode(tasking.failed, episodes)
    duplicate = _per_episode(tasking.duplicate, episodes)
    if np.ndim(state.failed_observations) == 0:  # a single world keeps Python ints
        failed, duplicate = int(failed[0]), int(duplicate[0])
    return WorldState(  # every field (dataclasses.replace costs more on this hot path)
        config=cfg,
        step=step,
        time_s=time_s,
        truth=truth,
        bank=bank,
        est_visibility=est_visibility,
        true_visibility=true_visibility,
        prev_est_visibility=state.est_visibility,
        prev_covariance_diag=np.diagonal(state.bank.P, axis1=1, axis2=2).copy(),
        custody=_custody(cfg, bank.P, state.custody),
        last_measurement_s=last,
        windows_remaining=windows,
        time_to_window_s=time_to,
        measurements=measurements,
        failed_observations=state.failed_observations + failed,
        duplicate_taskings=state.duplicate_taskings + duplicate,
    )


def step_world(
    state: WorldState, assignments: np.ndarray, rngs: Sequence[np.random.Generator]
) -> tuple[WorldState, StepEvents]:
    """One step of ``E = len(rngs)`` synchronous episodes stacked in ``state`` (targets of
    episode ``e`` at ``e * N .. (e + 1) * N - 1``) for validated ``assignments [E, M]``: the
    body of :func:`transition` and :func:`ssa_marl.sim.batch.transition_batch`. Events by sensor are
    ``[E, M]``, by target ``[E * N]``, ``degenerate_propagations`` ``[E]``."""
    cfg = state.config
    if state.done:
        raise ValueError(f"episode is over: step {state.step} of {cfg.horizon_steps}")
    episodes = len(rngs)
    tasking = _tasking(state, assignments)
    bank = state.bank.copy()
    prior = state.bank.P  # the input state is never modified: no copy needed
    _measure_and_update(state, tasking, bank, rngs)
    posterior = bank.P.copy()
    idx = tasking.measured_index
    gain = np.zeros(state.num_targets)
    if idx.size:
        gain[idx] = information_gain_nats(prior[idx], posterior[idx], bank.kernels)
    truth, truth_degenerate = _propagate_truth(state, rngs)
    degenerate_before = bank.degenerate_propagations.copy()
    bank.predict(cfg.dt_s)
    degenerate = truth_degenerate.astype(np.int64) + bank.degenerate_propagations
    events = StepEvents(
        step=state.step,
        time_s=state.time_s,
        assignment=tasking.assignment,
        active=tasking.active,
        failed=tasking.failed,
        duplicate=tasking.duplicate,
        measured=tasking.measured,
        est_visibility=state.est_visibility,
        true_visibility=state.true_visibility,
        prior_covariance=prior,
        posterior_covariance=posterior,
        information_gain_nats=gain,
        degenerate_propagations=_per_episode(degenerate - degenerate_before, episodes),
    )
    return _refresh(state, tasking, truth, bank), events


def transition(
    state: WorldState, assignment: np.ndarray, rng: np.random.Generator
) -> tuple[WorldState, StepEvents]:
    """Advance ``state`` by one step for ``assignment [M]`` (0 = null, n + 1 = target n).

    ``rng`` draws the measurement noise (then the truth's process noise, if any). Returns the
    new state (the input is not modified) and the step's events. The stages (module
    docstring): tasking, measurement and update, propagation of truth and estimates, refresh.
    """
    cfg = state.config
    a = validate_assignment(assignment, cfg.num_sensors, state.num_targets)
    new, events = step_world(state, a[None], [rng])
    return new, dataclasses.replace(
        events,
        assignment=a,
        active=events.active[0],
        failed=events.failed[0],
        duplicate=events.duplicate[0],
        degenerate_propagations=int(events.degenerate_propagations[0]),
    )
