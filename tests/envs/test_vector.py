"""Vector envs over batched worlds: the same entries as the copies they replace, bit for bit
(both schemes, auto-reset, early termination), Gymnasium's VectorEnv, SB3's VecEnv API and a
MaskablePPO smoke run."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest

import ssa_marl
from ssa_marl.envs.engine import BatchedTaskers
from ssa_marl.envs.tasker import CentralisedTasker

pytest.importorskip("stable_baselines3")

from stable_baselines3.common.monitor import Monitor

from ssa_marl.training import make_vec_env, vector_env

TERMINATING = ("environment_encoding_study_corrected",
               {"targets.count": 6, "horizon_steps": 35, "terminate_when_all_lost": True,
                "custody_threshold_km2": 30.0})  # fmt: skip
MASKING = ("action_masking_study_corrected", {"targets.count": 7, "horizon_steps": 9})
CONSTRAINED = ("tle_catalogue_study",  # night at Socorro, day at Maui and Diego Garcia; radars
               {"targets.count": 13, "horizon_steps": 9, "epoch": "2006-06-26T04:00:00Z",
                "sensors.sites[0].constraints": {"kind": "radar", "max_range_km": 5000.0},
                "sensors.sites[1].constraints": {"kind": "radar", "azimuth_deg": [300, 60]},
                **{f"sensors.sites[{i}].constraints": {"kind": "optical"}
                   for i in (2, 3, 4)}})  # fmt: skip


def same_infos(a: dict, b: dict) -> None:
    assert set(a) == set(b)
    for key, value in a.items():
        if key == "episode":
            assert {k: v for k, v in value.items() if k != "t"} == {
                k: v for k, v in b[key].items() if k != "t"
            }
        else:
            assert np.array_equal(value, b[key]), key


@pytest.mark.parametrize(
    ("case", "kwargs"),
    [
        (TERMINATING, {"scheme": "centralised"}),
        (TERMINATING, {"scheme": "decentralised", "agent_id": True}),
        (MASKING, {"scheme": "decentralised", "critic": "state"}),
        (MASKING, {"scheme": "centralised"}),
        (CONSTRAINED, {"scheme": "centralised"}),
    ],
)
def test_batched_copies_are_the_copies_bit_for_bit(case, kwargs):
    name, overrides = case
    envs = [make_vec_env(name, num_envs=4, seed=7, overrides=overrides, batched=b, **kwargs)
            for b in (False, True)]  # fmt: skip
    plain, batched = envs
    assert plain.num_envs == batched.num_envs
    assert plain.observation_space == batched.observation_space
    assert np.array_equal(plain.reset(), batched.reset())
    for a, b in zip(plain.reset_infos, batched.reset_infos, strict=True):
        same_infos(a, b)
    rng = np.random.default_rng(1)
    episodes = 0
    for _ in range(70):
        masks = np.stack(plain.env_method("action_masks"))  # [entries, M * (N + 1) or N + 1]
        assert np.array_equal(masks, np.stack(batched.env_method("action_masks")))
        per_sensor = masks.reshape(plain.num_envs, -1, overrides["targets.count"] + 1)
        actions = np.array(
            [[rng.choice(np.flatnonzero(m)) if rng.random() < 0.9 else rng.integers(m.size)
              for m in entry] for entry in per_sensor]
        )  # fmt: skip
        if kwargs["scheme"] == "decentralised":
            actions = actions[:, 0]
        out_p, out_b = plain.step(actions), batched.step(actions)
        for x, y in zip(out_p[:3], out_b[:3], strict=True):
            assert np.array_equal(x, y) and x.dtype == y.dtype
        for a, b in zip(out_p[3], out_b[3], strict=True):
            same_infos(a, b)
        episodes += int(out_p[2].sum())
    assert episodes >= 8  # several auto-resets, early terminations included
    assert plain.get_attr("invalid_actions") == batched.get_attr("invalid_actions")
    assert sum(batched.get_attr("invalid_actions")) > 0  # unmasked requests were counted


def test_gymnasium_make_vec_gives_the_taskers():
    name, overrides = TERMINATING
    vec = gymnasium.make_vec("ssa_marl/CentralisedTasker-v1", num_envs=3,
                             vectorization_mode="vector_entry_point", scenario=name,
                             overrides=overrides)  # fmt: skip
    taskers = [
        CentralisedTasker(ssa_marl.parallel_env(name, overrides=overrides)) for _ in range(3)
    ]
    obs, infos = vec.reset(seed=5)
    for i, t in enumerate(taskers):
        o, _ = t.reset(seed=5 + i)
        assert np.array_equal(obs[i], o)
    rng, ends = np.random.default_rng(2), 0
    for _ in range(60):
        masks = vec.action_masks()
        actions = np.array([[rng.choice(np.flatnonzero(m))] for m in masks])
        obs, rewards, terminated, truncated, infos = vec.step(actions)
        for i, t in enumerate(taskers):
            o, r, te, tr, _ = t.step(actions[i])
            assert (r, te, tr) == (rewards[i], terminated[i], truncated[i])
            if te or tr:
                ends += 1
                assert np.array_equal(infos["final_obs"][i], o) and infos["_final_obs"][i]
                o, _ = t.reset()
            assert np.array_equal(obs[i], o)
    assert ends >= 4
    assert vec.single_action_space == taskers[0].action_space


def test_the_vec_env_api_and_errors():
    vec = vector_env(*MASKING[:1], 3, scheme="centralised", seed=4, overrides=MASKING[1])
    assert vec.seed(10) == [10, 11, 12]
    vec.reset()
    assert len(vec.env_method("action_masks")) == 3 and vec.has_attr("action_masks")
    assert vec.env_is_wrapped(Monitor) == [True] * 3
    assert vec.get_attr("scenario")[0].num_targets == 7
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        vec.get_attr("nope")
    vec.set_attr("note", "x", indices=[1])
    assert vec.has_attr("note") and vec.get_attr("note", indices=[1]) == ["x"]
    with pytest.raises(AttributeError, match="read-only"):
        vec.set_attr("invalid_actions", 0)
    engine = BatchedTaskers(MASKING[0], 2, {**MASKING[1], "masks.on_invalid_action": "raise"})
    engine.reset([0, 1])
    bad = np.array([[0, 0, 0], [0, 0, 0]])
    bad[1, 2] = int(np.flatnonzero(~engine.masks[1, :, 2])[0])
    with pytest.raises(ValueError, match=r"copy 1: sensor_2: action \d+ is masked"):
        engine.step(bad)
    with pytest.raises(ValueError, match=r"copy 0: sensor_0: action must be an integer in 0\.\.7"):
        engine.step(np.full((2, 3), 8))
    with pytest.raises(ValueError, match=r"shape \(2, 3\) \(one per sensor of each copy\)"):
        engine.step(np.zeros((3, 3), int))
    with pytest.raises(ValueError, match="subprocess does not apply"):
        make_vec_env(MASKING[0], scheme="centralised", batched=True, subprocess=True)


@pytest.mark.parametrize("scheme", ["centralised", "decentralised"])
def test_maskable_ppo_learns_on_the_batched_env(scheme):
    torch = pytest.importorskip("torch")
    from sb3_contrib import MaskablePPO

    torch.set_num_threads(1)
    vec = vector_env(MASKING[0], 8, scheme=scheme, overrides=MASKING[1])
    model = MaskablePPO(
        "MlpPolicy", vec, n_steps=16, batch_size=32, n_epochs=1, seed=0, device="cpu"
    )
    model.learn(total_timesteps=256)
    assert model.num_timesteps >= 256
    assert sum(vec.get_attr("invalid_actions") if scheme == "centralised"
               else vec.copies.get_attr("invalid_actions")) == 0  # fmt: skip


def test_training_on_the_batched_env_is_training_on_the_copies(tmp_path):
    torch = pytest.importorskip("torch")
    from ssa_marl.cli import main
    from ssa_marl.experiments.training_runs import PROGRESS_FILE

    torch.set_num_threads(1)
    args = ["train", MASKING[0], "--scheme", "decentralised", "--timesteps", "96", "--num-envs",
            "4", "--hyper", "rollout_steps=48", "--hyper", "batch_size=24", "--hyper",
            "n_epochs=1", "--set", "targets.count=7", "--set", "horizon_steps=9",
            "--quiet"]  # fmt: skip
    assert main([*args, "--out", str(tmp_path / "plain")]) == 0
    assert main([*args, "--batched", "--out", str(tmp_path / "batched")]) == 0
    from ssa_marl.training.loading import TrainedRun, load_model

    models = [load_model(TrainedRun.from_path(tmp_path / k)) for k in ("plain", "batched")]
    for a, b in zip(models[0].policy.parameters(), models[1].policy.parameters(), strict=True):
        assert torch.equal(a, b)  # the same rollouts, so the same updates
    rows = [
        (tmp_path / k / PROGRESS_FILE).read_text().splitlines()[1] for k in ("plain", "batched")
    ]
    returns = [row.split(",")[1] for row in rows]
    assert returns[0] == returns[1]
    assert main([*args, "--batched", "--subprocess", "--out", str(tmp_path / "x")]) == 2


def test_compare_in_batches_writes_the_same_rows(tmp_path):
    import json

    from ssa_marl.experiments import compare
    from ssa_marl.scenario import load_scenario

    name, overrides = TERMINATING
    scenario = load_scenario(name, overrides)
    policies = ["random", "greedy", "coordinated_greedy", "forecast_greedy"]
    rows = {}
    for batch in (1, 3):
        out = tmp_path / f"b{batch}"
        compare(scenario, policies, ["decentralised", "centralised"], 5, 9, out, batch=batch,
                progress=False)  # fmt: skip
        table = {}
        for line in (out / "episodes.jsonl").read_text().splitlines():
            row = json.loads(line)
            row.pop("wall_time_s")
            table[(row["policy"], row["scheme"], row["episode"])] = row
        rows[batch] = table
    assert len(rows[1]) == 35 and rows[1] == rows[3]
    assert min(r["steps"] for r in rows[1].values()) < 35  # early terminations were batched too


@pytest.mark.parametrize("scheme", ["centralised", "decentralised"])
def test_vec_env_conformance_spaces_masks_and_seeds(scheme):
    name, overrides = MASKING
    vec = vector_env(name, 3, scheme=scheme, seed=2, overrides=overrides)
    first = vec.reset()
    entries = 3 if scheme == "centralised" else 9
    assert vec.num_envs == entries and first.shape == (entries, *vec.observation_space.shape)
    assert first.dtype == np.float32 and all(vec.observation_space.contains(o) for o in first)
    masks = vec.action_masks()
    width = 3 * 8 if scheme == "centralised" else 8
    assert masks.shape == (entries, width) and masks.dtype == bool
    sizes = [8] * (3 if scheme == "centralised" else 1)
    assert (masks.reshape(entries, -1, 8).any(axis=2)).all()  # every sensor can act
    rng = np.random.default_rng(0)
    for _ in range(12):  # past the horizon of 9: auto-reset
        per_sensor = vec.action_masks().reshape(entries, -1, 8)
        actions = np.array([[rng.choice(np.flatnonzero(m)) for m in entry] for entry in per_sensor])
        actions = actions if scheme == "centralised" else actions[:, 0]
        assert all(vec.action_space.contains(a) for a in actions)
        obs, rewards, dones, infos = vec.step(actions)
        assert rewards.dtype == np.float32 and dones.dtype == bool
        assert all(vec.observation_space.contains(o) for o in obs)
        for done, info in zip(dones, infos, strict=True):
            assert ("terminal_observation" in info) == bool(done)
    assert list(vec.action_space.nvec if scheme == "centralised" else [vec.action_space.n]) == (
        sizes
    )
    vec.seed(2)
    assert np.array_equal(vec.reset(), first)  # the same seeds, the same starts
    vec.seed(3)
    assert not np.array_equal(vec.reset(), first)


def test_resetting_some_copies_leaves_the_others_and_bad_copies_are_refused():
    name, overrides = MASKING
    engine = BatchedTaskers(name, 3, overrides)
    engine.reset([0, 1, 2])
    engine.step(np.zeros((3, 3), int))
    engine.reset([7], copies=[1])
    assert [engine.world(i).step for i in range(3)] == [1, 0, 1]
    fresh = BatchedTaskers(name, 1, overrides)
    fresh.reset([7])
    np.testing.assert_array_equal(engine.states[1], fresh.states[0])  # copy 1 seeded 7
    for bad in ([3], [0, 0], [-1]):
        with pytest.raises(ValueError, match=r"distinct indices in 0\.\.2"):
            engine.reset(copies=bad)
    with pytest.raises(ValueError, match="one seed per copy reset: 2, got 1"):
        engine.reset([1], copies=[0, 2])
