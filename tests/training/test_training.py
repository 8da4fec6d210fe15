"""Training (the `train` extra): vector envs of both schemes, SB3 clients, ssa-marl train,
trained models as policies. Budgets are a few hundred steps."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

pytest.importorskip("stable_baselines3")
pytest.importorskip("sb3_contrib")

import torch
from sb3_contrib import MaskablePPO
from stable_baselines3 import PPO

import ssa_marl
from ssa_marl.cli import main
from ssa_marl.envs import centralised_tasker
from ssa_marl.errors import TrainingError
from ssa_marl.experiments import run_episode, run_episodes
from ssa_marl.experiments.training_runs import checkpoints
from ssa_marl.policies import make_policy
from ssa_marl.policies.base import masked_choice
from ssa_marl.scenario import load_scenario
from ssa_marl.training import make_vec_env
from ssa_marl.training.agents import with_agent_ids
from ssa_marl.training.config import TrainConfig
from ssa_marl.training.policy import SB3Policy
from ssa_marl.training.train import train

MASKING = "action_masking_study_corrected"
SMALL = {"targets.count": 10, "horizon_steps": 20}
ENCODING = "environment_encoding_study_corrected"
ENCODING_SMALL = {"targets.count": 6, "horizon_steps": 20}
TINY_HYPER = {"rollout_steps": 64, "batch_size": 64, "n_epochs": 1}


def masked_random(masks, rng):
    return np.array([rng.choice(np.flatnonzero(m)) for m in masks])


# -- vector envs ------------------------------------------------------------------------------


@pytest.mark.parametrize("scheme", ["centralised", "decentralised"])
def test_copy_i_reproduces_the_single_env_seeded_with_seed_plus_i(scheme):
    vec = make_vec_env(MASKING, scheme=scheme, num_envs=2, seed=5, overrides=SMALL)
    obs = vec.reset()
    m = 3 if scheme == "decentralised" else 1
    for i in range(2):
        penv = ssa_marl.parallel_env(MASKING, overrides=SMALL)
        penv.reset(seed=5 + i)
        expected = penv.agent_observations() if scheme == "decentralised" else penv.state()[None]
        np.testing.assert_array_equal(obs[i * m : (i + 1) * m], expected)
    vec.close()


def test_decentralised_entries_are_the_agents_of_each_copy():
    vec = make_vec_env(MASKING, scheme="decentralised", num_envs=2, seed=0, overrides=SMALL)
    assert vec.num_envs == 6 and vec.action_space == ssa_marl_discrete(11)
    obs = vec.reset()
    rng = np.random.default_rng(0)
    mirror = [ssa_marl.parallel_env(MASKING, overrides=SMALL) for _ in range(2)]
    for i, penv in enumerate(mirror):
        penv.reset(seed=i)
    for _ in range(25):  # past the end of the 20-step episode: auto-reset
        masks = vec.action_masks()
        assert masks.shape == (6, 11) and masks.dtype == bool
        for i, penv in enumerate(mirror):
            np.testing.assert_array_equal(masks[3 * i : 3 * i + 3], penv.mask.T)
        assert vec.env_method("action_masks", indices=[4])[0].tolist() == masks[4].tolist()
        actions = masked_random(masks, rng)
        obs, rewards, dones, infos = vec.step(actions)
        for i, penv in enumerate(mirror):
            _, r, _, truncs, _ = penv.step({f"sensor_{k}": actions[3 * i + k] for k in range(3)})
            assert rewards[3 * i : 3 * i + 3].tolist() == pytest.approx(list(r.values()))
            if truncs["sensor_0"]:
                assert dones[3 * i : 3 * i + 3].all()
                for k in range(3):
                    info = infos[3 * i + k]
                    assert info["TimeLimit.truncated"]
                    np.testing.assert_array_equal(
                        info["terminal_observation"], penv.agent_observations()[k]
                    )
                assert "episode" in infos[3 * i] and "episode" not in infos[3 * i + 1]
                assert infos[3 * i]["episode"]["l"] == 20
                penv.reset()
            np.testing.assert_array_equal(obs[3 * i : 3 * i + 3], penv.agent_observations())
    assert vec.get_attr("invalid_actions") == [0] * 6
    assert vec.has_attr("action_masks") and vec.has_attr("invalid_actions")
    vec.set_attr("invalid_actions", 7, indices=[0])
    assert vec.get_attr("invalid_actions", indices=[0, 1, 2, 3]) == [7, 7, 7, 0]
    vec.close()


def ssa_marl_discrete(n):
    import gymnasium

    return gymnasium.spaces.Discrete(n)


def test_agent_id_appends_a_one_hot_sensor_id():
    vec = make_vec_env(MASKING, scheme="decentralised", overrides=SMALL, agent_id=True)
    obs = vec.reset()
    penv = ssa_marl.parallel_env(MASKING, overrides=SMALL)
    penv.reset(seed=0)
    np.testing.assert_array_equal(obs, with_agent_ids(penv.agent_observations()))
    np.testing.assert_array_equal(obs[:, -3:], np.eye(3))
    vec.close()


def test_subprocess_copies_step_like_local_ones():
    kwargs = {"scheme": "decentralised", "num_envs": 2, "seed": 3, "overrides": SMALL}
    local, remote = (
        make_vec_env(MASKING, **kwargs),
        make_vec_env(MASKING, subprocess=True, **kwargs),
    )
    np.testing.assert_array_equal(local.reset(), remote.reset())
    rng = np.random.default_rng(1)
    for _ in range(22):
        masks = local.action_masks()
        np.testing.assert_array_equal(masks, remote.action_masks())
        actions = masked_random(masks, rng)
        a, b = local.step(actions), remote.step(actions)
        for x, y in zip(a[:3], b[:3], strict=True):
            np.testing.assert_array_equal(x, y)
    assert remote.get_attr("invalid_actions") == [0] * 6
    local.close()
    remote.close()


def test_bad_vec_env_arguments():
    with pytest.raises(ValueError, match="scheme"):
        make_vec_env(MASKING, scheme="both")
    with pytest.raises(ValueError, match="num_envs"):
        make_vec_env(MASKING, scheme="centralised", num_envs=0)
    with pytest.raises(ValueError, match="agent_id"):
        make_vec_env(MASKING, scheme="centralised", agent_id=True)


# -- stock SB3 clients -------------------------------------------------------------------------


@pytest.mark.parametrize("scheme", ["centralised", "decentralised"])
def test_maskable_ppo_trains_unmodified_and_never_violates_a_mask(scheme):
    vec = make_vec_env(MASKING, scheme=scheme, num_envs=2, overrides=SMALL)
    model = MaskablePPO("MlpPolicy", vec, n_steps=64, batch_size=64, n_epochs=1, seed=0)
    model.learn(total_timesteps=600)
    assert model.num_timesteps >= 600
    assert vec.get_attr("invalid_actions") == [0] * vec.num_envs  # masks enforced
    assert len(model.ep_info_buffer) > 0  # episodes ended and were recorded
    vec.close()


@pytest.mark.parametrize("scheme", ["centralised", "decentralised"])
def test_plain_ppo_with_a_seed_trains_and_its_masked_requests_are_counted(scheme):
    vec = make_vec_env(MASKING, scheme=scheme, num_envs=2, overrides=SMALL)
    model = PPO("MlpPolicy", vec, n_steps=64, batch_size=64, n_epochs=1, seed=0)
    model.learn(total_timesteps=400)
    assert sum(vec.get_attr("invalid_actions")) > 0  # unmasked sampling: refused, counted
    vec.close()


# -- ssa-marl train ----------------------------------------------------------------------------


def small_config(**kwargs):
    base = {
        "scenario": MASKING,
        "scheme": "decentralised",
        "timesteps": 128,
        "overrides": dict(SMALL),
        "hyper": dict(TINY_HYPER),
        "checkpoint_every": 64,
        "net": "mlp",  # the fixed-size network: what a scenario of another size must be refused by
    }
    return TrainConfig(**{**base, **kwargs})


def parameters(path):
    model = MaskablePPO.load(path, device="cpu")
    return {k: v.clone() for k, v in model.policy.state_dict().items()}


def test_same_seed_same_final_parameters(tmp_path):
    train(small_config(), tmp_path / "a", progress=False)
    train(small_config(), tmp_path / "b", progress=False)
    train(small_config(seed=1), tmp_path / "c", progress=False)
    a, b, c = (parameters(tmp_path / x / "model.zip") for x in "abc")
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert not all(torch.equal(a[k], c[k]) for k in a)


def test_train_writes_its_run_directory(tmp_path):
    out = tmp_path / "run"
    result = train(small_config(scheme="centralised"), out, progress=False, command=["x"])
    assert result.env_steps >= 128
    for name in ("model.zip", "train.yaml", "progress.csv", "learning_curve.png"):
        assert (out / name).is_file(), name
    assert any((out / "tensorboard").iterdir())
    assert [s for s, _ in checkpoints(out)][:2] == [64, 128]
    record = yaml.safe_load((out / "train.yaml").read_text())
    assert record["status"] == "finished" and record["env_steps"] == result.env_steps
    assert record["scheme"] == "centralised" and record["algo"] == "maskable_ppo"
    assert record["scenario"]["targets"]["count"] == 10
    assert record["hyper"]["rollout_steps"] == 64 and record["hyper"]["gamma"] == 0.99
    assert record["versions"]["stable-baselines3"] == "2.9.2"
    header = (out / "progress.csv").read_text().splitlines()[0].split(",")
    for column in ("time/env_steps", "rollout/ep_rew_mean", "rollout/ep_final_mean_trace_pos_km2"):
        assert column in header


def test_resume_continues_and_other_configurations_are_refused(tmp_path):
    out = tmp_path / "run"
    train(small_config(timesteps=64), out, progress=False)
    with pytest.raises(TrainingError, match=r"another configuration.*gamma"):
        train(small_config(hyper={**TINY_HYPER, "gamma": 0.5}), out, progress=False)
    assert train(small_config(timesteps=64), out, progress=False).already_finished
    result = train(small_config(timesteps=192), out, resume=True, progress=False)
    assert result.resumed_from is not None and result.env_steps == 192  # not 64 + 192
    rows = (out / "progress.csv").read_text().splitlines()[1:]
    steps = [float(r.split(",")[0]) for r in rows]
    assert steps == sorted(steps) and steps[0] == 64  # the first run's rows kept, in order


def test_interrupted_training_leaves_a_checkpoint_that_resumes(tmp_path, monkeypatch):
    out = tmp_path / "run"
    calls = {"n": 0}
    original = MaskablePPO.train

    def interrupt_on_second_update(self):
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt
        return original(self)

    monkeypatch.setattr(MaskablePPO, "train", interrupt_on_second_update)
    from ssa_marl.experiments.training_runs import TrainingInterrupted

    with pytest.raises(TrainingInterrupted) as caught:
        train(small_config(timesteps=640, checkpoint_every=10_000), out, progress=False)
    monkeypatch.setattr(MaskablePPO, "train", original)
    assert caught.value.checkpoint.exists() and caught.value.env_steps == 128
    assert yaml.safe_load((out / "train.yaml").read_text())["status"] == "interrupted"
    MaskablePPO.load(caught.value.checkpoint)  # usable
    with pytest.raises(TrainingError, match="--resume"):
        train(small_config(timesteps=640, checkpoint_every=10_000), out, progress=False)
    result = train(
        small_config(timesteps=256, checkpoint_every=10_000), out, resume=True, progress=False
    )
    assert result.resumed_from == caught.value.checkpoint and result.env_steps == 256


@pytest.mark.parametrize(
    ("argv", "phrase"),
    [
        (["--algo", "dqn"], "--algo must be one of ppo, maskable_ppo, maskable_recurrent_ppo"),
        (["--preset", "ch9"], "unknown preset 'ch9'; allowed: dissertation_ch3"),
        (["--hyper", "learning_rat=1e-3"], "did you mean 'learning_rate'"),
        (["--hyper", "gamma=2"], "gamma: got 2; allowed: a number in [0, 1]"),
        (["--hyper", "gamma"], "expected key=value"),
        (["--scheme", "both"], "--scheme must be one of decentralised, centralised"),
        (["--scheme", "centralised", "--agent-id"], "decentralised scheme only"),
        (["--net", "cnn"], "--net must be one of mlp, target_scoring"),
        (["--critic", "global"], "--critic must be one of local, state"),
        (["--scheme", "centralised", "--critic", "state"], "applies to the decentralised"),
        (["--net", "mlp", "--critic", "pooled_state"], "it needs --net target_scoring"),
        (["--hyper", "lstm_hidden_size=8"], "lstm_hidden_size needs a recurrent algorithm"),
        (["--algo", "maskable_recurrent_ppo", "--net", "target_scoring"], "need ppo or maskable"),
    ],
)
def test_train_usage_errors(argv, phrase, tmp_path, capsys):
    args = ["train", MASKING, "--scheme", "decentralised", "--out", str(tmp_path / "x"), *argv]
    assert main([*args, "--quiet"]) == 2
    assert phrase in capsys.readouterr().err


def test_train_cli_refuses_a_directory_of_another_run(tmp_path, capsys):
    out = tmp_path / "run"
    base = ["train", MASKING, "--set", "targets.count=6", "--set", "horizon_steps=8", "--quiet",
            "--timesteps", "64", "--hyper", "rollout_steps=32", "--hyper", "batch_size=32",
            "--hyper", "learning_rate=1e-4", "--out", str(out)]  # fmt: skip
    assert main([*base, "--scheme", "decentralised"]) == 0
    assert f"sb3:{out}" in capsys.readouterr().out
    assert yaml.safe_load((out / "train.yaml").read_text())["hyper"]["learning_rate"] == 1e-4
    assert main([*base, "--scheme", "centralised"]) == 2
    assert "another configuration: scheme" in capsys.readouterr().err
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("mine")
    assert main([*base[:-1], str(tmp_path / "other"), "--scheme", "centralised"]) == 2
    assert "not a training directory" in capsys.readouterr().err


def test_presets_hold_the_dissertation_tables():
    ch3 = small_config(preset="dissertation_ch3", hyper={}).resolved_hyper
    assert (ch3["net_arch"], ch3["activation"], ch3["clip_range"], ch3["gamma"]) == (
        [450],
        "tanh",
        0.3,
        0.9,
    )
    assert (ch3["learning_rate"], ch3["rollout_steps"], ch3["batch_size"]) == (1e-5, 4000, 128)
    config = small_config(preset="dissertation_ch3", hyper={}, num_envs=3)
    assert config.n_steps() == 1334  # 4000 environment steps per update over 3 copies
    ch5 = small_config(preset="dissertation_ch5", hyper={"learning_rate": 1e-6}).resolved_hyper
    assert ch5["net_arch"] == [250, 100] and ch5["learning_rate"] == 1e-6


# -- trained models as policies -----------------------------------------------------------------


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    root = tmp_path_factory.mktemp("trained")
    runs = {}
    for scheme, agent_id in (
        ("decentralised", False),
        ("decentralised", True),
        ("centralised", False),
    ):
        out = root / f"{scheme}{'_id' if agent_id else ''}"
        train(small_config(scheme=scheme, agent_id=agent_id, timesteps=128), out, progress=False)
        runs[(scheme, agent_id)] = out
    return runs


@pytest.mark.parametrize(
    "key", [("decentralised", False), ("decentralised", True), ("centralised", False)]
)
def test_a_reloaded_model_acts_as_the_trained_one(trained, key):
    """SB3Policy == MaskablePPO.predict(deterministic=True, masks) on every step of an episode."""
    scheme, agent_id = key
    model = MaskablePPO.load(trained[key] / "model.zip", device="cpu")
    policy = make_policy(f"sb3:{trained[key]}")
    policy.reset(0)
    tasker = centralised_tasker(MASKING, overrides=SMALL)
    obs, info = tasker.reset(seed=4)
    done, steps = False, 0
    while not done:
        masks = tasker.action_masks().reshape(3, -1)
        if scheme == "centralised":
            expected, _ = model.predict(obs, action_masks=masks.ravel(), deterministic=True)
        else:
            x = info["agent_observations"]
            expected, _ = model.predict(
                with_agent_ids(x) if agent_id else x, action_masks=masks, deterministic=True
            )
        actions = policy.act_joint(obs, masks, info)
        np.testing.assert_array_equal(actions, expected)
        obs, _, terminated, truncated, info = tasker.step(actions)
        done, steps = terminated or truncated, steps + 1
    assert steps == 20


def test_stochastic_sb3_policy_is_seeded_and_never_picks_a_masked_action(trained):
    policy = make_policy(f"sb3:{trained[('decentralised', False)]}?deterministic=false")
    assert isinstance(policy, SB3Policy) and not policy.deterministic
    rng = np.random.default_rng(0)
    logits = rng.normal(size=(4000, 6))
    masks = rng.random((4000, 6)) < 0.5
    masks[:, 0] = True
    draws = masked_choice(logits, masks, False, np.random.default_rng(1))
    assert masks[np.arange(4000), draws].all()
    again = masked_choice(logits, masks, False, np.random.default_rng(1))
    np.testing.assert_array_equal(draws, again)
    # the frequencies follow the masked softmax
    row = np.array([[0.0, 1.0, 2.0, -1.0]])
    counts = np.bincount(
        [masked_choice(row, np.array([[1, 1, 0, 1]], bool), False, rng)[0] for _ in range(6000)],
        minlength=4,
    )
    p = np.exp([0.0, 1.0, -1.0]) / np.exp([0.0, 1.0, -1.0]).sum()
    np.testing.assert_allclose(counts[[0, 1, 3]] / 6000, p, atol=0.02)
    assert counts[2] == 0


def test_sb3_policies_run_in_both_schemes_and_refuse_what_does_not_fit(trained, tmp_path):
    scenario = load_scenario(MASKING, SMALL)
    spec = f"sb3:{trained[('decentralised', True)]}"
    for scheme in ("decentralised", "centralised"):
        metrics, _ = run_episode(scenario, spec, scheme, seed=2)
        assert metrics["steps"] == 20 and metrics["invalid_action_fraction"] == 0
    central = f"sb3:{trained[('centralised', False)]}"
    assert run_episode(scenario, central, "centralised", seed=2)[0]["steps"] == 20
    common = ["--set", "targets.count=10", "--set", "horizon_steps=20", "--episodes", "1",
              "--quiet", "--workers", "1"]  # fmt: skip
    assert main(["compare", MASKING, *common, "--policies", central, "--scheme",
                 "decentralised", "--out", str(tmp_path / "a")]) == 2  # fmt: skip
    assert main(["compare", MASKING, *common, "--policies", spec, "--set", "targets.count=11",
                 "--out", str(tmp_path / "b")]) == 2  # fmt: skip
    linear = ["--set", "observation.transform=linear"]  # trained with symlog: observes its own
    assert main(["compare", MASKING, *common, *linear, "--policies", spec,
                 "--out", str(tmp_path / "c")]) == 0  # fmt: skip
    assert main(["compare", MASKING, *common, "--policies", f"{spec},{central},greedy",
                 "--out", str(tmp_path / "d")]) == 0  # fmt: skip


@pytest.mark.parametrize("scheme", ["decentralised", "centralised"])
def test_a_model_observes_with_its_own_settings_whatever_the_scenario_observes(trained, scheme):
    """The same decisions, step by step, on a scenario that observes other features (and
    another transform): the model's observations are built from the world with its own."""
    spec = f"sb3:{trained[('decentralised', True)]}"
    other = {**SMALL, "observation.transform": "linear",
             "observation.features": ["covariance_trace", "staleness"]}  # fmt: skip
    decisions = []
    for overrides in (SMALL, other):
        actions: list[list[int]] = []
        run_episode(load_scenario(MASKING, overrides), spec, scheme, seed=3,
                    on_step=lambda env, a, actions=actions: actions.append(a.tolist()))  # fmt: skip
        decisions.append(actions)
    assert decisions[0] == decisions[1] and len(decisions[0]) == 20
    for deterministic in ("true", "false"):  # sampled: each instance with its own generator
        sampled = f"{spec}?deterministic={deterministic}"
        batched = run_episodes(load_scenario(MASKING, other), sampled, scheme, [3, 4])
        for seed, (_, series) in zip((3, 4), batched, strict=True):
            alone = run_episode(load_scenario(MASKING, SMALL), sampled, scheme, seed)[1]
            np.testing.assert_array_equal(series["mean_trace_pos_km2"], alone["mean_trace_pos_km2"])


def test_sb3_errors_name_both_sides(trained, capsys, tmp_path):
    spec = f"sb3:{trained[('decentralised', False)]}"
    assert main(["run", MASKING, "--set", "targets.count=12", "--policy", spec]) == 2
    err = capsys.readouterr().err
    assert "observations (70,)" in err and "observations (84,)" in err and "N = 12" in err
    central = f"sb3:{trained[('centralised', False)]}"
    small = ["--set", "targets.count=10", "--set", "horizon_steps=20"]
    assert main(["run", MASKING, *small, "--policy", central]) == 2
    assert "centralised only" in capsys.readouterr().err
    assert main(["run", MASKING, "--policy", f"sb3:{tmp_path / 'nothing'}"]) == 2
    assert "not found" in capsys.readouterr().err


def test_ppo_through_supersuit_on_the_default_env():
    """The stock supersuit recipe: unmasked PPO samples are refused (null), never an error."""
    supersuit = pytest.importorskip("supersuit")
    penv = ssa_marl.parallel_env(overrides=SMALL)
    flat = supersuit.observation_lambda_v0(
        penv, lambda obs, _space: obs["observation"], lambda space: space["observation"]
    )
    vec = supersuit.pettingzoo_env_to_vec_env_v1(flat)
    vec = supersuit.concat_vec_envs_v1(vec, 2, num_cpus=0, base_class="stable_baselines3")
    model = PPO("MlpPolicy", vec, n_steps=32, batch_size=32, n_epochs=1)
    model.learn(total_timesteps=256)
    actions, _ = model.predict(vec.reset())
    assert actions.shape == (6,) and np.all((actions >= 0) & (actions <= 10))
    vec.close()


def test_ctrl_c_on_the_cli_leaves_a_usable_checkpoint(tmp_path):
    """SIGINT to a running `ssa-marl train`: exit 130, status interrupted, a loadable checkpoint
    from which --resume continues."""
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "run"
    argv = [sys.executable, "-m", "ssa_marl.cli", "train", MASKING, "--scheme", "centralised",
            "--set", "targets.count=10", "--set", "horizon_steps=20", "--timesteps", "200000",
            "--hyper", "rollout_steps=64", "--hyper", "batch_size=64", "--hyper", "n_epochs=1",
            "--quiet", "--out", str(out)]  # fmt: skip
    process = subprocess.Popen(argv, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not (out / "progress.csv").exists() and time.monotonic() < deadline:
        time.sleep(0.2)  # training is under way once the first update is logged
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=120)
    assert process.returncode == 130, err
    assert "resume with the same command and --resume" in err
    record = yaml.safe_load((out / "train.yaml").read_text())
    assert record["status"] == "interrupted"
    (steps, path), *_ = reversed(checkpoints(out))
    assert steps == record["env_steps"] > 0
    MaskablePPO.load(path)
    resumed = subprocess.run(
        [*argv[:argv.index("200000")], str(steps + 64), *argv[argv.index("200000") + 1 :],
         "--resume"], capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert resumed.returncode == 0, resumed.stderr
    assert f"resumed from {path}" in resumed.stdout


@pytest.mark.parametrize(
    ("net", "critic"),
    [("mlp", "state"), ("target_scoring", "state"), ("target_scoring", "pooled_state")],
)
def test_a_state_critic_sees_the_state_and_the_actor_does_not(net, critic, tmp_path):
    out = tmp_path / net
    train(small_config(net=net, critic=critic, timesteps=64), out, progress=False)
    model = MaskablePPO.load(out / "model.zip", device="cpu")
    penv = ssa_marl.parallel_env(MASKING, overrides=SMALL)
    penv.reset(seed=0)
    agents, state = penv.agent_observations(), penv.state()
    full = torch.as_tensor(np.concatenate([agents, np.broadcast_to(state, (3, state.size))], 1))
    other = full.clone()
    other[:, agents.shape[1] :] += 1.0  # another global state, the same agent observations
    policy = model.policy
    with torch.no_grad():
        assert torch.equal(policy.get_distribution(full).distribution.logits,
                           policy.get_distribution(other).distribution.logits)  # fmt: skip
        assert not torch.allclose(policy.predict_values(full), policy.predict_values(other))
        logits = policy.action_logits(agents)  # the actor alone, as sb3: policies call it
        np.testing.assert_allclose(  # torch's Categorical keeps normalised logits
            torch.log_softmax(logits, -1).numpy(),
            policy.get_distribution(full).distribution.logits.numpy(),
            atol=1e-5,
        )
    scenario = load_scenario(MASKING, SMALL)
    for scheme in ("decentralised", "centralised"):
        assert run_episode(scenario, f"sb3:{out}", scheme, seed=1)[0]["steps"] == 20


def _last_counts(text: str) -> tuple[int, int]:
    """The last ``n/total`` a tqdm bar drew."""
    import re

    done, total = re.findall(r"(\d+)/(\d+) \[", text)[-1]
    return int(done), int(total)


def test_the_progress_bar_ends_at_its_total(tmp_path, capsys):
    """SB3 finishes the rollout that reaches the budget (here 100 steps in rollouts of 64): the
    bar's total is where training stops, and the bar ends there."""
    result = train(small_config(timesteps=100), tmp_path / "run", progress=True)
    done, total = _last_counts(capsys.readouterr().err)
    assert done == total == result.env_steps == 128
