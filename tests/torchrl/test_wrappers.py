"""TorchRL's own wrappers on our envs, with no overrides: ``PettingZooWrapper`` on the parallel
env of every bundled scenario (how BenchMARL drives PettingZoo tasks) and ``GymEnv`` on the
centralised tasker. TorchRL turns every info value into a tensor and builds its specs from the
first reset, so this is the conformance test of the infos schema (ssa_marl.envs.infos)."""

import numpy as np
import pytest
import torch
from torchrl.envs import GymEnv
from torchrl.envs.libs.pettingzoo import PettingZooWrapper
from torchrl.envs.utils import check_env_specs

import ssa_marl
from ssa_marl.envs.infos import AGENT_INFO_KEYS
from ssa_marl.scenario import bundled_scenarios

SCENARIOS = sorted(bundled_scenarios())


def wrap(name, seed=0):
    return PettingZooWrapper(
        env=ssa_marl.parallel_env(name),
        use_mask=True,
        categorical_actions=True,
        return_state=True,
        seed=seed,
    )


@pytest.mark.parametrize("name", SCENARIOS)
def test_pettingzoo_wrapper_on_every_bundled_scenario(name):
    env = wrap(name)
    raw = env._env  # the wrapped SSAParallelEnv
    horizon = raw.scenario.horizon_steps
    agents = raw.possible_agents
    assert env.group_map == {"sensor": agents}  # one group of sensor agents
    check_env_specs(env)
    assert set(env.observation_spec["sensor", "info"].keys()) == set(AGENT_INFO_KEYS)

    # A whole episode and into the next (TorchRL resets a done env inside rollout), with the
    # random policy of the masked action spec: it draws allowed actions only.
    td = env.rollout(horizon + 3, break_when_any_done=False)
    assert td.batch_size == torch.Size([horizon + 3])
    done = td["next", "done"].squeeze(-1)
    assert done.nonzero().flatten().tolist() == [horizon - 1]  # the horizon, then a reset
    info = td["next", "sensor", "info"]
    assert info["invalid_action"].sum() == 0  # the mask reached the sampler
    assert info["step"][:, 0].tolist() == [*range(1, horizon + 1), 1, 2, 3]
    executed = info["action"].long()
    np.testing.assert_array_equal(executed, td["sensor", "action"])  # nothing was nulled
    np.testing.assert_array_equal(info["sensor"][0], np.arange(len(agents)))

    # The per-group action mask is the env's mask (one row per agent, N + 1 actions); the
    # global state is env.state() (checked on the last step of the rollout).
    mask = td["next", "sensor", "action_mask"][-1]
    np.testing.assert_array_equal(mask.numpy(), raw.mask.T > 0)
    np.testing.assert_allclose(td["next", "state"][-1].numpy(), raw.state(), rtol=1e-6)
    assert not mask.all()  # a real mask, not all-allowed, on every bundled scenario


def test_pettingzoo_wrapper_is_seeded():
    name = "action_masking_study_corrected"
    a, b, c = wrap(name, seed=3), wrap(name, seed=3), wrap(name, seed=4)
    probe = wrap(name, seed=3).reset()["sensor", "action_mask"]
    actions = probe.float().argmax(-1)  # a fixed allowed action
    tds = [
        env.rollout(5, policy=lambda td: td.set(("sensor", "action"), actions)) for env in (a, b, c)
    ]
    assert (tds[0] == tds[1]).all()
    assert not torch.equal(tds[0]["sensor", "observation", "observation"],
                           tds[2]["sensor", "observation", "observation"])  # fmt: skip


@pytest.mark.parametrize("dict_observation", [False, True])
def test_gym_env_on_the_centralised_tasker(dict_observation):
    env = GymEnv("ssa_marl/CentralisedTasker-v1", dict_observation=dict_observation,
                 categorical_action_encoding=True)  # fmt: skip
    check_env_specs(env)
    horizon = env._env.unwrapped.parallel_env.scenario.horizon_steps
    td = env.rollout(horizon + 2, break_when_any_done=False)
    assert td["next", "done"].squeeze(-1).nonzero().flatten().tolist() == [horizon - 1]
    assert td["action"].shape == (horizon + 2, 3)  # the MultiDiscrete joint action
    if dict_observation:
        mask = td["action_mask"]  # [T, M * (N + 1)], the flat mask in the observation
        assert mask.shape[-1] == 3 * 101 and not mask.bool().all()
