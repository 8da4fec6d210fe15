"""Parallel env and centralised tasker: conformance, determinism, equivalence, errors."""

from __future__ import annotations

import subprocess
import sys
import warnings
from pathlib import Path

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test

import ssa_marl
from ssa_marl import CentralisedTasker, ScenarioError
from ssa_marl.envs import centralised_tasker
from ssa_marl.envs.infos import AGENT_INFO_KEYS, STEP_KEYS, TASKER_INFO_KEYS
from ssa_marl.scenario import bundled_scenarios

CUSTOM = str(Path(__file__).parents[1] / "data" / "small_custom.yaml")
# Every bundled scenario (shortened) and a small custom one with N != M.
SCENARIOS = {
    "action_masking_study": {"targets.count": 30, "horizon_steps": 25},
    "environment_encoding_study": {"horizon_steps": 25},
    "action_masking_study_corrected": {"targets.count": 30, "horizon_steps": 25},
    "environment_encoding_study_corrected": {"horizon_steps": 25},
    CUSTOM: {},
}
IDS = ["masking", "encoding", "masking_corrected", "encoding_corrected", "custom"]


def make(name, render_mode=None, **extra):
    return ssa_marl.parallel_env(name, render_mode, overrides={**SCENARIOS[name], **extra})


def masked_random_actions(env, observations, rng):
    return {
        agent: int(rng.choice(np.flatnonzero(observations[agent]["action_mask"])))
        for agent in env.agents
    }


# The stock checkers run on every bundled scenario exactly as shipped (no overrides: they
# sample unmasked actions, which the default on_invalid_action: null must accept) and on the
# small custom one.
UNMODIFIED = [*sorted(bundled_scenarios()), CUSTOM]
UNMODIFIED_IDS = [*sorted(bundled_scenarios()), "custom"]


@pytest.mark.parametrize("name", UNMODIFIED, ids=UNMODIFIED_IDS)
def test_pettingzoo_parallel_api(name):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the API test reports problems as warnings
        parallel_api_test(ssa_marl.parallel_env(name), num_cycles=40)


def assert_numbers_only(info, keys):
    """The infos schema: the documented keys in order, every value a number or a numeric array
    (what TorchRL turns into a tensor)."""
    assert tuple(info) == keys
    for key, value in info.items():
        assert isinstance(value, (bool, int, float, np.ndarray)), (key, type(value))
        assert np.asarray(value).dtype.kind in "biuf", (key, np.asarray(value).dtype)


@pytest.mark.parametrize("name", UNMODIFIED, ids=UNMODIFIED_IDS)
def test_infos_are_numbers_with_the_same_keys_after_reset_and_step(name):
    env = ssa_marl.parallel_env(name)
    tasker = CentralisedTasker(ssa_marl.parallel_env(name))
    _, infos = env.reset(seed=0)
    _, tinfo = tasker.reset(seed=0)
    rng = np.random.default_rng(0)
    for step in range(3):
        for m, agent in enumerate(env.possible_agents):
            assert_numbers_only(infos[agent], AGENT_INFO_KEYS)
            assert infos[agent]["sensor"] == m and infos[agent]["step"] == step
        assert_numbers_only(tinfo, TASKER_INFO_KEYS)
        actions = {a: int(rng.integers(env.action_space(a).n)) for a in env.agents}  # unmasked
        _, _, _, _, infos = env.step(actions)
        _, _, _, _, tinfo = tasker.step(np.array(list(actions.values())))
    # The catalogue view is asked for (or opted into): never in the default infos.
    view = env.catalogue_view()
    np.testing.assert_array_equal(view.trace_pos_km2, env.world.trace_pos_km2)
    env = ssa_marl.parallel_env(name, catalogue_view=True)
    _, infos = env.reset(seed=0)
    assert tuple(infos["sensor_0"]) == (*AGENT_INFO_KEYS, "view")
    assert infos["sensor_0"]["view"] is env.catalogue_view()


@pytest.mark.parametrize("name", UNMODIFIED, ids=UNMODIFIED_IDS)
def test_pettingzoo_parallel_seed(name):
    parallel_seed_test(lambda: ssa_marl.parallel_env(name), num_cycles=300)


@pytest.mark.parametrize("name", UNMODIFIED, ids=UNMODIFIED_IDS)
def test_pettingzoo_aec_api(name):
    api_test(ssa_marl.env(name), num_cycles=30)


def test_default_env_is_the_corrected_masking_study_and_samples_unmasked_actions():
    env = ssa_marl.parallel_env()
    assert env.scenario.name == "action_masking_study_corrected"
    assert env.scenario.masks.on_invalid_action == "null"
    env.reset(seed=0)
    invalid = 0
    while env.agents:
        actions = {a: env.action_space(a).sample() for a in env.agents}
        _, _, _, _, infos = env.step(actions)
        invalid += sum(info["invalid_action"] for info in infos.values())
        for a in env.possible_agents:  # a refused action is not executed
            if infos[a]["invalid_action"]:
                assert infos[a]["action"] == 0
    assert invalid == env.invalid_actions > 100  # most unmasked samples are masked targets


def assert_same(a, b, where=""):
    if isinstance(a, dict):
        assert a.keys() == b.keys(), where
        for key in a:
            assert_same(a[key], b[key], f"{where}.{key}")
    elif isinstance(a, np.ndarray):
        assert a.dtype == b.dtype, where
        np.testing.assert_array_equal(a, b, err_msg=where)
    else:
        assert a == b, where


def run_parallel(env, seed, policy_seed):
    rng = np.random.default_rng(policy_seed)
    observations, infos = env.reset(seed=seed)
    record = [(observations, infos)]
    while env.agents:
        actions = masked_random_actions(env, observations, rng)
        observations, rewards, terms, truncs, infos = env.step(actions)
        record.append((actions, observations, rewards, terms, truncs, infos, env.state().copy()))
    return record


@pytest.mark.parametrize("name", SCENARIOS, ids=IDS)
def test_whole_episode_is_bit_identical_for_a_seed(name):
    first = run_parallel(make(name), seed=11, policy_seed=5)
    second = run_parallel(make(name), seed=11, policy_seed=5)
    assert len(first) == SCENARIOS.get(name, {}).get("horizon_steps", 40) + 1
    for k, (x, y) in enumerate(zip(first, second, strict=True)):
        for i, (u, v) in enumerate(zip(x, y, strict=True)):
            assert_same(u, v, f"step {k} item {i}")
    other = run_parallel(make(name), seed=12, policy_seed=5)
    assert not np.array_equal(first[-1][-1], other[-1][-1])


@pytest.mark.parametrize("name", SCENARIOS, ids=IDS)
def test_tasker_whole_episode_is_bit_identical_for_a_seed(name):
    def run(seed):
        tasker = CentralisedTasker(make(name))
        obs, info = tasker.reset(seed=seed)
        rng = np.random.default_rng(0)
        record = [(obs, info)]
        done = False
        while not done:
            masks = tasker.action_masks().reshape(tasker.parallel_env.num_sensors, -1)
            action = np.array([rng.choice(np.flatnonzero(m)) for m in masks])
            obs, reward, terminated, truncated, info = tasker.step(action)
            record.append((obs, reward, terminated, truncated, info))
            done = terminated or truncated
        return record

    first, second = run(7), run(7)
    assert len(first) == len(second) > 1
    for k, (x, y) in enumerate(zip(first, second, strict=True)):
        for i, (u, v) in enumerate(zip(x, y, strict=True)):
            assert_same(u, v, f"step {k} item {i}")
    assert not np.array_equal(first[-1][0], run(8)[-1][0])


def test_reset_without_seed_continues_the_stream():
    env = make("action_masking_study")
    a, _ = env.reset(seed=3)
    b, _ = env.reset()
    c, _ = env.reset(seed=3)
    assert_same(a, c)
    assert not np.array_equal(a["sensor_0"]["observation"], b["sensor_0"]["observation"])


@pytest.mark.parametrize("name", SCENARIOS, ids=IDS)
def test_tasker_equals_parallel_env(name):
    """Tasker with joint action a == parallel env with {sensor_m: a[m]}, whole episode."""
    penv = make(name)
    tasker = CentralisedTasker(make(name))
    observations, infos = penv.reset(seed=21)
    tobs, tinfo = tasker.reset(seed=21)
    np.testing.assert_array_equal(tobs, penv.state())
    rng = np.random.default_rng(8)
    while penv.agents:
        actions = masked_random_actions(penv, observations, rng)
        joint = np.array([actions[a] for a in penv.possible_agents])
        np.testing.assert_array_equal(
            tasker.action_masks(),
            np.concatenate([observations[a]["action_mask"] for a in penv.possible_agents]) > 0,
        )
        observations, rewards, terms, truncs, infos = penv.step(actions)
        tobs, treward, tterm, ttrunc, tinfo = tasker.step(joint)
        np.testing.assert_array_equal(tobs, penv.state())
        assert treward == pytest.approx(penv.last_team_reward, abs=0)
        assert treward == pytest.approx(
            sum(rewards.values()) if penv.scenario.reward.credit == "local" else rewards["sensor_0"]
        )
        for key, value in tinfo.items():  # the agents' fields stacked, the shared ones once
            if key in ("action_mask", "agent_observations"):
                continue
            per_agent = [infos[a][key] for a in penv.possible_agents]
            expected = per_agent if key in STEP_KEYS else per_agent[0]
            np.testing.assert_array_equal(value, expected, err_msg=key)
        assert set(tinfo) == set(TASKER_INFO_KEYS)
        assert (tterm, ttrunc) == (any(terms.values()), any(truncs.values()))
    assert ttrunc


@pytest.mark.parametrize("name", UNMODIFIED, ids=UNMODIFIED_IDS)
def test_tasker_passes_gymnasium_and_sb3_checkers(name):
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    gym_check_env(centralised_tasker(name), skip_render_check=True)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # SB3 advises normalising unbounded observations
        sb3_checker.check_env(centralised_tasker(name))
        sb3_checker.check_env(centralised_tasker(name, dict_observation=True))


def test_spaces_are_cached_and_shaped_as_documented():
    env = ssa_marl.parallel_env("environment_encoding_study", overrides={"targets.count": 10})
    space = env.observation_space("sensor_0")
    assert space is env.observation_space("sensor_0")
    assert env.action_space("sensor_0") is env.action_space("sensor_0")
    assert env.action_space("sensor_0") == gymnasium.spaces.Discrete(11)
    assert space["action_mask"] == gymnasium.spaces.Box(0, 1, (11,), np.int8)
    n, m = 10, 1
    assert space["observation"].shape == (7 * n + 3 * n * m + m,)  # Table 5.1
    masking = ssa_marl.parallel_env("action_masking_study", overrides={"targets.count": 20})
    assert masking.state_space.shape == (20 * (6 + 3),)  # Table 3.2
    assert masking.observation_space("sensor_2")["observation"].shape == (20 * 6 + 20,)
    assert masking.metadata["name"] == "ssa_marl_v1" and masking.metadata["is_parallelizable"]
    assert masking.site_names == ("s0", "s1", "s2")


def test_observations_stay_finite_when_the_filter_diverges():
    # The correct filter on the Ch. 3 parameters diverges to ~1e16 km^2 traces.
    env = ssa_marl.parallel_env(
        "action_masking_study", overrides={"targets.count": 20, "horizon_steps": 150}
    )
    record = run_parallel(env, seed=0, policy_seed=0)
    assert env.world.trace_pos_km2.max() > 1e12
    for step in record[1:]:
        for agent, obs in step[1].items():
            assert obs["observation"].dtype == np.float32
            assert np.isfinite(obs["observation"]).all()
            assert env.observation_space(agent).contains(obs)


def test_bad_actions_raise_clear_errors():
    env = make("action_masking_study")
    env.reset(seed=0)
    n = env.num_targets
    good = dict.fromkeys(env.agents, 0)
    cases = [
        ({**good, "sensor_1": n + 1}, rf"sensor_1: action must be an integer in 0\.\.{n}"),
        ({**good, "sensor_1": -1}, "sensor_1"),
        ({**good, "sensor_2": 1.5}, "sensor_2"),
        ({**good, "sensor_0": True}, "sensor_0"),
        ({**good, "sensor_0": "3"}, "sensor_0"),
        ({"sensor_0": 0, "sensor_1": 0}, r"missing action\(s\) for \['sensor_2'\]"),
        ({**good, "sensor_9": 0}, r"unknown agent\(s\) \['sensor_9'\]"),
    ]
    for actions, message in cases:
        with pytest.raises(ValueError, match=message):
            env.step(actions)
    assert env.world.step == 0  # nothing was executed
    env.step({**good, "sensor_0": np.int64(0), "sensor_1": np.array(0)})


def hidden_target(env, sensor=0):
    hidden = np.flatnonzero(~env.mask[1:, sensor])
    assert hidden.size, "need a masked target"
    return int(hidden[0]) + 1


def test_masked_action_raise_null_and_penalty_schemes():
    env = make("action_masking_study", **{"masks.on_invalid_action": "raise"})
    env.reset(seed=1)
    bad = hidden_target(env)
    with pytest.raises(
        ValueError,
        match=rf"sensor_0: action {bad} is masked: target {bad - 1} is estimated not visible",
    ):
        env.step({"sensor_0": bad, "sensor_1": 0, "sensor_2": 0})

    env = make("action_masking_study")  # on_invalid_action: null, the default
    env.reset(seed=1)
    _, _, _, _, infos = env.step({"sensor_0": hidden_target(env), "sensor_1": 0, "sensor_2": 0})
    assert infos["sensor_0"]["invalid_action"] and infos["sensor_0"]["action"] == 0
    assert env.last_events.assignment.tolist() == [0, 0, 0]
    # The masking study's reward penalises the masked request, though it was not executed.
    assert env.last_reward_components["invalid_action_penalty"] == pytest.approx(-0.1)
    assert env.last_reward_components["active_action_subsidy"] == 0

    env = make("action_masking_study", **{"masks.enforce": False})
    env.reset(seed=1)
    bad = hidden_target(env)
    _, _, _, _, infos = env.step({"sensor_0": bad, "sensor_1": 0, "sensor_2": 0})
    assert infos["sensor_0"]["invalid_action"] and infos["sensor_0"]["action"] == bad
    assert env.last_events.assignment.tolist() == [bad, 0, 0]
    components = env.last_reward_components
    assert components["invalid_action_penalty"] == pytest.approx(-0.1)
    assert components["active_action_subsidy"] == pytest.approx(0.1)
    assert env.invalid_actions == 1


def test_truncation_and_termination():
    env = make("action_masking_study", horizon_steps=3)
    env.reset(seed=0)
    for k in range(3):
        _, _, terms, truncs, infos = env.step(dict.fromkeys(env.agents, 0))
        assert truncs["sensor_0"] == (k == 2) and not terms["sensor_0"]
        assert infos["sensor_0"]["TimeLimit.truncated"] == (k == 2)
    assert env.agents == []
    with pytest.raises(RuntimeError, match="reset"):
        env.step({})

    lose_all = ssa_marl.parallel_env(
        "environment_encoding_study",
        overrides={
            "terminate_when_all_lost": True,
            "custody_threshold_km2": 30.0,
            "horizon_steps": 200,
            "masks.wasted_action": False,
        },
    )
    lose_all.reset(seed=0)
    steps = 0
    while lose_all.agents:
        _, _, terms, truncs, infos = lose_all.step(dict.fromkeys(lose_all.agents, 0))
        steps += 1
    assert steps < 200 and terms["sensor_0"] and not truncs["sensor_0"]
    assert not lose_all.world.custody.any()


def test_bad_overrides_and_arguments():
    with pytest.raises(ScenarioError, match=r"targets\.count"):
        ssa_marl.parallel_env("action_masking_study", overrides={"targets.count": -1})
    with pytest.raises(ScenarioError, match=r"masks\.enforce"):
        ssa_marl.parallel_env("action_masking_study", overrides={"masks.enforce": "yes"})
    with pytest.raises(ScenarioError, match=r"masks\.custody"):
        ssa_marl.parallel_env("action_masking_study", overrides={"masks.custody": True})
    with pytest.raises(ValueError, match="render_mode"):
        ssa_marl.parallel_env("action_masking_study", render_mode="video")
    with pytest.raises(TypeError, match="SSAParallelEnv"):
        CentralisedTasker(gymnasium.make("CartPole-v1"))
    tasker = CentralisedTasker(make("action_masking_study"))
    tasker.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(3,\)"):
        tasker.step(np.zeros(2, dtype=int))


def test_rgb_render_draws_the_map():
    env = make("action_masking_study", render_mode="rgb_array")
    observations, _ = env.reset(seed=0)
    env.step(masked_random_actions(env, observations, np.random.default_rng(0)))
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.std() > 10  # not a blank canvas
    env.close()
    assert make("action_masking_study").render() is None  # no render_mode: warns, no image


@pytest.mark.parametrize("first", ["ssa_marl", "gymnasium"])
def test_gymnasium_make_after_import_ssa_marl(first):
    """Registration works in either import order and leaves no checker warning."""
    second = "gymnasium" if first == "ssa_marl" else "ssa_marl"
    code = f"""
import warnings
warnings.simplefilter("error")
import {first}
import {second}
import gymnasium
env = gymnasium.make("ssa_marl/CentralisedTasker-v1", scenario="action_masking_study",
                     overrides={{"targets.count": 12, "horizon_steps": 4}})
assert env.spec.id == "ssa_marl/CentralisedTasker-v1"
obs, info = env.reset(seed=0)
assert env.action_space.nvec.tolist() == [13] * 3
done = False
while not done:
    obs, r, term, trunc, info = env.step(env.action_space.sample())
    done = term or trunc
assert env.unwrapped.scenario.num_targets == 12 and trunc
"""
    subprocess.run([sys.executable, "-c", code], check=True)


def test_gymnasium_make_defaults_to_the_corrected_masking_study():
    env = gymnasium.make("ssa_marl/CentralisedTasker-v1")
    assert env.unwrapped.scenario.name == "action_masking_study_corrected"
    assert env.observation_space.shape == env.unwrapped.parallel_env.state_space.shape


def test_overrides_as_keywords_still_work_with_a_warning():
    with pytest.warns(DeprecationWarning, match=r"pass overrides=\{'targets.count': 7\}"):
        env = ssa_marl.parallel_env("action_masking_study", **{"targets.count": 7})
    assert env.num_targets == 7
    with pytest.warns(DeprecationWarning, match="centralised_tasker"):
        tasker = centralised_tasker(overrides={"targets.count": 5}, **{"horizon_steps": 9})
    assert (tasker.scenario.num_targets, tasker.scenario.horizon_steps) == (5, 9)


@pytest.mark.parametrize(
    ("scenario", "tracked"),
    [("action_masking_study", False), ("environment_encoding_study_corrected", True)],
)
def test_the_map_shows_custody_only_where_the_scenario_tracks_it(scenario, tracked):
    env = make(scenario, render_mode="rgb_array")
    observations, _ = env.reset(seed=0)
    env.step(masked_random_actions(env, observations, np.random.default_rng(0)))
    env.render()
    assert ("custody" in env._renderer.ax.get_title()) is tracked
    env.close()


def test_the_0_5_env_id_builds_the_same_env_with_a_deprecation_warning():
    """``ssa_marl/CentralisedTasker-v1`` is the id now (the breaking changes v0 lived through);
    ``-v0`` still builds the very same env for a release, Gymnasium warning it is out of date."""
    overrides = {"targets.count": 4, "horizon_steps": 3}
    now = gymnasium.make("ssa_marl/CentralisedTasker-v1", overrides=overrides)
    with pytest.warns(DeprecationWarning, match="CentralisedTasker-v0 is out of date"):
        old = gymnasium.make("ssa_marl/CentralisedTasker-v0", overrides=overrides)
    assert old.spec.entry_point == now.spec.entry_point
    a, _ = now.reset(seed=1)
    b, _ = old.reset(seed=1)
    np.testing.assert_array_equal(a, b)
    assert ssa_marl.parallel_env().metadata["name"] == "ssa_marl_v1"
