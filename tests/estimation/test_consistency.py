"""Filter consistency (NEES against the truth) and the truth's process noise."""

from __future__ import annotations

import numpy as np
import pytest

import ssa_marl
from ssa_marl.estimation.consistency import anees_bounds, nees
from ssa_marl.physics.propagators import two_body
from ssa_marl.policies import make_policy
from ssa_marl.scenario import load_scenario
from ssa_marl.sim.world import initial_world, transition


def greedy_anees(overrides: dict, episodes: int = 3, steps: int = 80) -> float:
    """ANEES over targets, steps and episodes of decentralised greedy on the corrected study."""
    scenario = load_scenario(
        "action_masking_study_corrected", {"horizon_steps": steps, **overrides}
    )
    values = []
    for seed in range(episodes):
        env = ssa_marl.parallel_env(scenario, catalogue_view=True)
        observations, infos = env.reset(seed=seed)
        policies = {agent: make_policy("greedy") for agent in env.agents}
        while env.agents:
            actions = {
                a: p.act(observations[a]["observation"], observations[a]["action_mask"], infos[a])
                for a, p in policies.items()
            }
            observations, _, _, _, infos = env.step(actions)
            values.append(nees(env.world.estimates, env.world.covariances, env.world.truth))
    return float(np.mean(values))


def test_a_filter_whose_truth_has_its_process_noise_is_consistent():
    """Truth perturbed by N(0, Q), full-state fixes, short gaps: ANEES within 25 % of 6; with
    an unperturbed truth the same filter is conservative (its Q is never realised)."""
    perturbed = greedy_anees({"truth.process_noise": True})
    assert abs(perturbed - 6) < 0.25 * 6
    assert greedy_anees({}) < 0.8 * perturbed


def test_nees_of_errors_drawn_from_p_is_chi_square_6():
    scenario = load_scenario("action_masking_study_corrected", {"targets.count": 4000})
    state = initial_world(scenario, np.random.default_rng(0))  # estimates sampled from N(x, P0)
    values = nees(state.estimates, state.covariances, state.truth)
    low, high = anees_bounds(values.size)
    assert low < values.mean() < high
    assert np.var(values) == pytest.approx(12, rel=0.1)  # chi-square(6): variance 2 n


def test_truth_process_noise_is_n_0_q_per_step():
    overrides = {"targets.count": 3000, "truth.process_noise": True, "horizon_steps": 2}
    scenario = load_scenario("action_masking_study_corrected", overrides)
    rng = np.random.default_rng(1)
    state = initial_world(scenario, rng)
    new, _ = transition(state, np.zeros(3, dtype=int), rng)
    residual = new.truth - two_body(state.truth, scenario.time_step_s)[0]
    q = np.array(scenario.filter.process_noise_diag)
    np.testing.assert_allclose(residual.var(axis=0), q, rtol=0.1)
    assert np.abs(residual.mean(axis=0) / np.sqrt(q)).max() < 0.1
    quiet = load_scenario(
        "action_masking_study_corrected", {**overrides, "truth.process_noise": False}
    )
    state = initial_world(quiet, np.random.default_rng(1))
    new, _ = transition(state, np.zeros(3, dtype=int), np.random.default_rng(2))
    np.testing.assert_array_equal(new.truth, two_body(state.truth, quiet.time_step_s)[0])


def test_anees_bounds_are_the_chi_square_quantiles():
    low, high = anees_bounds(1)
    assert (low, high) == pytest.approx((1.2373, 14.4494), abs=1e-4)  # chi2(6) 2.5 %, 97.5 %
    low, high = anees_bounds(10_000)
    assert low == pytest.approx(6 - 1.96 * np.sqrt(12 / 10_000), abs=2e-3)


def test_nees_is_undefined_where_p_is_singular():
    """The dissertation's R = 0: a measured target's P collapses to (nearly) zero."""
    scenario = load_scenario("action_masking_study", {"targets.count": 6})
    rng = np.random.default_rng(0)
    state = initial_world(scenario, rng)
    visible = np.flatnonzero(state.true_visibility[:, 0] > 0)
    target = int(visible[0]) if visible.size else 0
    state.bank.update(np.array([target]), state.truth[[target]], np.zeros((6, 6)))
    values = nees(state.estimates, state.covariances, state.truth)
    assert np.isnan(values[target]) and np.isfinite(np.delete(values, target)).all()
