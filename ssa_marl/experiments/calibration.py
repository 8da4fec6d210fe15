"""The reward calibration of Sec. 5.5.5 (``ssa-marl calibrate-reward``): the z-score
coefficients ``m_i`` and ``s_i`` of each reward component (Eq. 5.24, the combined reward
``sum_i (r_i - m_i) / s_i``), from episodes of benchmark policies."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ssa_marl.envs.parallel import SSAParallelEnv
from ssa_marl.experiments.episodes import run_episode
from ssa_marl.scenario import Scenario


def calibrate_reward(
    scenario: Scenario,
    policies: Sequence[str] = ("greedy", "random"),
    episodes: int = 1,
    seed: int = 0,
) -> dict[str, dict[str, float]]:
    """The z-score coefficients of the reward components: the mean and standard deviation of
    each component's raw network value over the steps of ``episodes`` episodes of each
    policy (decentralised), pooled.

    This is the dissertation's calibration (Sec. 5.5.5, from a greedy and a random episode)
    that gave the coefficients of its Table 5.6 (those of the encoding study); the combined
    reward is then the sum of ``(r_i - mean_i) / std_i`` (Eq. 5.24).

    Args:
        scenario: the validated scenario whose reward components are measured.
        policies: the policy specs to play.
        episodes: episodes per policy; episode ``k`` uses the environment seed ``seed + k``.
        seed: the base environment seed.

    Returns:
        ``{component: {"mean": m, "std": s, "samples": count}}``, one entry per reward
        component of ``scenario``, in its order; ``std`` is the population one (``ddof=0``).

    Raises:
        PolicyError: a policy spec that cannot be built or cannot decentralise.

    Example:
        >>> from ssa_marl.scenario import load_scenario
        >>> scenario = load_scenario("environment_encoding_study_corrected",
        ...                          {"targets.count": 4, "horizon_steps": 5})
        >>> coefficients = calibrate_reward(scenario, ["greedy", "random"], episodes=1)
        >>> list(coefficients)
        ['median_trace_sigmoid', 'custody_fraction', 'information_gain']
        >>> coefficients["custody_fraction"]["samples"]
        10
    """
    samples: dict[str, list[float]] = {c.name: [] for c in scenario.reward.components}

    def collect(env: SSAParallelEnv, _actions) -> None:
        for name, value in env.last_reward_components.items():
            samples[name].append(value)

    for policy in policies:
        for k in range(episodes):
            run_episode(scenario, policy, "decentralised", seed + k, on_step=collect)
    return {
        name: {"mean": float(np.mean(v)), "std": float(np.std(v)), "samples": len(v)}
        for name, v in samples.items()
    }


def calibrated_scenario(scenario: Scenario, coefficients: dict[str, dict[str, float]]) -> dict:
    """A copy of ``scenario`` (as a mapping) whose reward z-scores its components with the
    given coefficients (``combine: zscore``); a standard deviation of 0 becomes 1.

    Args:
        scenario: the validated scenario.
        coefficients: ``{component: {"mean": m, "std": s, ...}}`` for every reward component
            (what :func:`calibrate_reward` returns).

    Returns:
        The scenario mapping (:meth:`~ssa_marl.scenario.Scenario.to_dict`) with the ``mean``
        and ``std`` of each reward component set and ``reward.combine`` ``"zscore"``; it loads
        with :func:`~ssa_marl.scenario.load_scenario` and writes as YAML.

    Example:
        >>> from ssa_marl.scenario import load_scenario
        >>> scenario = load_scenario("environment_encoding_study_corrected",
        ...                          {"targets.count": 4, "horizon_steps": 5})
        >>> coefficients = {c.name: {"mean": 0.5, "std": 0.0} for c in scenario.reward.components}
        >>> data = calibrated_scenario(scenario, coefficients)
        >>> data["reward"]["combine"], data["reward"]["components"][0]["std"]
        ('zscore', 1.0)
        >>> load_scenario(data).reward.components[1].mean
        0.5
    """
    data = scenario.to_dict()
    for comp in data["reward"]["components"]:
        c = coefficients[comp["name"]]
        comp["mean"] = c["mean"]
        comp["std"] = c["std"] if c["std"] > 0 else 1.0
    data["reward"]["combine"] = "zscore"
    return data
