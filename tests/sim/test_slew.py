"""Slewing: the geometry against spherical trigonometry, the rule at its boundary, tracking,
the null action, and the feature, the view and the heuristics agreeing with the world."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ssa_marl.errors import ScenarioError
from ssa_marl.physics.constraints import azimuth_elevation_rad, east_north
from ssa_marl.physics.slew import slew_time_s, turn_towards
from ssa_marl.policies.heuristics import ForecastGreedyPolicy, GreedyPolicy
from ssa_marl.scenario import load_scenario
from ssa_marl.sim.slew import ZENITH, slew_times_s
from ssa_marl.sim.world import initial_world, transition

ENCODING = "environment_encoding_study"  # one full-state site, every target visible at reset
DT = 100.0


def _enu(az, el):
    return np.stack([np.cos(el) * np.sin(az), np.cos(el) * np.cos(az), np.sin(el)], axis=-1)


def test_slew_time_is_the_great_circle_angle_of_spherical_trigonometry():
    rng = np.random.default_rng(0)
    az1, az2 = rng.uniform(0, 2 * np.pi, (2, 500))
    el1, el2 = rng.uniform(-0.2, np.pi / 2, (2, 500))
    # the spherical law of cosines, in the haversine form (accurate at small angles)
    hav = np.sin((el2 - el1) / 2) ** 2 + np.cos(el1) * np.cos(el2) * np.sin((az2 - az1) / 2) ** 2
    angle = 2 * np.arcsin(np.sqrt(hav))
    rate, settle = np.radians(1.5), 7.0
    got = slew_time_s(_enu(az1, el1), 3.0 * _enu(az2, el2), rate, settle)  # length is ignored
    np.testing.assert_allclose(got, angle / rate + settle, rtol=1e-10, atol=1e-9)


def test_turn_towards_moves_along_the_great_circle_by_the_allowed_angle():
    rng = np.random.default_rng(1)
    p = _enu(*rng.uniform(0, 1.5, (2, 200)))
    q = _enu(*rng.uniform(0, 1.5, (2, 200)))
    theta = np.arccos(np.clip(np.sum(p * q, axis=1), -1, 1))
    limit = rng.uniform(0, 1.0, 200)
    r = turn_towards(p, q, limit)
    np.testing.assert_allclose(np.linalg.norm(r, axis=1), 1.0, atol=1e-12)
    moved = np.minimum(limit, theta)
    np.testing.assert_allclose(np.arccos(np.clip(np.sum(p * r, axis=1), -1, 1)), moved, atol=1e-7)
    left = np.arccos(np.clip(np.sum(q * r, axis=1), -1, 1))
    np.testing.assert_allclose(left, theta - moved, atol=1e-7)  # on the arc from p to q
    np.testing.assert_allclose(np.einsum("ij,ij->i", np.cross(p, q), r), 0.0, atol=1e-12)
    # from exactly opposite, it turns up through the sky, never through the ground
    down = turn_towards(np.array([1.0, 0, 0]), np.array([-1.0, 0, 0]), np.pi / 2)
    np.testing.assert_allclose(down, ZENITH, atol=1e-12)


def _world(rate_deg_s, settle_s=10.0, count=4, horizon=5):
    scenario = load_scenario(ENCODING, {"targets.count": count, "horizon_steps": horizon,
                                        "sensors.sites[0].slew_rate_deg_s": rate_deg_s,
                                        "sensors.sites[0].settle_s": settle_s})  # fmt: skip
    return initial_world(scenario, np.random.default_rng(3))


def _angles_from_zenith(state):
    site, up = state.config.earth.sites_eci(state.time_s)
    _, _, elevation = azimuth_elevation_rad(site, up, state.bank.x[:, :3])
    return np.pi / 2 - elevation[:, 0]  # from the elevation: independent of the world's ENU


@pytest.mark.parametrize(
    "settle, fraction, slews",
    [(10.0, 1 + 1e-6, False), (10.0, 1 - 1e-6, True), (0.0, 1 + 1e-6, False), (0.0, 0.5, True)],
)
def test_a_sensor_measures_only_when_the_slew_and_settling_fit_in_the_step(settle, fraction, slews):
    def after_nulls(rate_deg):  # the targets start overhead: let them spread out
        state = _world(rate_deg, settle, count=8, horizon=12)
        for _ in range(3):
            state, _ = transition(state, np.array([0]), np.random.default_rng(0))
        return state

    probe = after_nulls(1.0)
    theta = np.where(probe.true_visibility[:, 0] > 0, _angles_from_zenith(probe), 0.0)
    n = int(np.argmax(theta))  # the visible target farthest from the zenith
    rate_deg = np.degrees(theta[n] / (DT - settle)) * fraction  # 1: exactly one step
    state = after_nulls(rate_deg)
    assert state.config.dt_s == DT and np.array_equal(state.pointing, [ZENITH])  # nulls hold it
    assert theta[n] > np.radians(30.0)
    new, events = transition(state, np.array([n + 1]), np.random.default_rng(0))
    assert events.slewing.tolist() == [slews]
    assert events.measured[n] == (not slews) and new.measurements[n] == (not slews)
    assert not events.failed.any()  # a slewing sensor attempts nothing: not a failure
    assert new.on_target.tolist() == [-1 if slews else n]
    turned = np.arccos(np.clip(new.pointing[0] @ ZENITH, -1, 1))
    # it turns as far as the step allows, up to the target's line of sight
    assert turned == pytest.approx(min(np.radians(rate_deg) * DT, theta[n]), rel=1e-6)


def test_a_sensor_on_its_target_tracks_it_without_slewing():
    state = _world(0.01, 50.0)  # 0.01 deg/s: any new target costs the step
    site, up = state.config.earth.sites_eci(0.0)
    east, north = east_north(up[0])
    line = state.bank.x[2, :3] - site[0]
    on_two = np.array([line @ east, line @ north, line @ up[0]])
    on_two /= np.linalg.norm(on_two)
    normal = np.cross(on_two, [1.0, 0.0, 0.0])
    off = turn_towards(on_two, normal, np.radians(20.0))  # 20 deg off the target
    tracking = dataclasses.replace(state, pointing=off[None], on_target=np.array([2]))
    _, events = transition(tracking, np.array([3]), np.random.default_rng(0))
    assert not events.slewing.any() and events.measured[2]
    free = dataclasses.replace(state, pointing=off[None], on_target=np.array([-1]))
    _, events = transition(free, np.array([3]), np.random.default_rng(0))
    assert events.slewing.all() and not events.measured.any()  # 20 deg / 0.01 deg/s + 50 s
    _, events = transition(tracking, np.array([2]), np.random.default_rng(0))  # another one
    assert events.slewing.all()


def test_the_null_action_holds_the_pointing_and_leaves_the_target():
    state = _world(0.5)
    state, _ = transition(state, np.array([1]), np.random.default_rng(0))
    held, on = state.pointing.copy(), state.on_target.copy()
    new, events = transition(state, np.array([0]), np.random.default_rng(1))
    assert np.array_equal(new.pointing, held) and new.on_target.tolist() == [-1]
    assert on.tolist() in ([0], [-1]) and not events.slewing.any()


def test_the_slew_time_feature_and_view_predict_the_world():
    state = _world(0.4, 20.0, count=8, horizon=8)
    rng = np.random.default_rng(5)
    outcomes = set()
    for _ in range(6):
        times = slew_times_s(state)[:, 0]
        for n in range(state.num_targets):  # every choice, from the same state
            _, events = transition(state, np.array([n + 1]), np.random.default_rng(0))
            assert bool(events.slewing[0]) == bool(times[n] > DT), n
            outcomes.add(bool(events.slewing[0]))
        state, _ = transition(state, np.array([rng.integers(0, 9)]), rng)
    assert outcomes == {True, False}  # both sides of the rule were exercised


def test_without_slew_limits_nothing_slews_and_pointing_stays():
    scenario = load_scenario(ENCODING, {"targets.count": 4, "horizon_steps": 3})
    state = initial_world(scenario, np.random.default_rng(0))
    assert state.config.slew is None
    assert not slew_times_s(state).any()
    for a in ([1], [2], [0]):
        state, events = transition(state, np.array(a), np.random.default_rng(0))
        assert not events.slewing.any()
    assert np.array_equal(state.pointing, [ZENITH]) and state.on_target.tolist() == [-1]


def test_a_settling_time_of_a_step_or_more_is_refused_with_the_field():
    with pytest.raises(ScenarioError, match=r"sensors\.sites\[0\]\.settle_s.*less than time_step"):
        load_scenario(ENCODING, {"sensors.sites[0].settle_s": 100.0})
    with pytest.raises(ScenarioError, match=r"sensors\.sites\[0\]\.slew_rate_deg_s"):
        load_scenario(ENCODING, {"sensors.sites[0].slew_rate_deg_s": 0.0})


@pytest.mark.parametrize("policy", [GreedyPolicy(), ForecastGreedyPolicy()])
def test_the_greedy_heuristics_take_a_target_they_can_measure_now(policy):
    from ssa_marl.envs.view import CatalogueView

    view = CatalogueView.from_world(_world(0.05, 10.0, count=8))
    score = view.trace_pos_km2 if isinstance(policy, GreedyPolicy) else policy.scores(view)
    first, second = np.argsort(score)[::-1][:2]
    times = np.zeros((8, 1))
    times[first] = DT + 1.0  # the best target costs a step of slewing
    mask = np.ones(9, bool)
    policy.reset(seed=0)
    slow = dataclasses.replace(view, slew_time_s=times)
    assert policy.act(None, mask, {"view": slow, "sensor": 0}) == second + 1
    far = dataclasses.replace(view, slew_time_s=np.full((8, 1), 1e4))  # nothing reachable
    assert policy.act(None, mask, {"view": far, "sensor": 0}) == first + 1  # starts the slew
    assert policy.act(None, mask, {"view": slow}) == first + 1  # no sensor named: as before


def test_the_env_reports_slewing_and_observes_the_slew_time():
    import ssa_marl

    overrides = {"targets.count": 6, "horizon_steps": 6, "sensors.sites[0].slew_rate_deg_s": 0.05,
                 "observation.features": ["covariance_trace", "slew_time"],
                 "observation.scale": "none", "observation.transform": "linear"}  # fmt: skip
    env = ssa_marl.parallel_env(ENCODING, overrides=overrides)
    observations, infos = env.reset(seed=0)
    assert infos["sensor_0"]["slewing"] is False
    seen = set()
    for step in range(6):
        times = slew_times_s(env.world)[:, 0]
        np.testing.assert_allclose(observations["sensor_0"]["observation"][6:], times, rtol=1e-6)
        observations, _, _, _, infos = env.step({"sensor_0": 1 + step % 2})
        assert infos["sensor_0"]["slewing"] == bool(env.last_events.slewing[0])
        seen.add(infos["sensor_0"]["slewing"])
    assert seen == {True, False}
