"""World state and transition: the only place simulation state changes.

A :class:`WorldState` holds everything needed to step the simulation: time, true states, the
shared UKF bank, custody, staleness, forecast tables and counters. :func:`transition` advances
it by one time step for a joint assignment of sensors to targets and returns the new state and
the :class:`StepEvents` that rewards and metrics are computed from.

Step order (time ``t`` to ``t + dt``):

1. every sensor with ``assignment[m] = n + 1`` attempts target ``n`` at time ``t``; the attempt
   fails (Eq. 5.30, a failed observation) if the target is *truly* not visible from that sensor
   (unless the scenario sets ``sensors.measurement_requires_visibility: false``, as the
   dissertation's Chapter 3 code, which measures whatever is tasked); a sensor that must
   slew to a new target for longer than the step (a site's ``slew_rate_deg_s`` and
   ``settle_s``) is *slewing* instead and attempts nothing (:mod:`ssa_marl.sim.slew`);
2. each target with at least one successful attempt is measured: by full-state sites once,
   ``z = x_true + N(0, R)`` (several sensors on one target still give one measurement, as in
   Sec. 3.2's measurement model; the extra sensors are counted as duplicates); by a site with
   another measurement model
   (radar, optical: ``sensors.sites[i].measurement``) once per successful sensor;
3. the measured targets are updated in the UKF bank (non-linear models one sensor after another,
   in sensor order);
4. truth propagates (``truth.propagator``; with ``truth.process_noise`` then perturbed by
   N(0, Q)) and the bank predicts (``filter.dynamics``) to ``t + dt``; custody, visibility and
   (closed-loop) forecasts, made with the filter's dynamics, are refreshed there.

(The dissertation's code advances time and truth first and measures at ``t + dt``; see
``docs/design.md``.)

Custody (Eq. 5.1): a target is in custody while the trace of its positional covariance is
below the threshold, ``tr(P_pos) < rho`` (``custody_threshold_km2``). Sticky custody (the
scenario's ``custody_sticky``; unset, whether its custody mask is on, as Sec. 5.3.3's custody
mask implies) keeps a lost target lost for the episode.

Example:
    >>> import numpy as np
    >>> from ssa_marl.scenario import load_scenario
    >>> scenario = load_scenario("environment_encoding_study", {"targets.count": 4})
    >>> state = initial_world(scenario, np.random.default_rng(0))
    >>> state, events = transition(state, np.array([1]), np.random.default_rng(1))
    >>> state.step, events.measured.tolist()
    (1, [True, False, False, False])
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from ssa_marl._compat import moved_names
from ssa_marl.estimation.ukf import UKFBank, information_gain_nats
from ssa_marl.physics.tle import ephemeris
from ssa_marl.scenario import Scenario, sample_initial_conditions
from ssa_marl.scenario.sampling import check_propagated, scenario_epoch_jd
from ssa_marl.sim.actions import duplicate_taskings, validate_assignment
from ssa_marl.sim.config import WorldConfig
from ssa_marl.sim.forecast import freeze
from ssa_marl.sim.slew import Slews, initial_pointing, plan_slews
from ssa_marl.sim.state import StepEvents, WorldState, trace_pos
from ssa_marl.types import IntArray

if not TYPE_CHECKING:  # the names of 0.5 that live elsewhere now (deprecated; not typed)
    __getattr__ = moved_names(__name__)


def initial_world(scenario: Scenario, rng: np.random.Generator) -> WorldState:
    """A new episode's world at step 0.

    Samples the targets' true states and initial estimates from the scenario, starts the
    filters there and computes the visibility, custody and forecast tables.

    Args:
        scenario: the validated :class:`~ssa_marl.scenario.Scenario`.
        rng: the episode's random stream: it draws the initial conditions here and, passed
            to every :func:`transition`, the noise of the episode.

    Returns:
        The :class:`WorldState` at step 0 (counters 0).

    Raises:
        TypeError: ``rng`` is not a ``numpy.random.Generator``.
        ValueError: SGP4 cannot propagate a target of the scenario's TLE catalogue.

    Example:
        >>> import numpy as np
        >>> from ssa_marl.scenario import load_scenario
        >>> scenario = load_scenario("environment_encoding_study", {"targets.count": 4})
        >>> state = initial_world(scenario, np.random.default_rng(0))
        >>> state.step, state.truth.shape, state.covariances.shape, state.est_visibility.shape
        (0, (4, 6), (4, 6, 6), (4, 1))
        >>> state.failed_observations, bool(state.custody.all())
        (0, True)
    """
    world = initial_worlds(scenario, [rng])
    return dataclasses.replace(
        world,
        failed_observations=0,
        duplicate_taskings=0,
        pointing=world.pointing[0],
        on_target=world.on_target[0],
    )


def initial_worlds(scenario: Scenario, rngs: Sequence[np.random.Generator]) -> WorldState:
    """The step-0 states of ``E = len(rngs)`` new episodes, stacked into one state as
    :mod:`ssa_marl.sim.batch` does; the filters, visibility and forecasts are computed once
    for all of them.

    Args:
        scenario: the validated :class:`~ssa_marl.scenario.Scenario`.
        rngs: one random stream per episode; episode ``e`` is sampled with ``rngs[e]``, in
            the order :func:`initial_world` draws.

    Returns:
        A batch's :class:`WorldState`: per-target arrays ``[E * N, ...]`` (episode ``e``'s
        targets at ``e * N .. (e + 1) * N - 1``), ``failed_observations`` and
        ``duplicate_taskings`` ``[E]`` arrays (:func:`initial_world` makes them a single
        world's ints).

    Raises:
        TypeError: an item of ``rngs`` is not a ``numpy.random.Generator``.
        ValueError: SGP4 cannot propagate a target of the scenario's TLE catalogue.

    Example:
        >>> import numpy as np
        >>> from ssa_marl.scenario import load_scenario
        >>> scenario = load_scenario("environment_encoding_study", {"targets.count": 4})
        >>> state = initial_worlds(scenario, [np.random.default_rng(s) for s in (0, 1)])
        >>> state.truth.shape, state.failed_observations.tolist()
        ((8, 6), [0, 0])
    """
    config = WorldConfig.from_scenario(scenario)
    ics = [sample_initial_conditions(scenario, rng) for rng in rngs]
    if scenario.truth.propagator == "sgp4":
        times = np.arange(config.horizon_steps + 1) * config.dt_s
        tables = []
        tle_file = scenario.targets.tle_file
        assert tle_file is not None  # the scenario schema requires it with sgp4 truth
        for ic in ics:
            table, errors = ephemeris(list(ic.catalogue), scenario_epoch_jd(scenario), times)
            check_propagated(ic.catalogue, errors, tle_file)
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
    pointing, on_target = initial_pointing(len(rngs), config.num_sensors)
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
        pointing=pointing,
        on_target=on_target,
    )


def _visibilities(
    cfg: WorldConfig, estimates: np.ndarray, truth: np.ndarray, time_s: float
) -> tuple[np.ndarray, np.ndarray]:
    """Visibility ``[N, M]`` of the estimated and of the true positions at ``time_s``, in one
    call (one Earth rotation, one site computation)."""
    both = cfg.visibility(np.concatenate([estimates[:, :3], truth[:, :3]]), time_s)
    return both[: truth.shape[0]], both[truth.shape[0] :]


def _custody(config: WorldConfig, P: np.ndarray, previous: np.ndarray) -> np.ndarray:
    """``[N]`` custody (Eq. 5.1, ``tr(P_pos) < rho``) of covariances ``P``; sticky custody
    also needs the ``previous`` custody; all ``True`` when custody is not tracked."""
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
    a target already measured in full this step add nothing (one measurement per target, as
    Sec. 3.2's model). In a batch, episode by episode, each with its own random stream."""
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


class Tasking(NamedTuple):
    """Stage 1 of a step: what the assignment does (who attempts which target, which attempts
    succeed, fail or duplicate another). Arrays by episode and sensor ``[E, M]`` (``E = 1`` for
    a single world); targets are indices into the world's (stacked) catalogue."""

    assignment: np.ndarray  # [E, M] validated, 0 = null
    active: np.ndarray  # [E, M] sensor tasked a target
    target: np.ndarray  # [E, M] index of the tasked target in the stacked catalogue (-1: null)
    success: np.ndarray  # [E, M] the attempt yields a measurement
    failed: np.ndarray  # [E, M] tasked target truly not visible (Eq. 5.30)
    duplicate: np.ndarray  # [E, M] a lower-numbered sensor tasked the same target
    measured: np.ndarray  # [E * N] target measured this step
    measured_index: np.ndarray  # the measured targets' indices, ascending
    slews: Slews | None  # the sensors' slews (None: no site has slew limits)


def _tasking(state: WorldState, a: np.ndarray) -> Tasking:
    cfg = state.config
    episodes = a.shape[0]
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
    duplicate = duplicate_taskings(a)  # an earlier sensor in the list tasked this target
    slews = None if cfg.slew is None else plan_slews(state, a)
    attempting = active if slews is None else active & ~slews.slewing  # slewing: no attempt
    success = attempting & truly_visible
    measured = np.zeros(state.num_targets, dtype=bool)
    measured[target[success]] = True
    return Tasking(a, active, target, success, attempting & ~truly_visible, duplicate, measured,
                   np.flatnonzero(measured), slews)  # fmt: skip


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
        assert cfg.truth_propagator is not None  # None only for an SGP4 (ephemeris) truth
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
        windows, time_to = freeze(windows, time_to)
    measurements = state.measurements.copy()
    measurements[idx] += 1
    episodes = tasking.assignment.shape[0]
    est_visibility, true_visibility = _visibilities(cfg, bank.x, truth, time_s)
    failed_e = _per_episode(tasking.failed, episodes)
    duplicate_e = _per_episode(tasking.duplicate, episodes)
    failed: int | IntArray = failed_e
    duplicate: int | IntArray = duplicate_e
    if np.ndim(state.failed_observations) == 0:  # a single world keeps Python ints
        failed, duplicate = int(failed_e[0]), int(duplicate_e[0])
    pointing, on_target = state.pointing, state.on_target
    if tasking.slews is not None:  # a single world's [M, ...], a batch's [E, M, ...]
        pointing = tasking.slews.pointing.reshape(pointing.shape)
        on_target = tasking.slews.on_target.reshape(on_target.shape)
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
        pointing=pointing,
        on_target=on_target,
    )


def step_world(
    state: WorldState, assignments: np.ndarray, rngs: Sequence[np.random.Generator]
) -> tuple[WorldState, StepEvents]:
    """One step of ``E = len(rngs)`` synchronous episodes stacked in one state: the body of
    :func:`transition` and :func:`ssa_marl.sim.batch.transition_batch`, which validate the
    actions first.

    Args:
        state: the stacked state (targets of episode ``e`` at ``e * N .. (e + 1) * N - 1``;
            a single world for ``E = 1``); it is not modified.
        assignments: ``[E, M]`` int64 actions already validated (:func:`validate_assignment`):
            0 the null action, ``n + 1`` the episode's target ``n``.
        rngs: one random stream per episode (measurement noise, then truth process noise).

    Returns:
        ``(new_state, events)``: the state one step later and the :class:`StepEvents`, with
        arrays by sensor ``[E, M]``, by target ``[E * N, ...]`` and
        ``degenerate_propagations`` ``[E]``.

    Raises:
        ValueError: the episodes are over (``state.done``).

    Example:
        >>> import numpy as np
        >>> from ssa_marl.scenario import load_scenario
        >>> scenario = load_scenario("environment_encoding_study", {"targets.count": 4})
        >>> rngs = [np.random.default_rng(s) for s in (0, 1)]
        >>> state = initial_worlds(scenario, rngs)
        >>> new, events = step_world(state, np.array([[1], [0]]), rngs)
        >>> new.step, events.assignment.shape, events.measured.astype(int).tolist()
        (1, (2, 1), [1, 0, 0, 0, 0, 0, 0, 0])
    """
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
        slewing=np.zeros_like(tasking.active) if tasking.slews is None else tasking.slews.slewing,
        measured=tasking.measured,
        est_visibility=state.est_visibility,
        true_visibility=state.true_visibility,
        prior_covariance=prior,
        posterior_covariance=posterior,
        information_gain_nats=gain,
        degenerate_propagations=_per_episode(degenerate - degenerate_before, episodes),
    )
    return _refresh(state, tasking, truth, bank), events


def estimated_world(state: WorldState) -> WorldState:
    """The world as a tasker can know it: the same state with the truth replaced by the
    estimates (its visibility by theirs) and moved with the filter's dynamics, without process
    noise: what a planner may simulate ahead (never the truth).

    Args:
        state: the world now (a single world or a batch's stacked state).

    Returns:
        A :class:`WorldState` whose ``truth`` is ``bank.x`` and ``true_visibility`` is
        ``est_visibility``, with a configuration that propagates that truth with
        ``filter.dynamics`` (no SGP4 ephemeris, no truth noise); the filter bank is shared
        (:func:`transition` never changes its input).

    Example:
        >>> import numpy as np
        >>> from ssa_marl.scenario import load_scenario
        >>> scenario = load_scenario("tle_catalogue_study", {"targets.count": 3})
        >>> world = initial_world(scenario, np.random.default_rng(0))
        >>> model = estimated_world(world)
        >>> bool((model.truth == world.estimates).all()), model.config.truth_ephemeris is None
        (True, True)
    """
    cfg = state.config
    model_cfg = dataclasses.replace(
        cfg, truth_ephemeris=None, truth_propagator=cfg.filter_dynamics, truth_noise_std=None
    )
    return dataclasses.replace(
        state, config=model_cfg, truth=state.bank.x.copy(), true_visibility=state.est_visibility
    )


def transition(
    state: WorldState, assignment: np.ndarray, rng: np.random.Generator
) -> tuple[WorldState, StepEvents]:
    """Advance a world by one time step for a joint assignment of sensors to targets.

    The stages: each tasked sensor attempts its target (failing if the target is truly not
    visible from it), the measured targets are updated in the filter bank, the truth and the
    estimates are propagated to ``t + dt``, and visibility, custody and the (closed-loop)
    forecasts are refreshed there (the module's step order gives the details).

    Args:
        state: the world now; it is not modified.
        assignment: ``[M]`` one action per sensor: 0 the null action, ``n + 1`` target ``n``
            (integers, or floats with integral values).
        rng: the episode's random stream: it draws the measurement noise (then the truth's
            process noise, if any).

    Returns:
        ``(new_state, events)``: the :class:`WorldState` one step later and the step's
        :class:`StepEvents` (arrays by sensor ``[M]``, by target ``[N]``).

    Raises:
        ActionError: ``assignment`` is not one integer in ``0..N`` per sensor.
        ValueError: the episode is over (``state.done``).

    Example:
        >>> import numpy as np
        >>> from ssa_marl.scenario import load_scenario
        >>> scenario = load_scenario("environment_encoding_study", {"targets.count": 4})
        >>> state = initial_world(scenario, np.random.default_rng(0))
        >>> new, events = transition(state, np.array([1]), np.random.default_rng(1))
        >>> new.step, new.time_s, events.assignment.tolist(), new.measurements.tolist()
        (1, 100.0, [1], [1, 0, 0, 0])
        >>> gain = events.information_gain_nats  # only the measured target gained
        >>> bool(gain[0] > 0), gain[1:].tolist(), state.step  # the input is unchanged
        (True, [0.0, 0.0, 0.0], 0)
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
        slewing=events.slewing[0],
        degenerate_propagations=int(np.asarray(events.degenerate_propagations)[0]),
    )
