"""Estimation layer: the batched UKF bank shared by all sensors. No RL imports."""

from ssa_marl.estimation.ukf import SQUARE_ROOTS, SigmaWeights, UKFBank, psd_square_root, symmetrise

__all__ = ["SQUARE_ROOTS", "SigmaWeights", "UKFBank", "psd_square_root", "symmetrise"]
