"""Experiments over the environments: episodes of named policies, paired Monte Carlo
comparisons (``ssa-marl compare``) on local processes or Ray, their metrics, the run directory
and the report, and the reward calibration (Sec. 5.5.5: the z-score coefficients of the reward
components, measured over greedy and random episodes).

* :mod:`~ssa_marl.experiments.episodes`: :func:`run_episode`, :func:`run_episodes`;
* :mod:`~ssa_marl.experiments.comparison`: :func:`compare` (``ssa-marl compare``);
* :mod:`~ssa_marl.experiments.calibration`: :func:`calibrate_reward`,
  :func:`calibrated_scenario` (``ssa-marl calibrate-reward``);
* :mod:`~ssa_marl.experiments.metrics`: the episode metrics;
* :mod:`~ssa_marl.experiments.bounds`: :func:`~ssa_marl.experiments.bounds.custody_upper_bound`,
  the most a policy can keep in custody;
* :mod:`~ssa_marl.experiments.rundir`: the files of a run directory;
* :mod:`~ssa_marl.experiments.backends`: where the episodes run (``local`` or ``ray``);
* :mod:`~ssa_marl.experiments.report`: ``summary.csv``, the figures and ``report.md``.

>>> from ssa_marl.experiments import run_episode
>>> from ssa_marl.scenario import load_scenario
>>> scenario = load_scenario("environment_encoding_study_corrected",
...                          {"targets.count": 4, "horizon_steps": 5})
>>> metrics, _ = run_episode(scenario, "random", "centralised", seed=0)
>>> metrics["steps"], metrics["invalid_action_fraction"]
(5, 0.0)
"""

from ssa_marl._compat import install_shadowed
from ssa_marl.errors import EpisodeError, ExperimentError
from ssa_marl.experiments.calibration import calibrate_reward, calibrated_scenario
from ssa_marl.experiments.comparison import compare
from ssa_marl.experiments.episodes import run_episode, run_episodes

install_shadowed(__name__)  # the module of 0.5 named ``compare`` is ``comparison`` now

__all__ = [
    "EpisodeError",
    "ExperimentError",
    "calibrate_reward",
    "calibrated_scenario",
    "compare",
    "run_episode",
    "run_episodes",
]
