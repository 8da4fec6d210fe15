"""RLlib as a client (the ``ray`` extra): environments, an action-masking RL module, PPO
configurations and checkpoints (:mod:`ssa_marl.rllib.ppo`), and checkpoints as tasking policies
(``rllib:PATH``, :mod:`ssa_marl.rllib.policy`)."""

from ssa_marl.rllib.ppo import (
    ENV_CENTRALISED,
    ENV_DECENTRALISED,
    MASK_KEY,
    META_FILE,
    OBS_KEY,
    SHARED_POLICY,
    InvalidActionCounter,
    MaskedPPOTorchRLModule,
    RLlibParallelEnv,
    RLlibTaskerEnv,
    ppo_config,
    register_envs,
    save_checkpoint,
)

__all__ = [
    "ENV_CENTRALISED",
    "ENV_DECENTRALISED",
    "MASK_KEY",
    "META_FILE",
    "OBS_KEY",
    "SHARED_POLICY",
    "InvalidActionCounter",
    "MaskedPPOTorchRLModule",
    "RLlibParallelEnv",
    "RLlibTaskerEnv",
    "ppo_config",
    "register_envs",
    "save_checkpoint",
]
