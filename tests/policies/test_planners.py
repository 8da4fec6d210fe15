"""The rollout planner: it never reads the truth, it follows its masks, its base policies match
the heuristics they stand for, and it improves on its base policy where the base wastes
sensors."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ssa_marl.envs.masks import allowed_actions, allowed_actions_batch
from ssa_marl.envs.view import CatalogueView
from ssa_marl.experiments import run_episode
from ssa_marl.policies import CoordinatedGreedyPolicy, GreedyPolicy, PolicyError, make_policy
from ssa_marl.policies.planners import base_actions
from ssa_marl.scenario import load_scenario
from ssa_marl.sim.state import trace_pos
from ssa_marl.sim.world import initial_world, transition

SMALL = {"targets.count": 12, "horizon_steps": 24}


def _decide(policy, world, scenario):
    masks = allowed_actions(world, scenario.masks).T  # [M, N + 1]
    return policy.act_joint(None, masks, {"view": CatalogueView.from_world(world)}), masks


def test_the_rollout_never_reads_the_truth():
    scenario = load_scenario("coordination_study", SMALL)
    world = initial_world(scenario, np.random.default_rng(0))
    for _ in range(3):
        world, _ = transition(world, np.arange(1, 10) % 12, np.random.default_rng(1))
    moved = dataclasses.replace(
        world, truth=world.truth + 300.0, true_visibility=-world.true_visibility
    )
    policy = make_policy("rollout")
    policy.check(scenario, "centralised")
    a, masks = _decide(policy, world, scenario)
    b, _ = _decide(policy, moved, scenario)
    assert np.array_equal(a, b)
    assert all(masks[m, a[m]] for m in range(len(a)))  # only allowed actions
    view = CatalogueView.from_world(world)
    assert np.array_equal(view.model.truth, world.estimates)  # the model's truth: the estimates
    assert view.model.config.truth_ephemeris is None and view == CatalogueView.from_world(moved)


@pytest.mark.parametrize(
    "base, heuristic", [("greedy", GreedyPolicy), ("coordinated_greedy", CoordinatedGreedyPolicy)]
)
def test_the_base_policies_are_the_heuristics_without_random_ties(base, heuristic):
    scenario = load_scenario("action_masking_study_corrected", {"targets.count": 30})
    world = initial_world(scenario, np.random.default_rng(2))
    for _ in range(40):
        world, _ = transition(world, np.array([1, 2, 3]), np.random.default_rng(3))
    masks = allowed_actions_batch(world, scenario.masks, 1)
    got = base_actions(world, masks, base)[0]
    view = {"view": CatalogueView.from_world(world)}
    policy = heuristic()
    policy.reset(seed=0)
    expected = policy.act_joint(None, masks[0].T, view)
    assert np.array_equal(got, expected)


def test_the_rollout_improves_on_greedy_where_greedy_doubles_up():
    scenario = load_scenario("coordination_study", SMALL)
    for seed in (1, 2):
        greedy, _ = run_episode(scenario, "greedy", "centralised", seed)
        rollout, _ = run_episode(scenario, "rollout?horizon=2&candidates=2", "centralised", seed)
        assert rollout["duplicate_tasking_fraction"] < 0.5 * greedy["duplicate_tasking_fraction"]
        assert rollout["mean_trace_pos_avg_km2"] < greedy["mean_trace_pos_avg_km2"]


def test_bad_rollout_arguments_and_the_decentralised_scheme_are_refused():
    with pytest.raises(PolicyError, match="horizon must be an integer >= 1, got 0"):
        make_policy("rollout?horizon=0")
    with pytest.raises(PolicyError, match="candidates must be an integer >= 1"):
        make_policy("rollout?candidates=two")
    scenario = load_scenario("coordination_study", SMALL)
    with pytest.raises(PolicyError, match="centralised only"):
        run_episode(scenario, "rollout", "decentralised", 0)
    with pytest.raises(PolicyError, match="objective must be one of trace, custody, got 'loss'"):
        make_policy("rollout?objective=loss")
    with pytest.raises(PolicyError, match="objective=custody needs a scenario that tracks"):
        run_episode(scenario, "rollout?objective=custody", "centralised", 0)


def test_the_custody_rollout_keeps_the_candidate_that_loses_fewest_targets():
    """objective=custody: every decision takes a candidate with the fewest targets out of
    custody at the end of its simulation, the summed mean trace deciding among those; the
    trace objective takes the lowest sum. (One sensor: its decision is the chosen candidate.)"""
    scenario = load_scenario(
        "environment_encoding_study_corrected", {"targets.count": 20, "horizon_steps": 125}
    )
    spread = 0
    for objective in ("custody", "trace"):
        policy = make_policy(f"rollout?horizon=60&candidates=20&objective={objective}")
        policy.check(scenario, "centralised")
        seen: list = []  # (candidates, their cost) of every decision

        def spy(model, first, cost=policy._cost, seen=seen):
            seen.append((first, cost(model, first)))
            return seen[-1][1]

        policy._cost = spy
        world = initial_world(scenario, np.random.default_rng(4))
        rng = np.random.default_rng(5)
        while world.step < 64:  # the first two passes
            before = len(seen)
            action, _ = _decide(policy, world, scenario)
            if len(seen) > before:  # a decision among candidates
                first, out = seen[-1]
                taken = int(np.flatnonzero((first == action).all(axis=1))[0])
                if objective == "trace":
                    assert out.shape == (len(first),) and out[taken] == out.min()
                else:
                    lost, trace = out
                    assert lost[taken] == lost.min()
                    assert trace[taken] == trace[lost == lost.min()].min()
                    spread += np.ptp(lost) > 0
            world, _ = transition(world, action, rng)
        assert len(seen) > 5
    assert spread > 0  # some decisions' candidates differ in the targets they lose


MASKING_SMALL = {"targets.count": 30, "horizon_steps": 60}


def _played(scenario, seed, steps):
    """A world of ``scenario`` after ``steps`` steps of greedy tasking."""
    world = initial_world(scenario, np.random.default_rng(seed))
    greedy = GreedyPolicy()
    rng = np.random.default_rng(seed + 1)
    for _ in range(steps):
        world, _ = transition(world, _decide(greedy, world, scenario)[0], rng)
    return world


def _endgame_ignores_the_truth(scenario, world, spec="endgame"):
    """``endgame``'s (``spec``'s) decision on ``world`` and on it with the truth moved: the
    same, allowed and distinct. Returns the masks and the policy."""
    moved = dataclasses.replace(
        world, truth=world.truth + 300.0, true_visibility=-world.true_visibility
    )
    decisions = []
    for state in (world, moved):
        policy = make_policy(spec)
        policy.check(scenario, "centralised")
        policy.reset(seed=0)
        decisions.append(_decide(policy, state, scenario))
    (a, masks), (b, _) = decisions
    assert np.array_equal(a, b)
    assert all(masks[m, a[m]] for m in range(len(a)))
    taken = a[a > 0]
    assert taken.size == np.unique(taken).size > 0  # conflict-free
    return masks, policy


def test_the_endgame_never_reads_the_truth_and_takes_distinct_allowed_targets():
    scenario = load_scenario("action_masking_study_corrected", MASKING_SMALL)
    world = _played(scenario, 0, 20)
    _endgame_ignores_the_truth(scenario, world)


def test_the_endgame_plan_gives_each_target_one_forecast_slot_and_fixes_only_help():
    """The plan's slots are distinct, forecast visible (or allowed now), and each planned fix
    lowers its target's final trace; a fix now lowers every final trace again, with a later
    planned fix or without (information never hurts a linear-Gaussian estimate)."""
    scenario = load_scenario("action_masking_study_corrected", MASKING_SMALL)
    world = _played(scenario, 1, 30)
    policy = make_policy("endgame")
    policy.reset(seed=0)
    model = CatalogueView.from_world(world).model
    masks = allowed_actions(world, scenario.masks).T
    plan = policy.plan(model, masks)
    planned = np.flatnonzero(plan.planned >= 0)
    assert planned.size > 10
    slots = plan.planned[planned] * 3 + plan.sensor[planned]
    assert np.unique(slots).size == planned.size  # one target per slot
    sight = plan.sightings_km
    now = plan.planned[planned] == 0
    assert (sight[planned[~now], plan.planned[planned[~now]], plan.sensor[planned[~now]]] > 0).all()
    assert masks[plan.sensor[planned[now]], planned[now] + 1].all()
    assert (plan.at_planned[planned] < plan.final[planned]).all()
    assert (plan.investment() > 0).all()
    later = planned[~now]
    assert plan.investment().shape == (3, 30)
    assert later.size and (plan.investment()[:, later] < plan.at_planned[later]).all()


def test_the_independent_slots_ablation_lets_targets_share_a_slot():
    """``slots=independent`` drops the one-target-per-slot constraint: targets share slots in
    its plan (never in the default's, above), its decisions still ignore the truth and take
    distinct allowed targets, and of two targets planned for one sensor now it takes the one
    whose fix lowers its final trace most."""
    scenario = load_scenario("action_masking_study_corrected", MASKING_SMALL)
    world = _played(scenario, 1, 30)
    masks, policy = _endgame_ignores_the_truth(scenario, world, "endgame?slots=independent")
    policy.reset(seed=0)
    plan = policy.plan(CatalogueView.from_world(world).model, masks)
    planned = np.flatnonzero(plan.planned >= 0)
    slots = plan.planned[planned] * 3 + plan.sensor[planned]
    assert np.unique(slots).size < planned.size
    two = dataclasses.replace(plan, planned=np.full(30, -1), sensor=np.full(30, -1))
    two.planned[[4, 9]], two.sensor[[4, 9]] = 0, 2
    two.at_planned[[4, 9]] = two.final[[4, 9]] - np.array([1.0, 2.0])  # 9's fix helps more
    assert two.actions_now(3).tolist() == [0, 0, 10]
    with pytest.raises(PolicyError, match="slots must be one of assignment, independent"):
        make_policy("endgame?slots=none")


def test_the_endgame_plans_radar_and_telescope_fixes_by_their_sensor():
    """On the public catalogue's network (radars and telescopes, with their constraints) a fix's
    value depends on the sensor that makes it (linearised at its geometry); the planned fixes
    and a fix now by any sensor still only lower the final traces; the decisions ignore the
    truth and take distinct allowed targets."""
    scenario = load_scenario("public_catalogue_study", {"targets.count": 20, "horizon_steps": 24})
    world = _played(scenario, 0, 4)
    masks, policy = _endgame_ignores_the_truth(scenario, world)
    policy.reset(seed=0)
    plan = policy.plan(CatalogueView.from_world(world).model, masks)
    planned = np.flatnonzero(plan.planned >= 0)
    assert plan.sensors_differ and planned.size > 5
    assert (plan.at_planned[planned] < plan.final[planned]).all()
    gain = plan.investment()  # [M, N]
    assert gain.shape == (17, 20) and (gain >= -1e-9 * plan.final).all()
    models = [type(m).__name__ for m in world.config.measurement_models]
    radar, telescope = models.index("RangeAzEl"), models.index("RaDec")
    assert not np.allclose(gain[radar], gain[telescope])


def test_the_endgame_ends_with_a_lower_mean_trace_than_assignment_and_greedy():
    """The full masking study's horizon with 40 targets (a paired episode; `endgame` ends 6.6 %
    below `assignment` there, and 9.4 % below greedy's median over the benchmark's 30 episodes
    of 100 targets)."""
    scenario = load_scenario("action_masking_study_corrected", {"targets.count": 40})
    final = {
        name: run_episode(scenario, name, "centralised", 0)[0]["mean_trace_pos_final_km2"]
        for name in ("greedy", "assignment", "endgame")
    }
    assert final["endgame"] < 0.97 * final["assignment"] < final["greedy"]


def test_bad_endgame_arguments_and_the_decentralised_scheme_are_refused():
    with pytest.raises(PolicyError, match="confidence must be a number > 0, got 0"):
        make_policy("endgame?confidence=0")
    with pytest.raises(PolicyError, match="fill must be one of auto, value, forecast, got 'best'"):
        make_policy("endgame?fill=best")
    with pytest.raises(PolicyError, match="centralised only"):
        run_episode(load_scenario("action_masking_study_corrected", MASKING_SMALL), "endgame",
                    "decentralised", 0)  # fmt: skip
    scenario = load_scenario("action_masking_study_corrected", MASKING_SMALL)
    world = initial_world(scenario, np.random.default_rng(0))
    blind = {"view": dataclasses.replace(CatalogueView.from_world(world), model=None)}
    masks = allowed_actions(world, scenario.masks).T
    for name in ("endgame", "rollout"):
        with pytest.raises(PolicyError, match=f"{name} looks ahead on the estimated world"):
            make_policy(name).act_joint(None, masks, blind)


def test_the_endgame_weighs_each_forecast_sighting_by_the_odds_it_holds():
    """A sighting k steps ahead with visibility margin m (km, margin x range) holds with
    probability Phi(m / sigma_k), sigma_k the target's position uncertainty then (here from the
    unscented filter itself, stepped ahead: the planner's linear model agrees to about 1 %); a
    sighting the forecast does not see has none."""
    from scipy.stats import norm

    scenario = load_scenario("action_masking_study_corrected", MASKING_SMALL)
    world = _played(scenario, 1, 30)
    policy = make_policy("endgame")
    policy.reset(seed=0)
    model = CatalogueView.from_world(world).model
    plan = policy.plan(model, allowed_actions(world, scenario.masks).T)
    steps = plan.odds.shape[1]
    bank = world.bank.copy()
    sigma = [np.sqrt(trace_pos(bank.P))]
    for _ in range(steps - 1):
        bank.predict(world.config.dt_s)
        sigma.append(np.sqrt(trace_pos(bank.P)))
    sigma_km = np.stack(sigma, axis=1)[:, :, None]  # [N, K, 1]
    ahead = plan.sightings_km[:, 1:] > 0
    expected = norm.cdf(plan.sightings_km[:, 1:] / sigma_km[:, 1:])
    assert ahead.sum() > 100 and (expected[ahead] < 0.99).sum() > 10  # some doubtful sightings
    np.testing.assert_allclose(plan.odds[:, 1:][ahead], expected[ahead], atol=0.01)
    assert (plan.odds[:, 1:][~ahead] == 0).all()
