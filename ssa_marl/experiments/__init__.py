"""Experiments over the environments: episodes of named policies, paired Monte Carlo
comparisons (``ssa-marl compare``) on local processes or Ray, their metrics, the run directory
and the report, and the reward calibration of Sec. 5.5.5."""

from ssa_marl.experiments.compare import (
    EpisodeError,
    ExperimentError,
    calibrate_reward,
    calibrated_scenario,
    compare,
    run_episode,
    run_episodes,
)

__all__ = [
    "EpisodeError",
    "ExperimentError",
    "calibrate_reward",
    "calibrated_scenario",
    "compare",
    "run_episode",
    "run_episodes",
]
