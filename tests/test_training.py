"""A few hundred training steps with stable-baselines3 on both schemes (the `train` extra)."""

from __future__ import annotations

import numpy as np
import pytest

import ssa_marl
from ssa_marl import CentralisedTasker

pytest.importorskip("stable_baselines3")
pytest.importorskip("sb3_contrib")
pytest.importorskip("supersuit")

SMALL = {"targets.count": 10, "horizon_steps": 20}


def test_maskable_ppo_on_the_centralised_tasker():
    from sb3_contrib import MaskablePPO

    tasker = CentralisedTasker(ssa_marl.parallel_env("action_masking_study", **SMALL))
    model = MaskablePPO("MlpPolicy", tasker, n_steps=64, batch_size=32, n_epochs=1, seed=0)
    model.learn(total_timesteps=256)
    obs, _ = tasker.reset(seed=1)
    for _ in range(20):  # masked prediction never picks a masked action (enforce: raise)
        action, _ = model.predict(obs, action_masks=tasker.action_masks(), deterministic=True)
        obs, _, terminated, truncated, _ = tasker.step(action)
        if terminated or truncated:
            break


def test_ppo_on_the_parallel_env_through_supersuit():
    import supersuit
    from stable_baselines3 import PPO

    penv = ssa_marl.parallel_env(
        "environment_encoding_study", **SMALL, **{"masks.on_invalid_action": "null"}
    )
    # supersuit cannot flatten Dict spaces: keep the feature vector (the mask is inside it).
    flat = supersuit.observation_lambda_v0(
        penv, lambda obs, _space: obs["observation"], lambda space: space["observation"]
    )
    vec = supersuit.pettingzoo_env_to_vec_env_v1(flat)
    vec = supersuit.concat_vec_envs_v1(vec, 2, num_cpus=0, base_class="stable_baselines3")
    model = PPO("MlpPolicy", vec, n_steps=32, batch_size=32, n_epochs=1)
    model.learn(total_timesteps=256)
    obs = vec.reset()
    actions, _ = model.predict(obs)
    assert actions.shape == (2,) and np.all((actions >= 0) & (actions <= 10))
    vec.close()
