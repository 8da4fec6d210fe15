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
from ssa_marl.world import StepEvents, WorldState


@dataclass(frozen=True)
class StepOutcome:
    """What the sensors did in a step, as the rewards see it (arrays ``[M]``)."""

    state: WorldState  # after the step
    events: StepEvents
    executed: np.ndarray  # [M] int, actions executed (0 = null)
    invalid: np.ndarray  # [M] bool, requested action was masked


def sigmoid(x: np.ndarray | float, x0: float, k: float) -> np.ndarray:
    """Eq. 3.6, ``1 / (1 + exp(-k (x - x0)))``, overflow-free."""
    return expit(k * (np.asarray(x, dtype=float) - x0))


def credited_information_gain(events: StepEvents) -> np.ndarray:
    """``[M]`` Eq. 5.23 gain credited to the lowest-numbered sensor that measured each target."""
    num_sensors = events.assignment.size
    success = events.active & ~events.failed
    target = events.assignment - 1
    sensors = np.arange(num_sensors)
    first = np.full(events.measured.size, num_sensors)
    np.minimum.at(first, target[success], sensors[success])
    credited = success & (first[np.maximum(target, 0)] == sensors)
    return np.where(credited, events.information_gain_nats[np.maximum(target, 0)], 0.0)


def component_value(comp: RewardComponent, outcome: StepOutcome) -> np.ndarray | float:
    """Raw value: a float (catalogue component) or ``[M]`` (per-sensor component)."""
    tr = outcome.state.trace_pos_km2
    name = comp.name
    if name == "mean_trace_sigmoid":  # Eq. 3.4-3.6
        return comp.param("scale") * float(sigmoid(tr.mean(), comp.param("x0"), comp.param("k")))
    if name == "median_trace_sigmoid":  # Eq. 5.21
        return comp.param("scale") * float(
            sigmoid(np.median(tr), comp.param("x0"), comp.param("k"))
        )
    if name == "active_action_subsidy":  # Eq. 3.7
        return comp.param("epsilon") * (outcome.executed != 0).astype(float)
    if name == "invalid_action_penalty":  # Eq. 3.9
        return -comp.param("epsilon") * outcome.invalid.astype(float)
    if name == "custody_fraction":  # Eq. 5.22
        return float(outcome.state.custody.mean())
    if name == "information_gain":  # Eq. 5.23
        return credited_information_gain(outcome.events)
    raise KeyError(name)


def step_rewards(
    config: Reward, outcome: StepOutcome
) -> tuple[np.ndarray, float, dict[str, float]]:
    """``(agent rewards [M], network reward, raw network value per component)``."""
    num_sensors = outcome.executed.size
    agents = np.zeros(num_sensors)
    total = 0.0
    network_values: dict[str, float] = {}
    for comp in config.components:
        value = component_value(comp, outcome)
        per_sensor = comp.name in PER_SENSOR_COMPONENTS
        network = float(np.sum(value)) if per_sensor else float(value)
        network_values[comp.name] = network
        mean, std = (comp.mean, comp.std) if config.combine == "zscore" else (0.0, 1.0)
        total += (network - mean) / std
        if config.credit == "local" and per_sensor:
            agents += (np.asarray(value) - mean / num_sensors) / std
        else:
            agents += (network - mean) / std / num_sensors
    if config.credit == "team":
        agents = np.full(num_sensors, total)
    return agents, total, network_values
