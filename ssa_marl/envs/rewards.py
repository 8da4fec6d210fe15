"""Reward components (dissertation Sec. 3.3, 5.5) and how they are combined and credited.

Each component is a pure function of the step: the state after it, its events, the mask the
sensors acted under and the executed actions. *Catalogue* components give one network value;
*per-sensor* components (subsidy, penalty, information gain) give one value per sensor and
their network value is the sum.

``combine: sum`` adds the components (Eq. 3.3); ``combine: zscore`` adds ``(r_i - m_i) / s_i``
(Eq. 5.24). ``credit: team`` gives every agent the network reward; ``credit: local`` gives agent
``m`` its own per-sensor terms plus a ``1/M`` share of the catalogue terms (the z-score offset
``m_i`` of a per-sensor term is shared equally too), so the local rewards always add up to the
network reward, which is also the centralised tasker's reward.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.special import expit

from ssa_marl.scenario import Reward
from ssa_marl.scenario.schema import PER_SENSOR_COMPONENTS, RewardComponent
from ssa_marl.sim.world import StepEvents, WorldState, median


@dataclass(frozen=True)
class StepOutcome:
    """What the sensors did in a step, as the rewards see it: arrays ``[M]`` for a single
    world, ``[E, M]`` for a batch (:mod:`ssa_marl.sim.batch`; its stacked state and events)."""

    state: WorldState  # after the step
    events: StepEvents
    executed: np.ndarray  # [M] or [E, M] int, actions executed (0 = null)
    invalid: np.ndarray  # [M] or [E, M] bool, requested action was masked

    @property
    def episodes(self) -> int:
        return 1 if self.executed.ndim == 1 else self.executed.shape[0]


def sigmoid(x: np.ndarray | float, x0: float, k: float) -> np.ndarray:
    """Eq. 3.6, ``1 / (1 + exp(-k (x - x0)))``, overflow-free."""
    return expit(k * (np.asarray(x, dtype=float) - x0))


def credited_information_gain(events: StepEvents) -> np.ndarray:
    """``[M]`` (``[E, M]`` in a batch) Eq. 5.23 gain credited to the lowest-numbered sensor
    that measured each target."""
    assignment = np.atleast_2d(events.assignment)
    episodes, num_sensors = assignment.shape
    success = np.atleast_2d(events.active & ~events.failed)
    count = events.measured.size // episodes
    target = np.where(assignment > 0, assignment - 1 + (np.arange(episodes) * count)[:, None], 0)
    sensors = np.broadcast_to(np.arange(num_sensors), assignment.shape)
    first = np.full(events.measured.size, num_sensors)
    np.minimum.at(first, target[success], sensors[success])
    credited = success & (first[target] == sensors)
    gains = np.where(credited, events.information_gain_nats[target], 0.0)
    return gains if np.ndim(events.assignment) == 2 else gains[0]


def component_values(comp: RewardComponent, outcome: StepOutcome) -> np.ndarray:
    """Raw values per episode: ``[E]`` (catalogue component) or ``[E, M]`` (per sensor)."""
    episodes = outcome.episodes
    name = comp.name
    if name in ("mean_trace_sigmoid", "median_trace_sigmoid"):  # Eq. 3.4-3.6, 5.21
        tr = outcome.state.trace_pos_km2.reshape(episodes, -1)
        # tr.sum(axis=1) / N is tr.mean(axis=1), without its wrapper
        centre = tr.sum(axis=1) / tr.shape[1] if name == "mean_trace_sigmoid" else median(tr)
        return comp.param("scale") * sigmoid(centre, comp.param("x0"), comp.param("k"))
    if name == "active_action_subsidy":  # Eq. 3.7
        return comp.param("epsilon") * (outcome.executed.reshape(episodes, -1) != 0)
    if name == "invalid_action_penalty":  # Eq. 3.9
        return -comp.param("epsilon") * outcome.invalid.reshape(episodes, -1)
    if name == "custody_fraction":  # Eq. 5.22
        return outcome.state.custody.reshape(episodes, -1).mean(axis=1)
    if name == "information_gain":  # Eq. 5.23
        return credited_information_gain(outcome.events).reshape(episodes, -1)
    raise KeyError(name)


def batch_rewards(
    config: Reward, outcome: StepOutcome
) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """``(agent rewards [E, M], network rewards [E], raw network value per component [E])``."""
    episodes = outcome.episodes
    num_sensors = outcome.executed.size // episodes
    zscore, local = config.combine == "zscore", config.credit == "local"
    agents = np.zeros((episodes, num_sensors))
    total = np.zeros(episodes)
    network_values: dict[str, np.ndarray] = {}
    for comp in config.components:
        value = component_values(comp, outcome)
        per_sensor = comp.name in PER_SENSOR_COMPONENTS
        network = value.sum(axis=1) if per_sensor else value
        network_values[comp.name] = network
        mean, std = (comp.mean, comp.std) if zscore else (0.0, 1.0)
        term = (network - mean) / std if zscore else network  # sum: (x - 0) / 1 is x
        total = total + term
        if not local:  # team credit: every agent gets the total, below
            continue
        if per_sensor:
            agents = agents + (value - mean / num_sensors) / std
        else:
            agents = agents + (term / num_sensors)[:, None]
    if not local:
        agents = np.repeat(total[:, None], num_sensors, axis=1)
    return agents, total, network_values


def step_rewards(
    config: Reward, outcome: StepOutcome
) -> tuple[np.ndarray, float, dict[str, float]]:
    """``(agent rewards [M], network reward, raw network value per component)`` of a single
    world (:func:`batch_rewards` of one episode)."""
    agents, total, values = batch_rewards(config, outcome)
    return agents[0], float(total[0]), {name: float(v[0]) for name, v in values.items()}
