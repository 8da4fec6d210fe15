"""The conflict-free centralised head (``--net autoregressive``, the `train` extra): its joint
distribution against brute force, no duplicate taskings by construction, the same decisions
when acting as ``sb3:DIR``, and the training paths that refuse what it cannot do."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
import yaml

pytest.importorskip("sb3_contrib")

import torch

from ssa_marl.cli import main
from ssa_marl.errors import TrainingError
from ssa_marl.experiments import run_episodes
from ssa_marl.policies import distinct_choice, make_policy
from ssa_marl.training.autoregressive import ConflictFreeDistribution
from ssa_marl.training.config import TrainConfig

MASKING = "action_masking_study_corrected"
COORDINATION = "coordination_study"
M, K = 3, 4  # 3 sensors, 3 targets + the null action


def brute_force(logits: np.ndarray, masks: np.ndarray) -> dict[tuple[int, ...], float]:
    """Every joint action's probability by the chain rule, written out one sensor at a time."""
    out = {}
    for joint in itertools.product(range(K), repeat=M):
        p, taken = 1.0, set()
        for m, a in enumerate(joint):
            allowed = [k for k in range(K) if masks[m, k] and (k == 0 or k not in taken)]
            if not any(k > 0 for k in allowed) and 0 not in allowed:
                allowed = [0]  # nothing left: the null action
            if a not in allowed:
                p = 0.0
                break
            z = sum(math.exp(logits[m, k]) for k in allowed)
            p *= math.exp(logits[m, a]) / z
            if a > 0:
                taken.add(a)
        out[joint] = p
    return out


def cases():
    rng = np.random.default_rng(3)
    for _ in range(6):
        logits = rng.normal(0, 1.5, (M, K))
        masks = rng.random((M, K)) < 0.7
        masks[:, 0] = rng.random(M) < 0.5  # the null action masked at times (wasted_action)
        yield logits, masks
    yield rng.normal(0, 1, (M, K)), np.array([[0, 1, 0, 0]] * M, bool)  # all want one target


def distribution(logits, masks, batch=1):
    dist = ConflictFreeDistribution([K] * M)
    flat = torch.as_tensor(np.tile(logits.reshape(1, -1), (batch, 1)), dtype=torch.float32)
    dist.proba_distribution(flat)
    dist.apply_masking(torch.as_tensor(np.tile(masks.reshape(1, -1), (batch, 1))))
    return dist


@pytest.mark.parametrize(("logits", "masks"), list(cases()))
def test_the_joint_log_probability_and_entropy_are_the_chain_rules(logits, masks):
    expected = brute_force(logits, masks)
    joints = list(expected)
    dist = distribution(logits, masks, batch=len(joints))
    log_p = dist.log_prob(torch.tensor(joints))
    probabilities = log_p.exp().double().numpy()
    np.testing.assert_allclose(probabilities, [expected[j] for j in joints], atol=1e-6)
    assert probabilities.sum() == pytest.approx(1.0, abs=1e-5)
    # entropy() after log_prob: the conditional entropies of those joint actions, whose
    # expectation is the joint entropy
    estimate = dist.entropy().double().numpy()
    p = np.array([expected[j] for j in joints])
    joint_entropy = -sum(q * math.log(q) for q in p if q > 0)
    assert float((p * estimate).sum()) == pytest.approx(joint_entropy, rel=1e-4)


@pytest.mark.parametrize(("logits", "masks"), list(cases())[:3])
def test_draws_follow_the_joint_distribution_and_never_repeat_a_target(logits, masks):
    expected = brute_force(logits, masks)
    torch.manual_seed(0)
    draws = distribution(logits, masks, batch=20_000).sample().numpy()
    targets = np.sort(draws, axis=1)
    assert not ((targets[:, 1:] == targets[:, :-1]) & (targets[:, 1:] > 0)).any()
    counts = {}
    for row in map(tuple, draws.tolist()):
        counts[row] = counts.get(row, 0) + 1
    for joint, p in expected.items():  # 4 standard errors of 20,000 draws
        assert counts.get(joint, 0) / 20_000 == pytest.approx(p, abs=4 * math.sqrt(p / 2e4) + 1e-9)
    # the numpy rule that sb3:DIR acts by draws the same distribution
    numpy_draws = distinct_choice(np.tile(logits, (20_000, 1, 1)), np.tile(masks, (20_000, 1, 1)),
                                  False, np.random.default_rng(1))  # fmt: skip
    for joint, p in expected.items():
        share = float(np.all(numpy_draws == joint, axis=1).mean())
        assert share == pytest.approx(p, abs=4 * math.sqrt(p / 2e4) + 1e-9)


@pytest.mark.parametrize(("logits", "masks"), list(cases()))
def test_the_mode_is_the_sensor_by_sensor_best_and_numpy_agrees(logits, masks):
    mode = distribution(logits, masks).mode().numpy()[0]
    taken: set[int] = set()
    for m, a in enumerate(mode):  # each sensor's best among what the sensors before it left
        allowed = [k for k in range(K) if masks[m, k] and (k == 0 or k not in taken)]
        allowed = allowed if any(k > 0 for k in allowed) or 0 in allowed else [0]
        assert a == max(allowed, key=lambda k: logits[m, k])
        taken.add(int(a)) if a > 0 else None
    chosen = distinct_choice(logits[None], masks[None], True, np.random.default_rng(0))
    np.testing.assert_array_equal(chosen[0], mode)


def test_a_duplicate_has_no_probability_and_the_gradients_stay_finite():
    logits = torch.zeros(2, M * K, requires_grad=True)
    dist = ConflictFreeDistribution([K] * M).proba_distribution(logits)
    dist.apply_masking(None)
    log_p = dist.log_prob(torch.tensor([[1, 1, 0], [1, 2, 3]]))
    assert log_p[0] < -1e7  # two sensors on target 1
    assert log_p[1].item() == pytest.approx(math.log(1 / 4 * 1 / 3 * 1 / 2), rel=1e-6)
    log_p[1].backward()
    assert torch.isfinite(logits.grad).all() and logits.grad.abs().sum() > 0
    with pytest.raises(ValueError, match="same action size"):
        ConflictFreeDistribution([4, 5])


def test_the_configuration_refuses_what_the_head_cannot_do():
    for scheme, algo in (("decentralised", "maskable_ppo"), ("centralised", "ppo")):
        with pytest.raises(TrainingError, match="--net autoregressive"):
            TrainConfig(MASKING, scheme, algo=algo, net="autoregressive")
    config = TrainConfig(MASKING, "centralised", net="autoregressive")
    assert config.resolved_hyper["net_arch"] == [64, 64]  # the target-scoring network's


def test_trained_it_tasks_no_target_twice_and_loads_as_sb3(tmp_path, capsys):
    """Nine sensors over four targets in view: a product of independent heads doubles up often,
    the conflict-free head never (in episodes, sampled or not)."""
    small = ["--set", "targets.count=4", "--set", "horizon_steps=10"]
    base = ["train", COORDINATION, "--scheme", "centralised", *small, "--timesteps", "128",
            "--hyper", "rollout_steps=64", "--hyper", "batch_size=32", "--quiet"]  # fmt: skip
    out, plain = tmp_path / "ar", tmp_path / "ts"
    assert main([*base, "--net", "autoregressive", "--out", str(out)]) == 0
    assert main([*base, "--net", "target_scoring", "--out", str(plain)]) == 0
    record = yaml.safe_load((out / "train.yaml").read_text())
    assert record["net"] == "autoregressive"
    from ssa_marl.scenario import load_scenario

    scenario = load_scenario(COORDINATION, {"targets.count": 4, "horizon_steps": 10})

    def duplicates(spec):
        rows = run_episodes(scenario, spec, "centralised", [5, 6, 7])
        return float(np.mean([metrics["duplicate_tasking_fraction"] for metrics, _ in rows]))

    for spec in (f"sb3:{out}", f"sb3:{out}?deterministic=false"):
        assert duplicates(spec) == 0.0
    assert duplicates(f"sb3:{plain}?deterministic=false") > 0.05  # what the head prevents
    policy = make_policy(f"sb3:{out}")
    assert policy.conflict_free and policy.size_free and policy.centralised_only
    # size free: the same weights task a catalogue of 8 without doubling up
    larger = load_scenario(COORDINATION, {"targets.count": 12, "horizon_steps": 5})
    rows = run_episodes(larger, f"sb3:{out}", "centralised", [1, 2])
    assert all(metrics["duplicate_tasking_fraction"] == 0.0 for metrics, _ in rows)


def test_pretraining_needs_a_conflict_free_teacher(tmp_path, capsys):
    base = ["train", COORDINATION, "--scheme", "centralised", "--net", "autoregressive",
            "--set", "targets.count=4", "--set", "horizon_steps=10", "--timesteps", "32",
            "--hyper", "rollout_steps=32", "--quiet", "--pretrain-steps", "40",
            "--pretrain-epochs", "4"]  # fmt: skip
    assert main([*base, "--pretrain", "greedy", "--out", str(tmp_path / "g")]) == 2
    assert "two sensors on one target" in capsys.readouterr().err
    assert main([*base, "--pretrain", "coordinated_greedy", "--out", str(tmp_path / "c")]) == 0
    result = yaml.safe_load((tmp_path / "c" / "train.yaml").read_text())["pretrain_result"]
    assert result["samples"] == 40 and result["nontrivial_agreement"] > 0.5
