"""The native batched TorchRL env (ssa_marl.torchrl.SSAEnv): TorchRL's spec checker on every
bundled scenario, and copy ``i`` equal to the parallel env seeded ``seed + i`` entry by entry,
across early terminations and TorchRL's partial resets."""

import numpy as np
import pytest
import torch
from torchrl.envs.utils import check_env_specs

import ssa_marl
from ssa_marl.envs.infos import EPISODE_KEYS
from ssa_marl.scenario import bundled_scenarios
from ssa_marl.torchrl import GROUP, SENSOR_INFO_KEYS, SSAEnv

TERMINATING = ("environment_encoding_study_corrected",
               {"targets.count": 6, "horizon_steps": 35, "terminate_when_all_lost": True,
                "custody_threshold_km2": 30.0})  # fmt: skip
MASKING = ("action_masking_study_corrected", {"targets.count": 7, "horizon_steps": 9})


@pytest.mark.parametrize("name", sorted(bundled_scenarios()))
def test_check_env_specs_on_every_bundled_scenario(name):
    env = SSAEnv(name, num_envs=2)
    check_env_specs(env)
    raw = ssa_marl.parallel_env(name)
    assert env.group_map == {GROUP: raw.possible_agents}
    assert env.max_steps == raw.scenario.horizon_steps
    td = env.rollout(4)  # the random policy of the masked action spec
    assert td["next", GROUP, "info", "invalid_action"].sum() == 0
    assert env.engine.invalid_actions.tolist() == [0, 0]


def random_policy(rng, invalid_share=0.1):
    """Mostly allowed actions, some masked ones (their handling must match too)."""

    def act(td):
        masks = td[GROUP, "action_mask"].numpy()  # [E, M, N + 1]
        actions = np.array([[rng.choice(np.flatnonzero(m)) if rng.random() > invalid_share
                             else rng.integers(m.size) for m in copy]
                            for copy in masks])  # fmt: skip
        td[GROUP, "action"] = torch.as_tensor(actions)
        return td

    return act


def assert_copy_is_the_parallel_env(td, name, overrides, seed, i):
    """Copy ``i`` of a rollout ``td`` ``[E, T]`` against the parallel env, step by step."""
    env = ssa_marl.parallel_env(name, overrides=overrides)
    observations, _ = env.reset(seed=seed + i)
    agents, ends = env.possible_agents, 0
    for t in range(td.shape[1]):
        now, after = td[i, t], td[i, t]["next"]
        for k, agent in enumerate(agents):  # the observation the action was chosen from
            obs, group = observations[agent], now[GROUP]
            np.testing.assert_array_equal(group["observation"][k].numpy(), obs["observation"])
            np.testing.assert_array_equal(group["action_mask"][k].numpy(), obs["action_mask"] > 0)
        np.testing.assert_array_equal(now["state"].numpy(), env.state())
        actions = now[GROUP, "action"].numpy()
        observations, rewards, terminations, truncations, infos = env.step(
            {agent: int(actions[k]) for k, agent in enumerate(agents)}
        )
        for k, agent in enumerate(agents):
            assert after[GROUP, "reward"][k, 0].item() == np.float32(rewards[agent])
            np.testing.assert_array_equal(
                after[GROUP, "observation"][k].numpy(), observations[agent]["observation"]
            )
            for key in SENSOR_INFO_KEYS:
                assert after[GROUP, "info", key][k].item() == infos[agent][key], key
        for key in EPISODE_KEYS:
            assert after["info", key].item() == np.float32(infos[agents[0]][key]), key
        np.testing.assert_array_equal(after["state"].numpy(), env.state())
        terminated, truncated = terminations[agents[0]], truncations[agents[0]]
        assert (after["terminated"].item(), after["truncated"].item()) == (terminated, truncated)
        assert after["done"].item() == (terminated or truncated)
        if terminated or truncated:
            observations, _ = env.reset()  # no seed: the generator continues
            ends += 1
    return ends


@pytest.mark.parametrize(("case", "steps"), [(TERMINATING, 80), (MASKING, 25)])
def test_copy_i_is_the_parallel_env_seeded_seed_plus_i(case, steps):
    name, overrides = case
    env = SSAEnv(name, num_envs=3, overrides=overrides, seed=11)
    td = env.rollout(
        steps, policy=random_policy(np.random.default_rng(0)), break_when_any_done=False
    )
    assert td.batch_size == torch.Size([3, steps])
    ends = [assert_copy_is_the_parallel_env(td, name, overrides, 11, i) for i in range(3)]
    assert min(ends) >= 2  # every copy was reset inside the rollout
    done = td["next", "done"].squeeze(-1).numpy()
    if case is TERMINATING:  # copies end apart: TorchRL's partial resets
        assert any(len(set(row)) > 1 for row in done.T if row.any())
        assert td["next", "terminated"].any()
    assert td["next", GROUP, "info", "invalid_action"].any()  # masked requests were handled
    assert env.engine.invalid_actions.sum() == td["next", GROUP, "info", "invalid_action"].sum()


def test_set_seed_reseeds_the_next_reset_and_a_partial_reset_leaves_the_others():
    name, overrides = MASKING
    env = SSAEnv(name, num_envs=2, overrides=overrides, seed=None)
    env.set_seed(5)
    first = env.reset()
    for i in range(2):
        observations, _ = ssa_marl.parallel_env(name, overrides=overrides).reset(seed=5 + i)
        np.testing.assert_array_equal(
            first[GROUP, "observation"][i, 0].numpy(), observations["sensor_0"]["observation"]
        )
    stepped = env.rand_step(first.clone())["next"]
    again = env.reset(stepped.set("_reset", torch.tensor([[True], [False]])))
    other = again[GROUP, "observation"][1]
    np.testing.assert_array_equal(other.numpy(), stepped[GROUP, "observation"][1].numpy())
    assert env.engine.world(0).step == 0 and env.engine.world(1).step == 1
    assert not env.reset()[GROUP, "observation"].equal(first[GROUP, "observation"])  # continues


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError, match="num_envs"):
        SSAEnv(num_envs=0)
    with pytest.raises(ssa_marl.ScenarioError):
        SSAEnv(overrides={"targets.count": -1})
