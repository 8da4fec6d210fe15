"""Behaviour cloning before PPO (the `train` extra): demonstrations in the learner's format,
a cloned policy that decides as its teacher, and the --pretrain path of ssa-marl train."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

pytest.importorskip("sb3_contrib")

from ssa_marl.cli import main
from ssa_marl.experiments.training_runs import checkpoints
from ssa_marl.scenario import load_scenario
from ssa_marl.training import make_vec_env
from ssa_marl.training.config import TrainConfig
from ssa_marl.training.imitation import clone, demonstrations
from ssa_marl.training.models import build_model

MASKING = "action_masking_study_corrected"
SMALL = {"targets.count": 10, "horizon_steps": 40}


@pytest.mark.parametrize(("scheme", "agent_id"), [("decentralised", True), ("centralised", False)])
def test_demonstrations_are_what_the_learner_sees(scheme, agent_id):
    scenario = load_scenario(MASKING, SMALL)
    demos = demonstrations(
        scenario, "greedy", scheme=scheme, steps=80, gamma=0.9, seed=7, agent_id=agent_id
    )
    vec = make_vec_env(scenario, scheme=scheme, seed=7, agent_id=agent_id)
    first = vec.reset()
    np.testing.assert_array_equal(demos.observations[: len(first)], first)  # episode 0 = seed 7
    entries = 3 if scheme == "decentralised" else 1
    assert len(demos.observations) == 80 * entries == len(demos.returns)
    allowed = demos.masks.reshape(len(demos.masks), -1, 11)  # [S, heads, N + 1]
    chosen = demos.actions.reshape(len(demos.actions), -1)
    assert np.take_along_axis(allowed, chosen[..., None], axis=2).all()  # the teacher obeys masks
    # returns are discounted sums: G_t = r_t + gamma G_{t+1} within an episode
    assert np.isfinite(demos.returns).all() and (demos.returns > 0).all()
    vec.close()


CONTRARIAN = """
import numpy as np
from ssa_marl.policies import Policy


class LeastUncertain(Policy):
    \"\"\"Tasks the allowed target with the *smallest* trace; null only when nothing else is.\"\"\"

    def act(self, observation, mask, info):
        values = np.where(mask[1:], -info["view"].trace_pos_km2, -np.inf)
        return int(np.argmax(values)) + 1 if mask[1:].any() else 0
"""


def choice_agreement(model, demos) -> float:
    """How often the most probable action is the teacher's, over the decisions between at
    least two targets."""
    import torch

    rows = demos.masks[:, 1:].sum(axis=1) >= 2
    assert rows.sum() > 30
    with torch.no_grad():
        dist = model.policy.get_distribution(
            torch.as_tensor(demos.observations[rows]), action_masks=demos.masks[rows]
        )
        chosen = dist.get_actions(deterministic=True).numpy()
    return float(np.mean(chosen == demos.actions[rows]))


@pytest.mark.parametrize("net", ["target_scoring", "mlp"])
def test_a_cloned_policy_decides_as_its_teacher(net, tmp_path, monkeypatch):
    """A teacher no untrained network resembles (it prefers the least uncertain target) is
    followed after cloning, also on episodes it never showed."""
    (tmp_path / "contrarian.py").write_text(CONTRARIAN)
    monkeypatch.syspath_prepend(str(tmp_path))
    teacher = "contrarian:LeastUncertain"
    scenario = load_scenario(MASKING, SMALL)
    config = TrainConfig(MASKING, "decentralised", net=net, overrides=SMALL)
    vec = make_vec_env(scenario, scheme="decentralised")
    model = build_model(config, vec, 0, scenario)
    demos = demonstrations(scenario, teacher, scheme="decentralised", steps=600, gamma=0.99, seed=3)
    held_out = demonstrations(
        scenario, teacher, scheme="decentralised", steps=300, gamma=0.99, seed=99
    )
    assert choice_agreement(model, demos) < 0.5  # among >= 2 targets: not the teacher's taste
    stats = clone(model, demos, epochs=8, batch_size=64, seed=0)
    assert stats["nontrivial_agreement"] > 0.9
    assert choice_agreement(model, demos) > 0.8
    if net == "target_scoring":  # one judgement for every target: it carries to new episodes
        assert choice_agreement(model, held_out) > 0.75  # (the flat MLP: about 0.55)
    vec.close()


def test_pretrain_on_the_cli(tmp_path, capsys):
    out = tmp_path / "bc"
    base = ["train", MASKING, "--scheme", "decentralised", "--set", "targets.count=8",
            "--set", "horizon_steps=20", "--timesteps", "64", "--hyper", "rollout_steps=32",
            "--quiet"]  # fmt: skip
    assert main([*base, "--pretrain", "forecast_greedy", "--pretrain-steps", "60",
                 "--pretrain-epochs", "2", "--out", str(out)]) == 0  # fmt: skip
    record = yaml.safe_load((out / "train.yaml").read_text())
    assert record["pretrain"] == {"teacher": "forecast_greedy", "steps": 60, "epochs": 2}
    assert record["pretrain_result"]["samples"] == 180
    assert checkpoints(out)[0][0] == 0  # the clone before PPO
    assert main([*base, "--algo", "ppo", "--pretrain", "greedy", "--out", str(tmp_path / "a")]) == 2
    assert "maskable_ppo policies only" in capsys.readouterr().err
    assert main([*base, "--pretrain", "greedyy", "--out", str(tmp_path / "b")]) == 2
    assert "unknown policy 'greedyy'" in capsys.readouterr().err
