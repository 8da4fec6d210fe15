"""Training with Stable-Baselines3 (the ``train`` extra): vector envs for both schemes, the
target-scoring network, masked recurrent PPO and ``ssa-marl train`` (``docs/training.md``).

>>> from ssa_marl.training import make_vec_env, MaskableRecurrentPPO, TargetScoringPolicy
"""

from ssa_marl.training.autoregressive import ConflictFreePolicy
from ssa_marl.training.networks import (
    StateCriticPolicy,
    TargetScoringPolicy,
    TargetScoringPPOPolicy,
)
from ssa_marl.training.recurrent import MaskableRecurrentPPO
from ssa_marl.training.vec_env import CopyEnv, SharedPolicyVecEnv, make_vec_env, vector_env

__all__ = [
    "ConflictFreePolicy",
    "CopyEnv",
    "MaskableRecurrentPPO",
    "SharedPolicyVecEnv",
    "StateCriticPolicy",
    "TargetScoringPPOPolicy",
    "TargetScoringPolicy",
    "make_vec_env",
    "vector_env",
]
