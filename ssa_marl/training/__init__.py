"""Training with Stable-Baselines3 (the ``train`` extra): vector envs for both schemes.

>>> from ssa_marl.training import make_vec_env
"""

from ssa_marl.training.vec_env import CopyEnv, SharedPolicyVecEnv, make_vec_env

__all__ = ["CopyEnv", "SharedPolicyVecEnv", "make_vec_env"]
