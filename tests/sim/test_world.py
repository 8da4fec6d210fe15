"""World state and transition: step semantics, determinism, forecasts, custody."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import ssa_marl
from ssa_marl.estimation.ukf import information_gain_nats
from ssa_marl.scenario import load_scenario
from ssa_marl.sim.actions import validate_assignment
from ssa_marl.sim.config import WorldConfig
from ssa_marl.sim.forecast import (
    forecast_visibility,
    freeze,
    pass_structure,
    pass_tables,
    time_to_next_window_s,
    windows_remaining,
)
from ssa_marl.sim.state import median, trace_pos
from ssa_marl.sim.world import initial_world, transition
from tests.helpers.forecast import walk_pass

SMALL = {"targets.count": 12, "horizon_steps": 30}


def small_masking(**extra):
    return load_scenario("action_masking_study", {**SMALL, **extra})


def random_assignment(state, rng):
    """Each sensor picks a uniformly random action in 0..N (visible or not)."""
    return rng.integers(0, state.num_targets + 1, state.config.num_sensors)


def run_episode(scenario, seed: int, policy_seed: int = 99):
    rng = np.random.default_rng(seed)
    policy_rng = np.random.default_rng(policy_seed)
    state = initial_world(scenario, rng)
    trajectory = [state]
    events = []
    while not state.done:
        state, ev = transition(state, random_assignment(state, policy_rng), rng)
        trajectory.append(state)
        events.append(ev)
    return trajectory, events


@pytest.mark.parametrize("name", ["action_masking_study", "environment_encoding_study"])
def test_same_seed_gives_bit_identical_episode(name):
    scenario = load_scenario(
        name, {"horizon_steps": 40, "filter.measurement_noise_diag": [0.1] * 6}
    )
    a, ea = run_episode(scenario, seed=3)
    b, eb = run_episode(scenario, seed=3)
    assert len(a) == len(b) == 41
    for sa, sb in zip(a, b, strict=True):
        np.testing.assert_array_equal(sa.truth, sb.truth)
        np.testing.assert_array_equal(sa.bank.x, sb.bank.x)
        np.testing.assert_array_equal(sa.bank.P, sb.bank.P)
        np.testing.assert_array_equal(sa.custody, sb.custody)
    for x, y in zip(ea, eb, strict=True):
        np.testing.assert_array_equal(x.measured, y.measured)
        np.testing.assert_array_equal(x.information_gain_nats, y.information_gain_nats)
    c, _ = run_episode(scenario, seed=4)
    assert not np.array_equal(a[-1].bank.x, c[-1].bank.x)


def test_transition_does_not_modify_its_input():
    rng = np.random.default_rng(0)
    state = initial_world(small_masking(), rng)
    x, P, truth = state.bank.x.copy(), state.bank.P.copy(), state.truth.copy()
    visible = np.flatnonzero(state.true_visibility[:, 0] > 0)
    action = np.array([visible[0] + 1 if visible.size else 0, 0, 0])
    new, _ = transition(state, action, rng)
    np.testing.assert_array_equal(state.bank.x, x)
    np.testing.assert_array_equal(state.bank.P, P)
    np.testing.assert_array_equal(state.truth, truth)
    assert new.step == 1 and state.step == 0
    assert new.time_s == pytest.approx(100.0)


def find_state_with(predicate, scenario, tries=200):
    for seed in range(tries):
        state = initial_world(scenario, np.random.default_rng(seed))
        found = predicate(state)
        if found is not None:
            return state, found
    raise AssertionError("no initial state with the wanted geometry")


def test_successful_failed_and_duplicate_taskings():
    scenario = small_masking(**{"targets.count": 40, "filter.measurement_noise_diag": [0.01] * 6})

    def geometry(state):
        seen0 = np.flatnonzero(state.true_visibility[:, 0] > 0)
        unseen1 = np.flatnonzero(state.true_visibility[:, 1] <= 0)
        both = np.flatnonzero((state.true_visibility[:, 0] > 0) & (state.true_visibility[:, 2] > 0))
        if both.size and unseen1.size and seen0.size:
            return int(both[0]), int(unseen1[0])
        return None

    state, (shared, hidden) = find_state_with(geometry, scenario)
    rng = np.random.default_rng(1)
    action = np.array([shared + 1, hidden + 1, shared + 1])
    new, ev = transition(state, action, rng)
    assert ev.active.tolist() == [True, True, True]
    assert ev.failed.tolist() == [False, True, False]
    assert ev.duplicate.tolist() == [False, False, True]
    assert ev.measured.sum() == 1 and ev.measured[shared]
    assert new.failed_observations == 1 and new.duplicate_taskings == 1
    assert new.measurements[shared] == 1 and new.measurements.sum() == 1
    assert new.last_measurement_s[shared] == 0.0
    # Measured target: smaller posterior, positive information gain; others unchanged.
    assert trace_pos(ev.posterior_covariance[shared]) < trace_pos(ev.prior_covariance[shared])
    assert ev.information_gain_nats[shared] > 0
    others = np.arange(40) != shared
    assert (ev.information_gain_nats[others] == 0).all()
    np.testing.assert_array_equal(ev.posterior_covariance[others], ev.prior_covariance[others])


def test_every_later_sensor_on_a_target_is_a_duplicate_and_null_actions_never_are():
    state = initial_world(small_masking(), np.random.default_rng(2))
    rng = np.random.default_rng(3)
    for action, duplicate in (([5, 5, 5], [False, True, True]), ([0, 0, 5], [False] * 3),
                              ([0, 7, 7], [False, False, True]), ([7, 0, 7], [False, False, True]),
                              ([3, 4, 3], [False, False, True])):  # fmt: skip
        _, ev = transition(state, np.array(action), rng)
        assert ev.duplicate.tolist() == duplicate, action


def test_median_is_numpys():
    rng = np.random.default_rng(4)
    for shape in [(1,), (2,), (7,), (100,), (3, 10), (3, 11), (2, 4, 5)]:
        values = rng.lognormal(size=shape) * 1e3
        values.flat[0] = values.flat[-1]  # ties
        np.testing.assert_array_equal(median(values), np.median(values, axis=-1))


def test_information_gain_matches_determinants():
    rng = np.random.default_rng(2)
    A = rng.normal(size=(3, 6, 6))
    prior = A @ A.swapaxes(1, 2) + np.eye(6)
    posterior = prior / 4.0
    np.testing.assert_allclose(information_gain_nats(prior, posterior), 0.5 * 6 * np.log(4.0))
    assert information_gain_nats(prior[:1], np.zeros((1, 6, 6)))[0] == np.inf


def test_custody_is_monotone_and_follows_the_threshold():
    scenario = load_scenario("environment_encoding_study", {"horizon_steps": 120})
    trajectory, _ = run_episode(scenario, seed=5)
    rho = scenario.custody_threshold_km2
    previous = trajectory[0].custody
    for state in trajectory:
        assert not (state.custody & ~previous).any()  # never regained
        assert not (state.custody & (state.trace_pos_km2 >= rho)).any()
        previous = state.custody
    assert not trajectory[-1].custody.all()  # the study is designed to lose targets


def test_no_custody_tracking_means_all_in_custody():
    trajectory, _ = run_episode(small_masking(), seed=1)
    assert all(state.custody.all() for state in trajectory)


def algorithm_1_and_2(theta: np.ndarray, dt: float):
    """Literal loops of Algorithms 1 and 2 (counter reset per target)."""
    n, k = theta.shape
    W = np.zeros((n, k), dtype=int)
    U = np.zeros((n, k))
    for i in range(n):
        total, count = 0, np.inf
        for j in range(k - 1, -1, -1):
            total += theta[i, j]
            count = 0 if theta[i, j] else count + 1
            W[i, j] = total
            U[i, j] = count * dt
    return W, U


def test_forecast_tables_match_the_algorithms():
    theta = np.random.default_rng(3).uniform(size=(20, 50)) < 0.2
    theta[0] = False
    W, U = algorithm_1_and_2(theta, 100.0)
    np.testing.assert_array_equal(windows_remaining(theta), W)
    np.testing.assert_array_equal(time_to_next_window_s(theta, 100.0), U)
    assert np.isinf(time_to_next_window_s(theta, 100.0)[0]).all()


def test_open_loop_forecast_counts_future_visibility_of_the_estimate():
    scenario = small_masking(**{"filter.initial_estimate_error": "none"})
    trajectory, _ = run_episode(scenario, seed=6)
    state0 = trajectory[0]
    # With a perfect initial estimate and no measurement the estimate's visibility is the
    # truth's early on; the table at step 0 counts the visible steps ahead.
    visible_any = np.stack([(s.true_visibility > 0).any(axis=1) for s in trajectory[:5]], axis=1)
    table_diff = state0.windows_remaining[:, :5] - state0.windows_remaining[:, 1:6]
    np.testing.assert_array_equal(table_diff.astype(bool), visible_any)
    assert (np.diff(state0.windows_remaining, axis=1) <= 0).all()
    windows, time_to = trajectory[3].windows_now()
    np.testing.assert_array_equal(windows, state0.windows_remaining[:, 3])
    np.testing.assert_array_equal(time_to, state0.time_to_window_s[:, 3])


def test_closed_loop_forecast_recomputes_from_the_latest_estimate():
    closed = small_masking(forecast="closed_loop")
    trajectory, _ = run_episode(closed, seed=7)
    last = trajectory[10]
    w, u = last.config.forecast(last.bank.x, last.step)
    np.testing.assert_array_equal(last.windows_now()[0], w[:, last.step])
    np.testing.assert_array_equal(last.windows_now()[1], u[:, last.step])


def test_pass_tables_match_a_walk_of_every_step():
    rng = np.random.default_rng(8)
    theta = rng.uniform(size=(15, 41)) < 0.5
    theta[0], theta[1], theta[2, -6:] = False, True, True  # never, always, to the end
    W, U = windows_remaining(theta), time_to_next_window_s(theta, 60.0)
    run, gap = pass_tables(W, U, 40, 60.0)
    for n, k in itertools.product(range(15), range(41)):
        assert (run[n, k], gap[n, k]) == pytest.approx(walk_pass(theta[n], k, 40, 60.0)), (n, k)
    frozen = freeze(W, U)
    for k in (0, 17, 40):  # a step's structure, from the remembered tables and afresh
        np.testing.assert_array_equal(pass_structure(*frozen, k, 40, 60.0)[0], run[:, k])
        np.testing.assert_array_equal(pass_structure(W, U, k, 40, 60.0)[1], gap[:, k])


def test_pass_structure_remembers_only_read_only_forecasts_while_they_live():
    import gc

    from ssa_marl.sim.forecast import _pass_memo

    theta = np.random.default_rng(9).uniform(size=(6, 21)) < 0.4
    W, U = windows_remaining(theta), time_to_next_window_s(theta, 10.0)
    before = len(_pass_memo._tables)
    pass_structure(W.copy(), U.copy(), 3, 20, 10.0)  # writeable: computed, not kept
    assert len(_pass_memo._tables) == before
    frozen = freeze(W, U)
    assert not frozen[0].flags.writeable and frozen[0].base is None  # W was a reversed view
    with pytest.raises(ValueError, match="read-only"):
        frozen[0][0, 0] = 5
    view = frozen[0].view()
    view.flags.writeable = False
    first = pass_structure(view, frozen[1], 3, 20, 10.0)  # a view of them counts as them
    assert len(_pass_memo._tables) == before + 1
    np.testing.assert_array_equal(pass_structure(*frozen, 3, 20, 10.0)[0], first[0])
    assert len(_pass_memo._tables) == before + 1
    theta[:, 12:] = False  # no window after step 11: the gaps run to the end of the episode
    W, U = freeze(windows_remaining(theta), time_to_next_window_s(theta, 10.0))
    for dt in (10.0, 5.0):  # another time step: not the tables of the first
        expected = pass_tables(W.copy(), U.copy(), 20, dt)
        for k in (3, 15):
            np.testing.assert_array_equal(pass_structure(W, U, k, 20, dt)[1], expected[1][:, k])
    assert pass_structure(W, U, 15, 20, 5.0)[1].tolist() == [30.0] * 6
    del frozen, view, W, U
    gc.collect()
    assert len(_pass_memo._tables) == before  # gone with its arrays


@pytest.mark.parametrize("forecast", ["open_loop", "closed_loop"])
def test_the_worlds_forecasts_are_read_only_and_their_pass_structure_current(forecast):
    scenario = small_masking(forecast=forecast)
    trajectory, _ = run_episode(scenario, seed=4)
    cfg = scenario.horizon_steps, trajectory[0].config.dt_s
    for state in trajectory[::7]:
        assert not state.windows_remaining.flags.writeable
        assert not state.time_to_window_s.flags.writeable
        visible = state.windows_remaining > np.concatenate(
            [state.windows_remaining[:, 1:], np.zeros((12, 1), int)], axis=1
        )
        k = min(state.step, cfg[0])
        run, gap = pass_structure(state.windows_remaining, state.time_to_window_s, k, *cfg)
        for n in range(12):
            assert (run[n], gap[n]) == pytest.approx(walk_pass(visible[n], k, *cfg)), n
    same = trajectory[5].windows_remaining is trajectory[6].windows_remaining
    assert same == (forecast == "open_loop")  # closed loop: a new forecast every step


def test_assignment_validation():
    with pytest.raises(
        ValueError, match=r"sensor_1: action must be an integer in 0\.\.12 .*got 13"
    ):
        validate_assignment(np.array([0, 13, 0]), 3, 12)
    with pytest.raises(ValueError, match="shape"):
        validate_assignment(np.array([0, 1]), 3, 12)
    with pytest.raises(ValueError, match=r"sensor_0: action must be an integer .* got 0\.5$"):
        validate_assignment(np.array([0.5, 1, 0]), 3, 12)
    assert validate_assignment(np.array([0.0, 2.0, 12.0]), 3, 12).tolist() == [0, 2, 12]


def test_transition_after_the_horizon_is_an_error():
    trajectory, _ = run_episode(small_masking(horizon_steps=2), seed=0)
    with pytest.raises(ValueError, match="episode is over"):
        transition(trajectory[-1], np.zeros(3, dtype=int), np.random.default_rng(0))


def test_custody_stickiness_is_a_scenario_key_read_in_one_place():
    """``custody_sticky`` unset follows the custody mask; set, it decides alone, for the world
    stepped directly (``simulate``, scripts) and for the env alike."""
    free = load_scenario(
        "environment_encoding_study", {"horizon_steps": 120, "masks.custody": False}
    )
    assert free.custody_sticky is None and not WorldConfig.from_scenario(free).custody_sticky
    trajectory, _ = run_episode(free, seed=5)
    rho = free.custody_threshold_km2
    regained = 0
    for before, state in itertools.pairwise(trajectory):
        np.testing.assert_array_equal(state.custody, state.trace_pos_km2 < rho)
        regained += int((state.custody & ~before.custody).sum())
    assert regained > 0  # a lost target measured again is back in custody
    sticky = free.with_overrides({"custody_sticky": True})
    trajectory, _ = run_episode(sticky, seed=5)
    assert not any((b.custody & ~a.custody).any() for a, b in itertools.pairwise(trajectory))
    for scenario, expected in ((free, False), (sticky, True)):
        env = ssa_marl.parallel_env(scenario)
        env.reset(seed=0)
        assert env.world.config.custody_sticky is expected
    masked = load_scenario("environment_encoding_study")
    assert WorldConfig.from_scenario(masked).custody_sticky  # Sec. 5.3.3
    unstuck = masked.with_overrides({"custody_sticky": False})
    assert not WorldConfig.from_scenario(unstuck).custody_sticky


def test_truth_and_filter_propagators_are_chosen_apart():
    """``truth.propagator`` moves the truth, ``filter.dynamics`` the sigma points and the
    forecasts; a filter with the wrong model is possible, as in reality."""
    from ssa_marl.physics.propagators import j2, two_body

    base = {"targets.count": 8, "horizon_steps": 5}
    for truth_name, dynamics_name in (("j2", "two_body"), ("two_body", "j2"), ("j2", "j2")):
        scenario = load_scenario(
            "action_masking_study_corrected",
            {**base, "truth.propagator": truth_name, "filter.dynamics": dynamics_name},
        )
        truth_fn, dyn_fn = (j2 if n == "j2" else two_body for n in (truth_name, dynamics_name))
        state = initial_world(scenario, np.random.default_rng(0))
        assert state.bank.dynamics is state.config.filter_dynamics
        np.testing.assert_array_equal(
            state.bank.dynamics(state.truth, 100.0)[0], dyn_fn(state.truth, 100.0)[0]
        )
        assert (state.config.truth_propagator.name, state.bank.dynamics.name) == (
            truth_name,
            dynamics_name,
        )
        new, _ = transition(state, np.zeros(3, dtype=int), np.random.default_rng(1))
        np.testing.assert_array_equal(new.truth, truth_fn(state.truth, 100.0)[0])
        expected = state.bank.copy()
        expected.predict(100.0)
        np.testing.assert_array_equal(new.bank.x, expected.x)
        c = state.config
        visible = forecast_visibility(
            state.bank.x, 0, 5, 100.0, c.earth.visibility, c.filter_dynamics
        )
        np.testing.assert_array_equal(state.windows_remaining, windows_remaining(visible))
    default = load_scenario("action_masking_study")
    config = initial_world(default, np.random.default_rng(0)).config
    assert config.truth_propagator.name == config.filter_dynamics.name == "two_body"
    assert config.truth_noise_std is None
