"""Masks, observation features and reward components against hand computations."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import ssa_marl
from ssa_marl.envs.observations import FEATURES
from ssa_marl.envs.rewards import credited_information_gain
from ssa_marl.experiments import run_episode
from ssa_marl.scenario import bundled_scenarios, load_scenario
from ssa_marl.scenario.kinds import REWARD_COMPONENTS
from ssa_marl.scenario.names import CATALOGUE_FEATURES, DISSERTATION_SCALE, SENSOR_FEATURES
from tests.helpers.forecast import walk_pass

CUSTOM = str(Path(__file__).parents[1] / "data" / "small_custom.yaml")


def rollout(env, seed, steps, policy_seed=0):
    """Yield (env, observations) after reset and after each masked-random step."""
    rng = np.random.default_rng(policy_seed)
    observations, _ = env.reset(seed=seed)
    yield observations
    for _ in range(steps):
        if not env.agents:
            return
        actions = {
            a: int(rng.choice(np.flatnonzero(observations[a]["action_mask"]))) for a in env.agents
        }
        observations, *_ = env.step(actions)
        yield observations


@pytest.mark.parametrize(
    "overrides",
    [
        {},
        {"masks.wasted_action": True},
        {"masks.wasted_action": True, "custody_threshold_km2": 2000.0, "masks.custody": True},
        {"masks.visibility": False, "masks.wasted_action": True},
    ],
)
def test_mask_invariants(overrides):
    env = ssa_marl.parallel_env(
        "action_masking_study",
        overrides={
            "targets.count": 40,
            "horizon_steps": 60,
            "filter.measurement_noise_diag": [1.0] * 6,
            **overrides,
        },
    )
    masks = env.scenario.masks
    for _ in rollout(env, seed=2, steps=60):
        mask, world = env.mask, env.world
        visible = world.est_visibility > 0
        assert mask.shape == (41, 3)
        if masks.visibility:
            assert not (mask[1:] & ~visible).any(), "admitted an estimated non-visible target"
        if masks.custody:
            assert not (mask[1:] & ~world.custody[:, None]).any()
        assert mask.any(axis=0).all(), "a sensor has no allowed action"
        assert (mask[0] | mask[1:].any(axis=0)).all()
        if masks.wasted_action:
            # Eq. 5.17: null masked while a target is estimated visible, unless nothing else is.
            has_target = mask[1:].any(axis=0)
            np.testing.assert_array_equal(mask[0], ~visible.any(axis=0) | ~has_target)
        else:
            assert mask[0].all()


def test_feature_registry_matches_the_schema():
    assert tuple(n for n, f in FEATURES.items() if not f.per_sensor) == CATALOGUE_FEATURES
    assert tuple(n for n, f in FEATURES.items() if f.per_sensor) == SENSOR_FEATURES
    assert set(DISSERTATION_SCALE) <= set(FEATURES)


def test_reward_registry_matches_the_schema():
    from ssa_marl.envs.rewards import COMPONENTS

    assert tuple(COMPONENTS) == REWARD_COMPONENTS


def test_feature_values_in_the_observation():
    """Every slice of the custom scenario's observation is the documented quantity."""
    env = ssa_marl.parallel_env(CUSTOM)
    layout = env._builder.layout()
    for k, observations in enumerate(rollout(env, seed=4, steps=12)):
        w, cfg = env.world, env.world.config
        factors = env.scenario.observation.scale_factors()
        tr = w.trace_pos_km2
        prev_tr = w.prev_covariance_diag[:, :3].sum(axis=1)
        rho = env.scenario.custody_threshold_km2
        cp = np.clip(rho - tr, 0, rho)
        expected_catalogue = {
            "covariance_diagonals": np.diagonal(w.bank.P, axis1=1, axis2=2).ravel(),
            "windows_remaining": w.windows_remaining[:, w.step],
            "time_to_next_window": np.minimum(
                w.time_to_window_s[:, w.step], (cfg.horizon_steps + 1) * cfg.dt_s
            ),
            "custody_proximity": cp,
            "custody_proximity_rate": (cp - np.clip(rho - prev_tr, 0, rho)) / cfg.dt_s,
            "staleness": w.time_s - w.last_measurement_s,
            "covariance_trace": tr,
            "covariance_trace_rate": (tr - prev_tr) / cfg.dt_s,
            "custody": w.custody.astype(float),
        }
        for m, agent in enumerate(env.possible_agents):
            sensor_expected = {
                "visibility_discrete": (w.est_visibility[:, m] > 0).astype(float),
                "visibility": w.est_visibility[:, m],
                "visibility_rate": (w.est_visibility[:, m] - w.prev_est_visibility[:, m])
                / cfg.dt_s,
                "action_mask": env.mask[:, m].astype(float),
            }
            obs = observations[agent]["observation"]
            for name, start, stop in layout:
                value = {**expected_catalogue, **sensor_expected}[name] * factors[name]
                if name not in ("custody", "visibility_discrete", "action_mask"):  # 0/1 kept
                    value = np.sign(value) * np.log1p(np.abs(value))  # transform: symlog
                np.testing.assert_allclose(
                    obs[start:stop],
                    value.astype(np.float32),
                    rtol=2e-6,
                    atol=1e-30,
                    err_msg=f"step {k} {agent} {name}",
                )
            # share_other_sensors: the other sensor's column follows the own one.
            own = env._builder.agent_size - 2 * env._builder.column_size
            other = observations[env.possible_agents[1 - m]]["observation"]
            np.testing.assert_array_equal(
                obs[own + env._builder.column_size :],
                other[own : own + env._builder.column_size],
            )
        if k == 0:  # rates are 0 at reset
            for name, start, stop in layout:
                if name.endswith("_rate"):
                    assert (observations["sensor_0"]["observation"][start:stop] == 0).all()


def test_time_to_next_window_is_finite_when_no_window_is_left():
    env = ssa_marl.parallel_env(
        "environment_encoding_study",
        overrides={"observation.features": ["time_to_next_window"], "observation.scale": "none"},
    )
    observations, _ = env.reset(seed=0)
    never = np.isinf(env.world.time_to_window_s[:, 0])
    values = observations["sensor_0"]["observation"]
    assert np.isfinite(values).all()
    np.testing.assert_array_equal(values[never], (env.scenario.horizon_steps + 1) * 100.0)


TINY = {
    "targets.count": 6,
    "horizon_steps": 12,
    "filter.measurement_noise_diag": [0.5, 0.5, 0.5, 0.01, 0.01, 0.01],
    "custody_threshold_km2": 60.0,
    "masks.enforce": False,
}
ALL_COMPONENTS = [
    {"name": "mean_trace_sigmoid", "x0": 40.0, "k": -0.05, "scale": 1.5},
    {"name": "median_trace_sigmoid", "x0": 30.0, "k": -0.1, "scale": 2.0},
    {"name": "active_action_subsidy", "epsilon": 0.1},
    {"name": "invalid_action_penalty", "epsilon": 0.3},
    {"name": "custody_fraction"},
    {"name": "information_gain"},
]


def hand_components(env, actions, invalid):
    """Each component's network value, computed from first principles."""
    w, ev = env.world, env.last_events
    tr = [np.trace(P[:3, :3]) for P in w.bank.P]
    sig = lambda x, x0, k: 1.0 / (1.0 + math.exp(-k * (x - x0)))  # noqa: E731
    gain = 0.0
    for n in np.flatnonzero(ev.measured):
        gain += 0.5 * math.log(
            np.linalg.det(ev.prior_covariance[n]) / np.linalg.det(ev.posterior_covariance[n])
        )
    return {
        "mean_trace_sigmoid": 1.5 * sig(sum(tr) / len(tr), 40.0, -0.05),
        "median_trace_sigmoid": 2.0 * sig(float(np.median(tr)), 30.0, -0.1),
        "active_action_subsidy": 0.1 * sum(a != 0 for a in actions),
        "invalid_action_penalty": -0.3 * sum(invalid),
        "custody_fraction": float(np.mean([t < 60.0 for t in tr])),
        "information_gain": gain,
    }


def step_with_a_visible_and_a_hidden_target(env, seed):
    env.reset(seed=seed)
    mask = env.mask
    visible = [int(n) + 1 for n in np.flatnonzero(mask[1:, 0])]
    hidden = [int(n) + 1 for n in np.flatnonzero(~mask[1:, 1])]
    if not visible or not hidden:
        return None
    actions = [visible[0], hidden[0], 0]
    invalid = [False, True, False]
    env.step(dict(zip(env.possible_agents, actions, strict=True)))
    return actions, invalid


def find_step(**overrides):
    for seed in range(100):
        env = ssa_marl.parallel_env("action_masking_study", overrides={**TINY, **overrides})
        result = step_with_a_visible_and_a_hidden_target(env, seed)
        if result is not None and env.last_events.measured.any():
            return env, *result
    raise AssertionError("no suitable geometry")


def test_every_component_matches_a_hand_computation():
    env, actions, invalid = find_step(**{"reward.components": ALL_COMPONENTS})
    expected = hand_components(env, actions, invalid)
    components = env.last_reward_components
    assert set(components) == set(REWARD_COMPONENTS)
    for name, value in expected.items():
        assert components[name] == pytest.approx(value, rel=1e-9, abs=1e-12), name
    assert expected["information_gain"] > 0 and expected["invalid_action_penalty"] == -0.3
    assert env.last_team_reward == pytest.approx(sum(expected.values()), rel=1e-9)


def test_zscore_and_local_credit():
    zs = [{**c, "mean": 0.1 * i, "std": 0.5 + i} for i, c in enumerate(ALL_COMPONENTS)]
    env, actions, invalid = find_step(
        **{"reward.components": zs, "reward.combine": "zscore", "reward.credit": "local"}
    )
    raw = hand_components(env, actions, invalid)
    team = sum((raw[c["name"]] - c["mean"]) / c["std"] for c in zs)
    assert env.last_team_reward == pytest.approx(team, rel=1e-9)
    rewards = env.last_rewards
    assert sum(rewards.values()) == pytest.approx(team, rel=1e-9)
    # Agent 0 tasked a visible target (subsidy, maybe the information gain); agent 2 was null.
    gains = credited_information_gain(env.last_events)
    m_shared = sum(
        (raw[c["name"]] - c["mean"]) / c["std"] / 3
        for c in zs
        if c["name"] not in ("active_action_subsidy", "invalid_action_penalty", "information_gain")
    )
    per_sensor = {
        m: (0.1 * (actions[m] != 0) - zs[2]["mean"] / 3) / zs[2]["std"]
        + (-0.3 * invalid[m] - zs[3]["mean"] / 3) / zs[3]["std"]
        + (gains[m] - zs[5]["mean"] / 3) / zs[5]["std"]
        for m in range(3)
    }
    for m, agent in enumerate(env.possible_agents):
        assert rewards[agent] == pytest.approx(m_shared + per_sensor[m], rel=1e-9)


def test_information_gain_is_credited_once_per_target():
    env = ssa_marl.parallel_env("action_masking_study", overrides=TINY)
    for seed in range(100):
        env.reset(seed=seed)
        both = np.flatnonzero(
            env.mask[1:, 0]
            & env.mask[1:, 1]
            & (env.world.true_visibility[:, 0] > 0)
            & (env.world.true_visibility[:, 1] > 0)
        )
        if both.size:
            break
    target = int(both[0])
    env.step({"sensor_0": target + 1, "sensor_1": target + 1, "sensor_2": 0})
    gains = credited_information_gain(env.last_events)
    assert gains[0] > 0 and gains[1] == 0 and gains[2] == 0
    assert gains[0] == env.last_events.information_gain_nats[target]


CORRECTED = sorted(name for name in bundled_scenarios() if name.endswith("_corrected"))


@pytest.mark.parametrize("policy", ["null", "random", "greedy"])
@pytest.mark.parametrize("name", CORRECTED)
def test_corrected_scenarios_observe_values_of_order_one(name, policy):
    """As bundled, over a whole episode: every observation entry finite and at most 1e3 in
    magnitude (null lets every covariance grow the most)."""
    largest = [0.0]

    def track(env, _actions):
        values = np.concatenate([env.state(), env.agent_observations().ravel()])
        assert np.isfinite(values).all()
        largest[0] = max(largest[0], float(np.abs(values).max()))

    scenario = load_scenario(name)
    run_episode(scenario, policy, "decentralised", seed=3, on_step=track)
    assert 0.5 < largest[0] <= 1e3


def test_pass_features_against_a_step_by_step_walk_of_the_forecast():
    """pass_steps_remaining and gap_after_pass, recomputed target by target from the forecast
    visibility (windows_remaining differences) by walking the steps."""
    env = ssa_marl.parallel_env(
        "action_masking_study_corrected",
        overrides={
            "targets.count": 25,
            "horizon_steps": 60,
            "observation.features": ["pass_steps_remaining", "gap_after_pass"],
            "observation.transform": "linear",
        },
    )
    env.reset(seed=5)
    rng = np.random.default_rng(1)
    checked_in_view = 0
    for _ in range(40):
        w = env.world
        horizon, dt, k = w.config.horizon_steps, w.config.dt_s, w.step
        table = w.windows_remaining
        visible = table - np.concatenate([table[:, 1:], np.zeros((25, 1), int)], axis=1) > 0
        obs = env.agent_observations()[0]
        for n in range(25):
            run, gap = walk_pass(visible[n], k, horizon, dt)
            assert obs[n] == run, (k, n)
            assert obs[25 + n] == pytest.approx(gap), (k, n)
            checked_in_view += run > 0
        env.step(
            {a: int(rng.choice(np.flatnonzero(env.mask[:, m]))) for m, a in enumerate(env.agents)}
        )
    assert checked_in_view > 20  # targets in view were among those checked
