"""Estimation layer: the batched UKF bank shared by all sensors, its measurement models and
the filter's consistency (NEES). No RL library is imported."""

from ssa_marl.estimation.consistency import anees_bounds, nees
from ssa_marl.estimation.roots import SigmaWeights, psd_square_root
from ssa_marl.estimation.ukf import UKFBank, information_gain_nats

__all__ = [
    "SigmaWeights",
    "UKFBank",
    "anees_bounds",
    "information_gain_nats",
    "nees",
    "psd_square_root",
]
