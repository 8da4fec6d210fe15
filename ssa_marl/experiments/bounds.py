"""Upper bounds on what any policy can reach in a scenario: :func:`custody_upper_bound`, the
largest final custody fraction C(T) of an episode.

The bound rests on what no policy can change. Until its first measurement a target's estimate
and covariance follow the filter's prediction alone, and (with a truth that has no process
noise) its true orbit is the same whatever the sensors do. So one run with every sensor idle
gives, for every target, the steps at which a first fix is possible: the target still in
custody (once lost it stays lost, sticky custody), estimated visible from the sensor (the
visibility mask) and truly visible (or the measurement fails). A target can end in custody
only if it stays in custody unmeasured to the horizon, or if it gets a first fix at one of
those (step, sensor) slots; each slot makes at most one. The bound counts the first, plus the
largest matching of the others to distinct slots
(``scipy.sparse.csgraph.maximum_bipartite_matching``), as if a first fix kept a target for
good. A policy that reaches it is optimal on the episode.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from gymnasium.utils import seeding
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import maximum_bipartite_matching

from ssa_marl.errors import ExperimentError
from ssa_marl.scenario import Scenario
from ssa_marl.sim.world import initial_world, transition


@dataclass(frozen=True)
class CustodyBound:
    """:func:`custody_upper_bound`'s result for one episode."""

    targets: int  # N
    kept_unmeasured: int  # targets in custody at the horizon without any measurement
    first_fixes: int  # the most other targets that can get a first fix while in custody
    slots: int  # (step, sensor) slots at which some target could get its first fix

    @property
    def fraction(self) -> float:
        """The bound on the final custody fraction C(T)."""
        return (self.kept_unmeasured + self.first_fixes) / self.targets


def first_fix_slots(scenario: Scenario, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Where each target can get its first measurement in the episode of ``seed``, whatever the
    policy (the module's argument).

    Args:
        scenario: a scenario with custody tracking (``custody_threshold_km2``).
        seed: the environment seed (the episode ``reset(seed=seed)`` starts).

    Returns:
        ``(usable, kept)``: ``usable [N, T, M]`` bool, whether a first fix of target ``n`` by
        sensor ``m`` at step ``k`` is possible; ``kept [N]`` bool, whether the target is still
        in custody at the horizon if it is never measured.

    Raises:
        ExperimentError: the scenario does not track custody.

    Example:
        >>> from ssa_marl.scenario import load_scenario
        >>> scenario = load_scenario("environment_encoding_study_corrected",
        ...                          {"targets.count": 3, "horizon_steps": 30})
        >>> usable, kept = first_fix_slots(scenario, seed=0)
        >>> usable.shape, np.flatnonzero(usable.any(axis=(0, 2))).tolist(), kept.tolist()
        ((3, 30, 1), [0, 1, 2, 3], [True, True, True])
    """
    if scenario.custody_threshold_km2 is None:
        raise ExperimentError(
            f"{scenario.name}: a custody bound needs custody tracking (set custody_threshold_km2)"
        )
    rng = seeding.np_random(seed)[0]  # as the environments seed their world
    world = initial_world(scenario, rng)
    cfg, masks = world.config, scenario.masks
    idle = np.zeros(cfg.num_sensors, dtype=np.int64)
    usable = np.zeros((world.num_targets, cfg.horizon_steps, cfg.num_sensors), dtype=bool)
    custody_needed = cfg.custody_sticky or (masks.custody and masks.enforce)
    estimate_needed = masks.visibility and masks.enforce
    # With process noise the truth's random draws follow the measurements': only then does
    # the truth depend on the policy, and true visibility is not required (a looser bound).
    truth_needed = cfg.measurement_requires_visibility and cfg.truth_noise_std is None
    for k in range(cfg.horizon_steps):
        slot = np.ones((world.num_targets, cfg.num_sensors), dtype=bool)
        if custody_needed:
            slot &= world.custody[:, None]
        if estimate_needed:
            slot &= world.est_visibility > 0
        if truth_needed:
            slot &= world.true_visibility > 0
        usable[:, k] = slot
        world, _ = transition(world, idle, rng)
    return usable, world.custody.copy()


def custody_upper_bound(scenario: Scenario, seed: int) -> CustodyBound:
    """An upper bound on the final custody fraction C(T) that any policy reaches in the episode
    of ``seed`` (the module's argument): the targets kept unmeasured plus the largest matching
    of the others to distinct first-fix slots (:func:`first_fix_slots`).

    Args:
        scenario: a scenario with custody tracking.
        seed: the environment seed.

    Returns:
        The :class:`CustodyBound`; its ``fraction`` is the bound on C(T).

    Raises:
        ExperimentError: the scenario does not track custody.

    Example:
        >>> from ssa_marl.scenario import load_scenario
        >>> scenario = load_scenario("environment_encoding_study_corrected",
        ...     {"targets.count": 6, "horizon_steps": 30, "custody_threshold_km2": 100})
        >>> bound = custody_upper_bound(scenario, seed=0)  # 4 slots in view for 6 targets
        >>> bound.kept_unmeasured, bound.first_fixes, bound.slots, round(bound.fraction, 3)
        (0, 4, 4, 0.667)
    """
    usable, kept = first_fix_slots(scenario, seed)
    others = usable[~kept].reshape(int((~kept).sum()), usable[0].size)
    matched = maximum_bipartite_matching(csr_matrix(others.astype(np.int8)), perm_type="column")
    slots = int(usable.any(axis=0).sum())
    return CustodyBound(kept.size, int(kept.sum()), int((matched >= 0).sum()), slots)
