"""The per-target observation layout and the target-scoring network (the `train` extra for the
network): positions, permutation equivariance, any catalogue size."""

from __future__ import annotations

import numpy as np
import pytest

import ssa_marl

MASKING = "action_masking_study_corrected"
ENCODING = "environment_encoding_study_corrected"


def world_observation(name, overrides, seed=2, steps=6):
    env = ssa_marl.parallel_env(name, overrides=overrides)
    observations, _ = env.reset(seed=seed)
    rng = np.random.default_rng(0)
    for _ in range(steps):
        observations, *_ = env.step(
            {a: int(rng.choice(np.flatnonzero(observations[a]["action_mask"]))) for a in env.agents}
        )
    return env


@pytest.mark.parametrize(
    ("name", "overrides"),
    [
        (MASKING, {"targets.count": 7}),
        (MASKING, {"targets.count": 5, "observation.share_other_sensors": True}),
        (ENCODING, {"targets.count": 6}),
        ("action_masking_study", {"targets.count": 4, "observation.features": ["action_mask",
         "covariance_trace", "visibility"], "sensors.sites": [{"name": "a", "lat_deg": 0,
         "lon_deg": 0}, {"name": "b", "lat_deg": 10, "lon_deg": 20}]}),
    ],
)  # fmt: skip
def test_the_agent_layout_partitions_the_vector(name, overrides):
    env = world_observation(name, overrides)
    for agent_id in (False, True):
        layout = env.observation_layout(agent_id)
        n = env.num_targets
        assert layout.target_index.shape[:2] == (1, n)
        used = np.concatenate([layout.target_index.ravel(), layout.context_index.ravel()])
        assert sorted(used.tolist()) == list(range(layout.size))  # every position exactly once
        assert len(layout.feature_names) == layout.target_index.shape[2]
        assert len(layout.context_names) == layout.context_index.shape[1]
    width = env.observation_space("sensor_0")["observation"].shape[0]
    assert env.observation_layout().size == width
    assert env.observation_layout(agent_id=True).size == width + env.num_sensors


def test_layout_positions_hold_each_targets_own_values():
    env = world_observation(MASKING, {"targets.count": 9, "observation.share_other_sensors": True})
    layout = env.observation_layout()
    names = list(layout.feature_names)
    diag = np.diagonal(env.world.bank.P, axis1=1, axis2=2)  # [N, 6]
    visible = (env.world.est_visibility > 0).astype(np.float32)  # [N, M]
    symlog = env.scenario.observation.transform == "symlog"
    scale = env.scenario.observation.scale_factors()["covariance_diagonals"]
    for m in range(3):
        per_target = layout.targets(env.agent_observations()[m])[0]  # [N, F]
        for i in range(6):
            expected = diag[:, i] * scale
            expected = np.sign(expected) * np.log1p(np.abs(expected)) if symlog else expected
            column = per_target[:, names.index(f"covariance_diagonals[{i}]")]
            np.testing.assert_allclose(column, expected.astype(np.float32), rtol=1e-6)
        others = [k for k in range(3) if k != m]
        np.testing.assert_array_equal(
            per_target[:, names.index("visibility_discrete")], visible[:, m]
        )
        for j, k in enumerate(others, start=1):
            np.testing.assert_array_equal(
                per_target[:, names.index(f"visibility_discrete@{j}")], visible[:, k]
            )
    state = env.state_layout()
    assert state.target_index.shape[:2] == (3, 9)
    for m in range(3):  # view m: the catalogue and sensor m's column
        per_target = state.targets(env.state())[m]
        np.testing.assert_array_equal(per_target[:, -1], visible[:, m])


def test_the_encoding_layout_keeps_the_null_mask_as_context():
    env = world_observation(ENCODING, {"targets.count": 5})
    layout = env.observation_layout(agent_id=True)
    obs = env.agent_observations()[0]
    mask = env.mask[:, 0].astype(np.float32)
    names = list(layout.feature_names)
    assert layout.context_names == ("action_mask[null]", "agent_id[0]")
    x = np.concatenate([obs, [1.0]])
    np.testing.assert_array_equal(layout.context(x)[0], [mask[0], 1.0])
    np.testing.assert_array_equal(layout.targets(x)[0][:, names.index("action_mask")], mask[1:])


# -- the network ---------------------------------------------------------------------------------


@pytest.fixture
def torch():
    pytest.importorskip("sb3_contrib")  # the train extra
    import torch

    return torch


def extractor(name, overrides, view, agent_id=False, seed=0):
    import torch

    from ssa_marl.scenario import load_scenario
    from ssa_marl.training.extractors import TargetScoringExtractor
    from ssa_marl.training.layouts import layout_spec

    torch.manual_seed(seed)
    scenario = load_scenario(name, overrides)
    spec = layout_spec(scenario.observation, scenario.num_sensors, view, agent_id)
    net = TargetScoringExtractor(spec, [16, 16], [16], torch.nn.Tanh)
    for p in net.parameters():  # larger weights than the (near-uniform) initial policy
        torch.nn.init.normal_(p, std=0.5)
    return net


@pytest.mark.parametrize("view", ["agent", "state"])
def test_scores_are_equivariant_to_permuting_the_targets(view, torch):
    overrides = {"targets.count": 8}
    env = world_observation(MASKING, overrides, steps=10)
    layout = env.observation_layout() if view == "agent" else env.state_layout()
    x = env.agent_observations()[:1] if view == "agent" else env.state()[None]
    net = extractor(MASKING, overrides, view)
    perm = np.random.default_rng(3).permutation(8)
    permuted = x.copy()
    # Move every target's values to the positions of target perm[n].
    for c in range(layout.target_index.shape[0]):
        permuted[:, layout.target_index[c, perm]] = x[:, layout.target_index[c]]
    with torch.no_grad():
        a = net.forward_actor(torch.as_tensor(x)).reshape(-1, 9).numpy()
        b = net.forward_actor(torch.as_tensor(permuted)).reshape(-1, 9).numpy()
        va = net.forward_critic(torch.as_tensor(x)).numpy()
        vb = net.forward_critic(torch.as_tensor(permuted)).numpy()
    np.testing.assert_allclose(b[:, 0], a[:, 0], rtol=1e-5, atol=1e-6)  # null
    np.testing.assert_allclose(b[:, 1 + perm], a[:, 1:], rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(vb, va, rtol=1e-5, atol=1e-6)
    assert np.ptp(a[:, 1:]) > 1e-3  # the scores do depend on the targets


def test_the_same_weights_score_any_catalogue_size(torch):
    net = extractor(ENCODING, {"targets.count": 4}, "agent", agent_id=True)
    for n in (2, 4, 25):
        env = world_observation(ENCODING, {"targets.count": n})
        x = np.concatenate([env.agent_observations(), np.ones((1, 1), np.float32)], axis=1)
        with torch.no_grad():
            assert net.forward_actor(torch.as_tensor(x)).shape == (1, n + 1)
            assert net.forward_critic(torch.as_tensor(x)).shape == (1, 16)
    with pytest.raises(ValueError, match="no catalogue size"):
        net.forward_actor(torch.zeros(1, 7))


def test_the_pooled_state_critic_reads_the_state_pooled_over_the_sensors(torch):
    """``--critic pooled_state``: the critic's input is each target's catalogue features and the
    mean and maximum over the sensors of its sensor columns (the null mask a context), computed
    here by hand from the world; its value does not change when the sensors' columns of the
    state are permuted (a state critic's embedding tells them apart, so its does), and does
    change with the state."""
    from ssa_marl.scenario import load_scenario
    from ssa_marl.training.extractors import TargetScoringExtractor
    from ssa_marl.training.layouts import layout_spec

    features = ["covariance_diagonals", "visibility_discrete", "action_mask"]
    overrides = {"targets.count": 6, "observation.features": features}
    env = world_observation(MASKING, overrides, steps=8)
    scenario = load_scenario(MASKING, overrides)
    agents, state = env.agent_observations(), env.state()
    x = np.concatenate([agents, np.broadcast_to(state, (3, state.size))], axis=1)
    nets = {}
    for critic in ("state", "pooled_state"):
        spec = layout_spec(scenario.observation, 3, "agent", False, critic)
        torch.manual_seed(0)
        nets[critic] = TargetScoringExtractor(spec, [16], [16], torch.nn.Tanh)
        for p in nets[critic].parameters():
            torch.nn.init.normal_(p, std=0.5)
    pooled = nets["pooled_state"].layouts.critic_input(torch.as_tensor(x)).numpy()
    diag = state[: 6 * 6]  # the catalogue part: the six diagonals of each target
    columns = state[6 * 6 :].reshape(3, -1)  # [M, visibility (6) then the mask (null + 6)]
    expected = np.concatenate([diag, columns.mean(axis=0), columns.max(axis=0)])
    np.testing.assert_allclose(pooled, np.broadcast_to(expected, pooled.shape), rtol=1e-6)
    assert np.ptp(columns, axis=0).max() > 0  # the sensors' columns differ: pooling does work
    _, _, _, _, target_index, context_index = nets["pooled_state"].layouts(x.shape[1])
    assert target_index.shape == (1, 6, 6 + 2 + 2)  # diagonals, then visibility and mask x 2
    null_masks = expected[[36 + 6, 36 + 13 + 6]]  # the mean's and the maximum's
    np.testing.assert_array_equal(pooled[0, context_index[0]], null_masks)

    swapped = x.copy()
    start = agents.shape[1] + 36
    swapped[:, start:] = columns[[2, 0, 1]].ravel()  # the sensors' columns in another order
    changed = x.copy()
    changed[:, agents.shape[1] : start] += 0.5  # another catalogue, the same columns
    with torch.no_grad():
        value = {k: net.forward_critic(torch.as_tensor(x)).numpy() for k, net in nets.items()}
        for_swapped = {
            k: net.forward_critic(torch.as_tensor(swapped)).numpy() for k, net in nets.items()
        }
        assert not np.allclose(
            nets["pooled_state"].forward_critic(torch.as_tensor(changed)), value["pooled_state"]
        )
    np.testing.assert_allclose(for_swapped["pooled_state"], value["pooled_state"], rtol=1e-5)
    assert not np.allclose(for_swapped["state"], value["state"])


# -- the numpy actor (what sb3: policies act with) ------------------------------------------------


def numpy_actor_of(net):
    from types import SimpleNamespace

    from ssa_marl.training.numpy_actor import NumpyActor

    return NumpyActor.of(SimpleNamespace(mlp_extractor=net))


@pytest.mark.parametrize(
    ("view", "activation", "agent_id", "critic"),
    [("agent", "Tanh", False, "local"), ("agent", "ReLU", True, "local"),
     ("state", "Tanh", False, "local"), ("state", "ReLU", False, "local"),
     ("agent", "Tanh", False, "state"), ("agent", "Tanh", False, "pooled_state")],
)  # fmt: skip
def test_the_numpy_actor_computes_the_torch_networks_logits(
    view, activation, agent_id, critic, torch
):
    """Real observations (every feature of the masking study, N = 8 and 30), weights far from
    the near-uniform start: the logits of every view agree with torch's to float32 round-off;
    with a mask, the allowed ones do and the rest are -inf."""
    from ssa_marl.scenario import load_scenario
    from ssa_marl.training.extractors import TargetScoringExtractor
    from ssa_marl.training.layouts import layout_spec

    features = ["covariance_diagonals", "visibility_discrete", "pass_steps_remaining",
                "gap_after_pass", "time_to_next_window"]  # fmt: skip
    overrides = {"targets.count": 8, "observation.features": features}
    scenario = load_scenario(MASKING, overrides)
    spec = layout_spec(scenario.observation, scenario.num_sensors, view, agent_id, critic)
    torch.manual_seed(1)
    net = TargetScoringExtractor(spec, [16, 12], [16], getattr(torch.nn, activation))
    for p in net.parameters():
        torch.nn.init.normal_(p, std=0.5)
    actor = numpy_actor_of(net)
    rng = np.random.default_rng(4)
    for n in (8, 30):
        env = world_observation(MASKING, {**overrides, "targets.count": n}, steps=12)
        x = env.agent_observations() if view == "agent" else env.state()[None]
        if agent_id:
            x = np.concatenate([x, np.eye(3, dtype=np.float32)], axis=1)
        with torch.no_grad():
            expected = net.forward_actor(torch.as_tensor(x), actor_only=True).numpy()
        got = actor.logits(x)
        assert got.shape == expected.shape == (len(x), (1 if view == "agent" else 3) * (n + 1))
        np.testing.assert_allclose(got, expected, rtol=1e-5, atol=1e-5)
        assert np.ptp(expected) > 0.1  # the logits do depend on the inputs
        allowed = rng.random(expected.shape) < 0.3
        masked = actor.logits(x, allowed)
        views = allowed.reshape(len(x), -1, n + 1).copy()
        views[:, :, 0] = True  # the null action is always scored
        keep = views.reshape(allowed.shape)
        np.testing.assert_allclose(masked[keep], expected[keep], rtol=1e-5, atol=1e-5)
        assert np.isneginf(masked[~keep]).all() and (~keep).any()


def test_networks_without_a_numpy_actor_are_left_to_torch(torch):
    """A flat MLP actor, an activation the numpy actor does not compute: no numpy actor (the
    sb3: policy then acts with torch)."""
    from ssa_marl.scenario import load_scenario
    from ssa_marl.training.extractors import StateCriticExtractor, TargetScoringExtractor
    from ssa_marl.training.layouts import layout_spec

    scenario = load_scenario(MASKING, {"targets.count": 4})
    spec = layout_spec(scenario.observation, scenario.num_sensors, "agent", False)
    assert numpy_actor_of(TargetScoringExtractor(spec, [8], [8], torch.nn.ELU)) is None
    assert numpy_actor_of(StateCriticExtractor(28, 40, [8], [8], torch.nn.Tanh)) is None
    assert numpy_actor_of(TargetScoringExtractor(spec, [8], [8], torch.nn.Tanh)) is not None
