"""MaskablePPO (sb3-contrib) on the vector env of either scheme, then one evaluation episode.

python examples/maskable_ppo.py --scheme decentralised --steps 20000
"""

from __future__ import annotations

import argparse

import numpy as np
import torch
from sb3_contrib import MaskablePPO

import ssa_marl
from ssa_marl.training import make_vec_env

SCENARIO = "action_masking_study_corrected"


def main(scheme: str, steps: int, targets: int) -> float:
    torch.set_num_threads(1)
    overrides = {"targets.count": targets}
    vec = make_vec_env(SCENARIO, scheme=scheme, num_envs=2, seed=0, overrides=overrides)
    model = MaskablePPO("MlpPolicy", vec, n_steps=256, batch_size=256, seed=0)
    model.learn(total_timesteps=steps * (vec.num_envs // 2))  # SB3 counts one per entry
    vec.close()

    # One episode on an unseen seed, every sensor deciding from its own observation.
    env = ssa_marl.parallel_env(SCENARIO, overrides=overrides)
    env.reset(seed=1000)
    while env.agents:
        actions, _ = model.predict(
            env.agent_observations() if scheme == "decentralised" else env.state(),
            action_masks=env.mask.T if scheme == "decentralised" else env.mask.T.ravel(),
            deterministic=False,
        )
        env.step({agent: int(a) for agent, a in zip(env.possible_agents, actions, strict=True)})
    final = float(np.mean(env.world.trace_pos_km2))
    print(f"{scheme}: final mean trace of positional covariance {final:.1f} km^2")
    return final


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--scheme", default="decentralised", choices=["centralised", "decentralised"]
    )
    parser.add_argument("--steps", type=int, default=20_000, help="environment steps")
    parser.add_argument("--targets", type=int, default=20)
    args = parser.parse_args()
    main(args.scheme, args.steps, args.targets)
