"""Slewing: a sensor turned to a new target measures only once it has slewed there and settled.

Each sensor points somewhere (a unit vector in its site's east-north-up axes; the zenith at the
start of an episode) and may be on a target. A step in which sensor ``m`` is tasked to target
``n``:

* on the target it is already on, it keeps tracking: no slew;
* to another target, it turns from where it points to the line of sight of the target's
  *estimated* position (where the catalogue tells it to look) at the step's time, which takes
  ``angle / slew_rate + settle`` (:func:`ssa_marl.physics.slew.slew_time_s`). If that fits in the
  step (``<= dt``), it measures as without slew and is then on the target; otherwise it is
  ``slewing``: it measures nothing this step and turns as far as it can, ``slew_rate * dt``,
  towards the target (the next step on the same target has the rest to turn, and settles);
* the null action: it holds its pointing and is on no target.

Everything is decided from the estimates, so a policy can know it: the ``slew_time`` feature and
:meth:`ssa_marl.envs.view.CatalogueView`'s ``slew_time_s`` are :func:`slew_times_s`. Sites
without ``slew_rate_deg_s`` turn at once (their settling time still counts on a change of
target); a scenario without either on any site skips all of it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from ssa_marl.physics.constraints import enu_rotation
from ssa_marl.physics.slew import slew_time_s, turn_towards
from ssa_marl.scenario import Scenario

if TYPE_CHECKING:
    from ssa_marl.sim.config import WorldConfig
    from ssa_marl.sim.state import WorldState

ZENITH = np.array([0.0, 0.0, 1.0])
"""Where every sensor points at the start of an episode (east-north-up)."""


@dataclass(frozen=True)
class SlewLimits:
    """How fast each site turns: ``[M]`` slew rates (rad/s; ``inf`` turns at once) and settling
    times (s)."""

    rate_rad_s: np.ndarray  # [M]
    settle_s: np.ndarray  # [M]

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> SlewLimits | None:
        """The sites' limits, or ``None`` when every site turns at once without settling.

        Example:
            >>> from ssa_marl.scenario import load_scenario
            >>> SlewLimits.from_scenario(load_scenario("action_masking_study")) is None
            True
            >>> scenario = load_scenario("action_masking_study",
            ...                          {"sensors.sites[1].slew_rate_deg_s": 2.0})
            >>> SlewLimits.from_scenario(scenario).rate_rad_s.round(4).tolist()
            [inf, 0.0349, inf]
        """
        sites = scenario.sensors.sites
        if all(s.slew_rate_deg_s is None and s.settle_s == 0 for s in sites):
            return None
        rate = [
            np.inf if s.slew_rate_deg_s is None else np.radians(s.slew_rate_deg_s) for s in sites
        ]
        return cls(np.array(rate), np.array([float(s.settle_s) for s in sites]))


def _sites_and_enu(config: WorldConfig, time_s: float) -> tuple[np.ndarray, np.ndarray]:
    """The sites' ECI positions ``[M, 3]`` and east-north-up axes ``[M, 3 (e n u), 3]``."""
    sites, up = config.earth.sites_eci(time_s)
    return sites, enu_rotation(up)


def initial_pointing(episodes: int, num_sensors: int) -> tuple[np.ndarray, np.ndarray]:
    """Every sensor of ``E`` episodes at the zenith and on no target.

    Args:
        episodes: ``E``.
        num_sensors: ``M``.

    Returns:
        ``(pointing [E, M, 3], on_target [E, M])``, ``on_target`` -1 (episode-local target
        indices otherwise).

    Example:
        >>> pointing, on_target = initial_pointing(2, 3)
        >>> pointing.shape, pointing[1, 2].tolist(), on_target.tolist()
        ((2, 3, 3), [0.0, 0.0, 1.0], [[-1, -1, -1], [-1, -1, -1]])
    """
    pointing = np.broadcast_to(ZENITH, (episodes, num_sensors, 3)).copy()
    return pointing, np.full((episodes, num_sensors), -1, dtype=np.int64)


class Slews(NamedTuple):
    """What a step's tasking does to the sensors' pointing (``[E, M]`` per episode and sensor)."""

    slewing: np.ndarray  # [E, M] bool: tasked, but still turning this step
    pointing: np.ndarray  # [E, M, 3] where each sensor points after the step
    on_target: np.ndarray  # [E, M] the episode-local target it is on after the step (-1: none)


def plan_slews(state: WorldState, assignments: np.ndarray) -> Slews:
    """The slews of a step's tasking, from the estimates at the step's time.

    Args:
        state: the (stacked) state now, with ``config.slew`` set.
        assignments: ``[E, M]`` validated actions (0 null, ``n + 1`` target ``n``).

    Returns:
        The :class:`Slews`.

    Example:
        >>> import numpy as np
        >>> from ssa_marl.scenario import load_scenario
        >>> from ssa_marl.sim.world import initial_world
        >>> scenario = load_scenario("environment_encoding_study",  # targets start overhead
        ...     {"targets.count": 2, "sensors.sites[0].slew_rate_deg_s": 1.0})
        >>> state = initial_world(scenario, np.random.default_rng(0))
        >>> slews = plan_slews(state, np.array([[2]]))  # from the zenith: under a degree
        >>> slews.slewing.tolist(), slews.on_target.tolist()
        ([[False]], [[1]])
    """
    cfg = state.config
    limits = cfg.slew
    assert limits is not None
    episodes, num_sensors = assignments.shape
    count = state.num_targets // episodes
    pointing = state.pointing.reshape(episodes, num_sensors, 3)
    on_target = state.on_target.reshape(episodes, num_sensors)
    active = assignments > 0
    local = np.where(active, assignments - 1, -1)
    rows = np.where(active, local + (np.arange(episodes) * count)[:, None], 0)
    sites, axes = _sites_and_enu(cfg, state.time_s)
    line = state.bank.x[rows, :3] - sites[None]  # [E, M, 3] ECI
    enu = np.einsum("emj,mcj->emc", line, axes)
    stays = active & (local == on_target)
    needed = slew_time_s(pointing, enu, limits.rate_rad_s, limits.settle_s)  # [E, M]
    slewing = active & ~stays & (needed > cfg.dt_s)
    arrived = active & ~slewing
    unit = enu / np.linalg.norm(enu, axis=-1, keepdims=True)
    turned = turn_towards(pointing, enu, limits.rate_rad_s * cfg.dt_s)
    held = np.where(slewing[..., None], turned, pointing)  # slewing: turned; null: held
    new_pointing = np.where(arrived[..., None], unit, held)
    return Slews(slewing, new_pointing, np.where(arrived, local, -1))


def slew_times_s(state: WorldState, episodes: int = 1) -> np.ndarray:
    """How long each sensor would take to slew onto each target now and settle: 0 for the target
    it is on (and for every target where no site has slew limits).

    Args:
        state: the (stacked) state now.
        episodes: ``E``, the episodes stacked in ``state``.

    Returns:
        ``[E * N, M]`` times (s); a sensor measures a target this step where it is at most
        ``dt_s``.

    Example:
        >>> import numpy as np
        >>> from ssa_marl.scenario import load_scenario
        >>> from ssa_marl.sim.world import initial_world
        >>> scenario = load_scenario("action_masking_study", {"targets.count": 4,
        ...     "sensors.sites[0].slew_rate_deg_s": 1.0, "sensors.sites[0].settle_s": 5.0})
        >>> times = slew_times_s(initial_world(scenario, np.random.default_rng(0)))
        >>> times.shape, bool((times[:, 0] >= 5.0).all()), times[:, 1:].max()  # from the zenith
        ((4, 3), True, np.float64(0.0))
    """
    cfg = state.config
    num_sensors = cfg.num_sensors
    if cfg.slew is None:
        return np.zeros((state.num_targets, num_sensors))
    count = state.num_targets // episodes
    sites, axes = _sites_and_enu(cfg, state.time_s)
    line = state.bank.x[:, None, :3] - sites[None]  # [E * N, M, 3]
    enu = np.einsum("nmj,mcj->nmc", line, axes).reshape(episodes, count, num_sensors, 3)
    pointing = state.pointing.reshape(episodes, 1, num_sensors, 3)
    times = slew_time_s(pointing, enu, cfg.slew.rate_rad_s, cfg.slew.settle_s)  # [E, N, M]
    on = state.on_target.reshape(episodes, 1, num_sensors) == np.arange(count)[None, :, None]
    return np.where(on, 0.0, times).reshape(episodes * count, num_sensors)
