"""RLlib as a client: every ppo_config variant trains with its masks obeyed, the counter of
invalid actions can see them, and a checkpoint runs in compare (rllib:PATH).

Skipped without the ``ray`` extra; one xdist group with the other Ray tests.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

ray = pytest.importorskip("ray")
torch = pytest.importorskip("torch")

from ray.rllib.core.rl_module.multi_rl_module import MultiRLModuleSpec  # noqa: E402
from ray.rllib.core.rl_module.rl_module import RLModuleSpec  # noqa: E402

from ssa_marl.experiments import compare  # noqa: E402
from ssa_marl.policies import PolicyError, make_policy  # noqa: E402
from ssa_marl.rllib import (  # noqa: E402
    MaskedPPOTorchRLModule,
    RLlibParallelEnv,
    RLlibTaskerEnv,
    ppo_config,
    save_checkpoint,
)
from ssa_marl.scenario import load_scenario  # noqa: E402

pytestmark = pytest.mark.xdist_group("ray")
SCENARIO = "action_masking_study_corrected"
TINY = {"targets.count": 6, "horizon_steps": 20}
VARIANTS = [("decentralised", "shared"), ("decentralised", "per_agent"), ("centralised", "shared")]


@pytest.fixture(scope="module", autouse=True)
def local_ray():
    torch.set_num_threads(1)
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


def small(config):
    return config.training(train_batch_size_per_learner=200, minibatch_size=50, num_epochs=2)


class UnmaskedModule(MaskedPPOTorchRLModule):
    """The same network with the mask thrown away: it must be caught requesting masked actions."""

    @staticmethod
    def _mask(outputs, mask):
        return outputs


@pytest.fixture(scope="module")
def checkpoints(tmp_path_factory) -> dict[tuple[str, str], Path]:
    """Each variant trained two iterations (asserting its masks held), then saved."""
    out = {}
    for scheme, policies in VARIANTS:
        config = small(ppo_config(SCENARIO, scheme=scheme, policies=policies, overrides=TINY))
        assert not config.disable_env_checking  # RLlib's pre-check (unmasked samples) runs
        algo = config.build_algo()
        for _ in range(2):
            result = algo.train()
        runners = result["env_runners"]
        assert runners["num_env_steps_sampled_lifetime"] >= 400
        assert runners["num_episodes"] >= 10  # 20-step episodes
        assert runners["invalid_actions"] == 0
        out[scheme, policies] = save_checkpoint(
            algo, tmp_path_factory.mktemp("rllib") / f"{scheme}_{policies}"
        )
        algo.stop()
    return out


def test_every_variant_trains_with_its_masks_obeyed(checkpoints):
    assert set(checkpoints) == set(VARIANTS)
    for path in checkpoints.values():
        assert (path / "ssa_marl.yaml").exists()


def test_the_counter_sees_the_invalid_actions_of_an_unmasked_module():
    config = small(ppo_config(SCENARIO, scheme="decentralised", overrides=TINY))
    spec = RLModuleSpec(module_class=UnmaskedModule, model_config={"fcnet_hiddens": [64]})
    algo = config.rl_module(rl_module_spec=MultiRLModuleSpec(rl_module_specs={"shared": spec}))
    algo = algo.build_algo()
    result = algo.train()
    algo.stop()
    assert result["env_runners"]["invalid_actions"] > 0


@pytest.mark.parametrize(("scheme", "policies"), VARIANTS)
def test_a_checkpoint_runs_in_compare(checkpoints, scheme, policies, tmp_path):
    spec = f"rllib:{checkpoints[scheme, policies]}?trust=true"  # a pickle: our own
    with pytest.raises(PolicyError, match="runs whatever code the file carries"):
        make_policy(f"rllib:{checkpoints[scheme, policies]}")
    schemes = ["decentralised", "centralised"] if scheme == "decentralised" else ["centralised"]
    scenario = load_scenario(SCENARIO, TINY)
    compare(scenario, [spec, "greedy"], schemes, 2, 0, tmp_path, progress=False)
    rows = [json.loads(line) for line in (tmp_path / "episodes.jsonl").read_text().splitlines()]
    ours = [r for r in rows if r["policy"] == spec]
    assert len(ours) == 2 * len(schemes)
    assert all(r["invalid_action_fraction"] == 0 and r["steps"] == 20 for r in ours)
    with pytest.raises(PolicyError, match="N = 6, M = 3; the scenario has N = 7"):
        make_policy(spec).check(load_scenario(SCENARIO, {**TINY, "targets.count": 7}), scheme)


def test_envs_hand_rllib_the_masked_observations_it_expects():
    env = RLlibParallelEnv({"scenario": SCENARIO, "overrides": TINY})
    obs, infos = env.reset(seed=0)
    assert set(obs) == set(env.possible_agents) == set(infos)
    for agent, o in obs.items():
        assert env.observation_spaces[agent].contains(o)
        assert set(o) == {"action_mask", "observations"} and o["action_mask"][0] in (0, 1)
    _, _, terminated, truncated, infos = env.step({a: 1 for a in env.possible_agents})
    assert terminated["__all__"] is False and truncated["__all__"] is False
    assert set(infos["sensor_0"]) == {"invalid_action"}
    tasker = RLlibTaskerEnv({"scenario": SCENARIO, "overrides": TINY})
    o, info = tasker.reset(seed=0)
    assert tasker.observation_space.contains(o) and o["action_mask"].shape == (3 * 7,)
    assert info == {"invalid_actions": 0}


def test_bad_variants_are_refused():
    with pytest.raises(ValueError, match="policies='shared'"):
        ppo_config(SCENARIO, scheme="centralised", policies="per_agent")
    with pytest.raises(ValueError, match="scheme must be one of"):
        ppo_config(SCENARIO, scheme="both")
    with pytest.raises(ValueError, match="policies must be one of shared, per_agent"):
        ppo_config(SCENARIO, policies="each")


def test_a_config_built_after_ray_restarts_finds_its_envs():
    """Ray's registry lives in the cluster: after ``ray.shutdown()`` and a new ``ray.init()``
    (a notebook's second run, the next test module), ``ppo_config`` must register again."""
    from ray.tune.registry import ENV_CREATOR, _global_registry

    from ssa_marl.rllib import ENV_CENTRALISED, ENV_DECENTRALISED

    ppo_config(SCENARIO, overrides=TINY)
    ray.shutdown()
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    assert not _global_registry.contains(ENV_CREATOR, ENV_DECENTRALISED)  # the new cluster's
    ppo_config(SCENARIO, overrides=TINY)
    for name in (ENV_DECENTRALISED, ENV_CENTRALISED):
        assert _global_registry.contains(ENV_CREATOR, name)
