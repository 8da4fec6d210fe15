"""The rollout planner: it never reads the truth, it follows its masks, its base policies match
the heuristics they stand for, and it improves on its base policy where the base wastes
sensors."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ssa_marl.envs.masks import action_mask, action_masks
from ssa_marl.envs.view import CatalogueView
from ssa_marl.experiments import run_episode
from ssa_marl.policies import CoordinatedGreedyPolicy, GreedyPolicy, PolicyError, make_policy
from ssa_marl.policies.planners import base_actions
from ssa_marl.scenario import load_scenario
from ssa_marl.sim.world import initial_world, transition

SMALL = {"targets.count": 12, "horizon_steps": 24}


def _decide(policy, world, scenario):
    masks = action_mask(world, scenario.masks).T  # [M, N + 1]
    return policy.act_joint(None, masks, {"view": CatalogueView.from_world(world)}), masks


def test_the_rollout_never_reads_the_truth():
    scenario = load_scenario("coordination_study", SMALL)
    world = initial_world(scenario, np.random.default_rng(0))
    for _ in range(3):
        world, _ = transition(world, np.arange(1, 10) % 12, np.random.default_rng(1))
    moved = dataclasses.replace(world, truth=world.truth + 300.0,
                                true_visibility=-world.true_visibility)  # fmt: skip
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
    masks = action_masks(world, scenario.masks, 1)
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
    scenario = load_scenario("environment_encoding_study_corrected",
                             {"targets.count": 20, "horizon_steps": 125})  # fmt: skip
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
