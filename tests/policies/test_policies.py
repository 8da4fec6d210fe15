"""Tasking policies: definitions (Eq. 3.11, 3.12), coordination oracle, registry, ranking."""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest

import ssa_marl
from ssa_marl.experiments import run_episode
from ssa_marl.policies import (
    POLICIES,
    AssignmentPolicy,
    CatalogueView,
    CoordinatedGreedyPolicy,
    ForecastGreedyPolicy,
    GreedyPolicy,
    NullPolicy,
    PolicyError,
    RandomPolicy,
    make_policy,
)
from ssa_marl.policies.registry import parse_spec
from ssa_marl.scenario import load_scenario
from ssa_marl.sim.world import initial_world


def view(trace, visibility=None, windows=None, time_to=None, step=0, horizon=10, dt=100.0):
    trace = np.asarray(trace, dtype=float)
    n = trace.size
    vis = np.ones((n, 1)) if visibility is None else np.asarray(visibility, dtype=float)
    windows = np.zeros((n, horizon + 1), int) if windows is None else np.asarray(windows)
    time_to = np.full((n, horizon + 1), np.inf) if time_to is None else np.asarray(time_to)
    return CatalogueView(step, dt, horizon, trace, vis, np.ones(n, bool), windows, time_to)


def test_greedy_takes_the_largest_allowed_trace_and_null_only_when_nothing_is_allowed():
    policy = GreedyPolicy()
    info = {"view": view([5.0, 50.0, 20.0, 80.0])}
    assert policy.act(None, np.array([1, 1, 1, 1, 0], bool), info) == 2  # target 3 masked
    assert policy.act(None, np.array([1, 0, 0, 0, 0], bool), info) == 0
    assert policy.act(None, np.array([0, 1, 0, 1, 0], bool), info) == 3  # null masked
    ties = {policy.act(None, np.ones(4, bool), {"view": view([7.0, 7.0, 1.0])}) for _ in range(50)}
    assert ties == {1, 2}  # uniform tie-break among the largest


def test_random_is_uniform_over_allowed_actions_including_null():
    policy = RandomPolicy()
    policy.reset(0)
    mask = np.array([1, 0, 1, 1, 0, 1], bool)
    draws = np.array([policy.act(None, mask, {}) for _ in range(8000)])
    counts = np.bincount(draws, minlength=6)
    assert counts[~mask].sum() == 0
    np.testing.assert_allclose(counts[mask] / draws.size, 0.25, atol=0.02)
    policy.reset(0)
    again = [policy.act(None, mask, {}) for _ in range(20)]
    assert again == draws[:20].tolist()


def best_distinct_assignment(trace, masks):
    """Brute-force oracle: the best sum of traces with distinct targets (null allowed)."""
    m, n1 = masks.shape
    best = -1.0
    for choice in itertools.product(range(n1), repeat=m):
        targets = [c for c in choice if c]
        if len(targets) != len(set(targets)) or not all(masks[i, c] for i, c in enumerate(choice)):
            continue
        best = max(best, sum(trace[c - 1] for c in targets))
    return best


@pytest.mark.parametrize("score", ["trace", "forecast"])
@pytest.mark.parametrize("seed", range(25))
def test_the_assignment_matches_the_brute_force_optimum(seed, score):
    rng = np.random.default_rng(seed)
    n, m = rng.integers(1, 6), rng.integers(1, 4)
    trace = rng.uniform(1.0, 100.0, n)
    horizon = 10
    visible = rng.uniform(size=(n, horizon + 1)) < 0.4
    visible[:, 0] = True
    from ssa_marl.sim.forecast import time_to_next_window_s, windows_remaining

    v = view(trace, windows=windows_remaining(visible), horizon=horizon,
             time_to=time_to_next_window_s(visible, 100.0))  # fmt: skip
    masks = np.concatenate([np.ones((m, 1), bool), rng.uniform(size=(m, n)) < 0.5], axis=1)
    policy = CoordinatedGreedyPolicy() if score == "trace" else AssignmentPolicy()
    value = trace if score == "trace" else ForecastGreedyPolicy.scores(v)
    assert policy.score == score and np.array_equal(policy.scores(v), value)
    actions = policy.act_joint(None, masks, {"view": v})
    targets = [a for a in actions if a]
    assert len(targets) == len(set(targets))
    assert all(masks[i, a] for i, a in enumerate(actions))
    assert sum(value[a - 1] for a in targets) == pytest.approx(
        best_distinct_assignment(value, masks)
    )
    for i, a in enumerate(actions):  # null only when every target the sensor may take is taken
        if a == 0:
            assert set(np.flatnonzero(masks[i, 1:]) + 1) <= set(targets)


def test_coordinated_greedy_duplicates_only_when_null_is_masked():
    masks = np.array([[0, 1, 0], [0, 1, 0]], bool)  # wasted-action mask, one shared target
    actions = CoordinatedGreedyPolicy().act_joint(None, masks, {"view": view([3.0, 9.0])})
    assert actions.tolist() == [1, 1]
    with pytest.raises(NotImplementedError):
        CoordinatedGreedyPolicy().act(None, masks[0], {"view": view([3.0, 9.0])})


def test_forecast_greedy_prefers_the_target_leaving_view_for_longest():
    # Both visible now with equal traces. Target 0 stays 5 more steps; target 1 leaves after
    # this step and is not seen again for 30 steps.
    horizon = 40
    visible = np.zeros((2, horizon + 1), bool)
    visible[0, 0:6] = visible[0, 10:12] = True
    visible[1, 0:1] = visible[1, 31:33] = True
    from ssa_marl.sim.forecast import time_to_next_window_s, windows_remaining

    v = view(
        [10.0, 10.0],
        windows=windows_remaining(visible),
        time_to=time_to_next_window_s(visible, 100.0),
        horizon=horizon,
    )
    scores = ForecastGreedyPolicy.scores(v)
    assert scores[0] == pytest.approx(10.0 * (400.0 + 100.0) / 6)
    assert scores[1] == pytest.approx(10.0 * (3000.0 + 100.0) / 1)
    assert ForecastGreedyPolicy().act(None, np.ones(3, bool), {"view": v}) == 2


def test_null_policy_and_registry():
    assert NullPolicy().act(None, np.array([1, 1, 1], bool), {}) == 0
    assert NullPolicy().act(None, np.array([0, 0, 1], bool), {}) == 2
    assert set(POLICIES) == {"random", "greedy", "coordinated_greedy", "forecast_greedy",
                             "assignment", "rollout", "endgame", "null"}  # fmt: skip
    with pytest.raises(PolicyError, match="score must be one of forecast, trace, got 'gain'"):
        make_policy("assignment?score=gain")
    assert isinstance(make_policy("ssa_marl.policies.heuristics:GreedyPolicy"), GreedyPolicy)
    with pytest.raises(ValueError, match="unknown policy 'greedyy'"):
        make_policy("greedyy")
    with pytest.raises(ValueError, match="cannot load"):
        make_policy("ssa_marl.policies.heuristics:Nope")


def test_heuristics_never_read_the_truth():
    """Same estimates, different truth: identical decisions."""
    scenario = load_scenario("action_masking_study", {"targets.count": 30})
    world = initial_world(scenario, np.random.default_rng(0))
    moved = dataclasses.replace(
        world, truth=world.truth + 500.0, true_visibility=-world.true_visibility
    )
    for name in ("greedy", "forecast_greedy", "random"):
        decisions = []
        for w in (world, moved):
            policy = make_policy(name)
            policy.reset(1)
            mask = np.concatenate([[True], w.est_visibility[:, 0] > 0])
            decisions.append(policy.act(None, mask, {"view": CatalogueView.from_world(w)}))
        assert decisions[0] == decisions[1], name


def median_final_trace(scenario, policy, episodes=6):
    values = [
        run_episode(scenario, policy, "decentralised", seed)[0]["mean_trace_pos_final_km2"]
        for seed in range(episodes)
    ]
    return float(np.median(values))


@pytest.mark.parametrize(
    ("name", "overrides"),
    [
        ("action_masking_study", {"filter.square_root": "dissertation"}),
        ("action_masking_study_corrected", {}),
        ("environment_encoding_study_corrected", {"targets.count": 10}),
    ],
)
def test_greedy_beats_random_beats_null(name, overrides):
    """On P-bar(T), median of paired episodes, small catalogues."""
    small = {"targets.count": 30, "horizon_steps": 120} if "masking" in name else {}
    scenario = load_scenario(name, {**small, **overrides})
    greedy, random, null = (median_final_trace(scenario, p) for p in ("greedy", "random", "null"))
    assert greedy < random < null


def test_heuristics_decide_from_a_raw_parallel_env_step():
    """What the env gives is enough: with ``catalogue_view=True`` the infos carry the catalogue
    view and the sensor index; without, a heuristic says what it needs."""
    plain = ssa_marl.parallel_env("action_masking_study_corrected", overrides={"targets.count": 5})
    observations, infos = plain.reset(seed=2)
    obs = observations["sensor_0"]
    with pytest.raises(PolicyError, match=r'info\["view"\]: create the env with catalogue_view'):
        GreedyPolicy().act(obs["observation"], obs["action_mask"] > 0, infos["sensor_0"])
    view_info = {**infos["sensor_0"], "view": plain.catalogue_view()}
    assert obs["action_mask"][
        GreedyPolicy().act(obs["observation"], obs["action_mask"] > 0, view_info)
    ]
    env = ssa_marl.parallel_env(
        "action_masking_study_corrected", overrides={"targets.count": 30}, catalogue_view=True
    )
    observations, infos = env.reset(seed=2)
    for name in ("greedy", "forecast_greedy", "random", "null"):
        policy = make_policy(name)
        for agent in env.agents:
            obs = observations[agent]
            action = policy.act(obs["observation"], obs["action_mask"] > 0, infos[agent])
            assert obs["action_mask"][action]
    greedy = GreedyPolicy()
    for _ in range(5):  # let the traces differ (they start equal)
        observations, _, _, _, infos = env.step(
            {a: int(np.flatnonzero(observations[a]["action_mask"])[-1]) for a in env.agents}
        )
    sensor = infos["sensor_1"]["sensor"]
    visible = np.flatnonzero(env.mask[1:, sensor])
    best = visible[np.argmax(env.world.trace_pos_km2[visible])] + 1
    obs = observations["sensor_1"]
    assert greedy.act(obs["observation"], obs["action_mask"] > 0, infos["sensor_1"]) == best
    tasker = ssa_marl.CentralisedTasker(env)
    state, info = tasker.reset(seed=2)
    joint = CoordinatedGreedyPolicy().act_joint(state, tasker.action_masks().reshape(3, -1), info)
    assert tasker.action_masks().reshape(3, -1)[np.arange(3), joint].all()


SCALED = '''
import numpy as np
from ssa_marl.policies import Policy


class Scaled(Policy):
    """Greedy on trace ** power; fails at step fail_at (for the compare failure test)."""

    name = "scaled"

    def __init__(self, power=1.0, fail_at=None):
        super().__init__()
        self.power, self.fail_at = power, fail_at

    def act(self, observation, mask, info):
        if self.fail_at is not None and info["step"] == self.fail_at:
            raise RuntimeError("boom")
        values = np.where(mask[1:], info["view"].trace_pos_km2 ** self.power, -np.inf)
        return int(np.argmax(np.concatenate([[1e-300 if mask[0] else -np.inf], values])))
'''


@pytest.fixture
def user_module(tmp_path, monkeypatch):
    (tmp_path / "my_policies.py").write_text(SCALED)
    monkeypatch.syspath_prepend(str(tmp_path))
    return "my_policies:Scaled"


def test_policy_specs_take_arguments(user_module):
    assert parse_spec("sb3:runs/a?deterministic=false&threads=2&x=1e-3") == (
        "sb3:runs/a",
        {"deterministic": False, "threads": 2, "x": 1e-3},  # 1e-3 a number, not YAML 1.1's text
    )
    policy = make_policy(f"{user_module}?power=2&fail_at=7")
    assert (policy.power, policy.fail_at) == (2, 7)
    with pytest.raises(PolicyError, match=r"unknown argument 'colour'; allowed: power, fail_at"):
        make_policy(f"{user_module}?colour=red")
    with pytest.raises(PolicyError, match="argument 'power': expected key=value"):
        make_policy(f"{user_module}?power")
    with pytest.raises(PolicyError, match="unknown argument 'x'; allowed: none"):
        make_policy("greedy?x=1")
