"""TorchRL as a client (the ``torchrl`` extra): the batched world as a native TorchRL
environment (:class:`~ssa_marl.torchrl.env.SSAEnv`); with the ``benchmarl`` extra, the bundled
scenarios as BenchMARL tasks (:mod:`ssa_marl.torchrl.tasks`)."""

from ssa_marl.torchrl.env import GROUP, SENSOR_INFO_KEYS, SSAEnv

__all__ = ["GROUP", "SENSOR_INFO_KEYS", "SSAEnv"]
