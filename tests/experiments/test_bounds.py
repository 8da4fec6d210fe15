"""The custody upper bound (ssa_marl.experiments.bounds): never below what a policy reaches,
equal to an exhaustive search's optimum where one is affordable, and built from the world the
environments start from."""

import itertools

import numpy as np
import pytest
from gymnasium.utils import seeding

from ssa_marl.envs import parallel_env
from ssa_marl.errors import ExperimentError
from ssa_marl.experiments.bounds import custody_upper_bound, first_fix_slots
from ssa_marl.experiments.episodes import run_episode
from ssa_marl.experiments.tasks import TASKS
from ssa_marl.scenario import load_scenario
from ssa_marl.sim.world import initial_worlds, step_world

STUDY = "environment_encoding_study_corrected"


def short_pass(targets: int, horizon: int = 30, threshold: float = 100.0):
    """One sensor, co-located targets: in view at steps 0-3 and again from step 57; with a
    custody threshold of 100 km^2 an unmeasured target is lost after 8 to 30 steps, a measured
    one keeps custody for longer than 30."""
    return load_scenario(STUDY, {"targets.count": targets, "horizon_steps": horizon,
                                 "custody_threshold_km2": threshold})  # fmt: skip


def exhaustive_best(scenario, seed: int, steps: list[int]) -> float:
    """The best final custody fraction over every action sequence on ``steps`` (idle
    elsewhere), all simulated at once in one batch of worlds."""
    count, horizon = scenario.targets.count, scenario.horizon_steps
    sequences = np.array(list(itertools.product(range(count + 1), repeat=len(steps))))
    rngs = [seeding.np_random(seed)[0] for _ in sequences]
    state = initial_worlds(scenario, rngs)
    for k in range(horizon):
        actions = np.zeros((len(sequences), 1), dtype=np.int64)
        if k in steps:
            actions[:, 0] = sequences[:, steps.index(k)]
        state, _ = step_world(state, actions, rngs)
    return float(state.custody.reshape(len(sequences), count).mean(axis=1).max())


def test_the_bound_is_the_optimum_of_an_exhaustive_search():
    # 6 targets, 4 steps in view: 7^4 = 2,401 action sequences; the best keeps 4 targets
    scenario = short_pass(6)
    usable, kept = first_fix_slots(scenario, seed=0)
    steps = np.flatnonzero(usable.any(axis=(0, 2))).tolist()
    assert steps == [0, 1, 2, 3] and not kept.any()
    bound = custody_upper_bound(scenario, seed=0)
    assert (bound.kept_unmeasured, bound.first_fixes, bound.slots) == (0, 4, 4)
    assert bound.fraction == exhaustive_best(scenario, 0, steps) == 4 / 6


def test_lost_targets_have_no_slots_in_later_passes():
    # a second pass from step 57: every unmeasured target is lost by then (at 200 km^2; a
    # measured one is not), so its slots are not first fixes and the bound stays at the first
    # pass's 4, which greedy reaches
    scenario = short_pass(6, horizon=70, threshold=200.0)
    usable, kept = first_fix_slots(scenario, seed=0)
    assert usable[:, 57:].sum() == 0 and not kept.any()
    bound = custody_upper_bound(scenario, seed=0)
    assert bound.first_fixes == 4
    greedy, _ = run_episode(scenario, "greedy", "decentralised", seed=0)
    assert greedy["custody_fraction_final"] == bound.fraction


@pytest.mark.parametrize("policy,scheme", [("greedy", "decentralised"),
                                           ("random", "decentralised"),
                                           ("forecast_greedy", "centralised"),
                                           ("endgame", "centralised")])  # fmt: skip
def test_no_policy_beats_the_bound(policy, scheme):
    scenario = load_scenario(STUDY, {"targets.count": 16, "horizon_steps": 120})
    for seed in range(2):  # bounds of 14 and 12 targets of 16
        metrics, _ = run_episode(scenario, policy, scheme, seed=seed)
        bound = custody_upper_bound(scenario, seed).fraction
        assert bound < 1 and metrics["custody_fraction_final"] <= bound


def test_targets_that_keep_custody_unmeasured_need_no_slot():
    scenario = short_pass(5, threshold=1e9)  # never lost
    bound = custody_upper_bound(scenario, seed=0)
    assert (bound.kept_unmeasured, bound.first_fixes, bound.fraction) == (5, 0, 1.0)


def test_the_slots_come_from_the_world_the_environment_starts_from():
    scenario = short_pass(4)
    env = parallel_env(scenario)
    env.reset(seed=7)
    usable, _ = first_fix_slots(scenario, seed=7)
    world = env.world
    expected = (world.est_visibility > 0) & (world.true_visibility > 0) & world.custody[:, None]
    np.testing.assert_array_equal(usable[:, 0], expected)


def test_without_sticky_custody_a_lost_target_can_still_be_fixed():
    sticky = first_fix_slots(short_pass(4, horizon=70), seed=0)[0]
    scenario = load_scenario(STUDY, {"targets.count": 4, "horizon_steps": 70,
                                     "custody_threshold_km2": 100, "custody_sticky": False,
                                     "masks.custody": False})  # fmt: skip
    loose = first_fix_slots(scenario, seed=0)[0]
    assert sticky[:, 57:].sum() == 0 and loose[:, 57:].sum() > 0
    assert (loose >= sticky).all()


def test_a_scenario_without_custody_is_refused():
    scenario = load_scenario("action_masking_study_corrected", {"targets.count": 3})
    with pytest.raises(ExperimentError, match="custody_threshold_km2"):
        custody_upper_bound(scenario, seed=0)


def test_greedy_reaches_the_bound_on_the_custody_task():
    # docs/benchmark.md's finding (30 of 30 episodes there), on the task's first episodes
    task = TASKS["custody-v1"]
    scenario = task.load()
    for k in range(2):
        metrics, _ = run_episode(scenario, "greedy", "decentralised", seed=task.seed + k)
        bound = custody_upper_bound(scenario, task.seed + k)
        assert bound.first_fixes > 0
        assert metrics["custody_fraction_final"] == bound.fraction < 1
