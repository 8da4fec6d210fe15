"""Reward components (dissertation Sec. 3.3 and 5.5, the rewards of its two studies) and how
they are combined and credited.

Each component is a pure function of the step: the state after it, its events, the mask the
sensors acted under and the executed actions. *Catalogue* components give one network value;
*per-sensor* components (subsidy, penalty, information gain) give one value per sensor and
their network value is the sum.

``combine: sum`` adds the components (Eq. 3.3, the reward as a plain sum); ``combine: zscore``
adds ``(r_i - m_i) / s_i`` (Eq. 5.24, each component standardised by its mean ``m_i`` and
standard deviation ``s_i``). ``credit: team`` gives every agent the network reward;
``credit: local`` gives agent ``m`` its own per-sensor terms plus a ``1/M`` share of the
catalogue terms (the z-score offset ``m_i`` of a per-sensor term is shared equally too), so the
local rewards always add up to the network reward, which is also the centralised tasker's
reward.

The components: ``mean_trace_sigmoid`` / ``median_trace_sigmoid`` (Eq. 3.4-3.6, 5.21: a
sigmoid of the catalogue's mean or median positional uncertainty ``tr(P_1:3)``),
``active_action_subsidy`` (Eq. 3.7: ``epsilon`` per sensor that tasked a target),
``invalid_action_penalty`` (Eq. 3.9: ``-epsilon`` per masked request), ``custody_fraction``
(Eq. 5.22: the fraction of targets in custody) and ``information_gain`` (Eq. 5.23: the
information each measurement added, ``0.5 ln(|P-| / |P+|)`` nats).

Example:
    >>> import numpy as np
    >>> from ssa_marl.scenario import load_scenario
    >>> from ssa_marl.sim.world import initial_world, transition
    >>> scenario = load_scenario("action_masking_study", {"targets.count": 4})
    >>> state = initial_world(scenario, np.random.default_rng(0))
    >>> actions = np.array([1, 0, 2])
    >>> state, events = transition(state, actions, np.random.default_rng(1))
    >>> agents, team, components = step_rewards(
    ...     scenario.reward, StepOutcome(state, events, actions, np.array([True, False, True])))
    >>> {name: round(value, 3) for name, value in components.items()}
    {'mean_trace_sigmoid': 0.505, 'active_action_subsidy': 0.2, 'invalid_action_penalty': -0.2}
    >>> round(team, 3), agents.round(3).tolist()  # team credit: every agent gets the total
    (0.505, [0.505, 0.505, 0.505])
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.special import expit

from ssa_marl.scenario import Reward
from ssa_marl.scenario.kinds import RewardComponent
from ssa_marl.scenario.names import PER_SENSOR_COMPONENTS
from ssa_marl.sim.state import StepEvents, WorldState, median


@dataclass(frozen=True)
class StepOutcome:
    """What the sensors did in a step, as the rewards see it: the state after the step, the
    step's events and the executed and masked actions; arrays ``[M]`` for a single world,
    ``[E, M]`` for a batch (:mod:`ssa_marl.sim.batch`; its stacked state and events)."""

    state: WorldState  # after the step
    events: StepEvents
    executed: np.ndarray  # [M] or [E, M] int, actions executed (0 = null)
    invalid: np.ndarray  # [M] or [E, M] bool, requested action was masked

    @property
    def episodes(self) -> int:
        """``E``, the number of episodes in the outcome (1 for a single world)."""
        return 1 if self.executed.ndim == 1 else self.executed.shape[0]


def sigmoid(x: np.ndarray | float, x0: float, k: float) -> np.ndarray:
    """The logistic function of Eq. 3.6, ``1 / (1 + exp(-k (x - x0)))``, overflow-free: the
    trace-sigmoid rewards map the catalogue's uncertainty into ``(0, 1)`` with it.

    Args:
        x: the values (here traces, km^2).
        x0: the midpoint, where the value is 0.5 (km^2).
        k: the steepness (1/km^2; negative: larger ``x``, smaller value).

    Returns:
        The sigmoid of ``x``, elementwise (a 0-d array for a scalar ``x``).

    Example:
        >>> import numpy as np
        >>> sigmoid(np.array([0.0, 5000.0, 1e12]), 5000.0, -1e-3).round(3).tolist()
        [0.993, 0.5, 0.0]
    """
    return expit(k * (np.asarray(x, dtype=float) - x0))


def credited_information_gain(events: StepEvents) -> np.ndarray:
    """The information gain of each target (Eq. 5.23, ``0.5 ln(|P-| / |P+|)`` nats), credited
    to the lowest-numbered sensor that measured it; the other sensors on it get 0.

    Args:
        events: the step's :class:`~ssa_marl.sim.state.StepEvents` (a batch's: sensor arrays
            ``[E, M]``).

    Returns:
        ``[M]`` (``[E, M]`` in a batch) the gain credited to each sensor (nats).

    Example:
        >>> import numpy as np
        >>> from ssa_marl.scenario import load_scenario
        >>> from ssa_marl.sim.world import initial_world, transition
        >>> scenario = load_scenario("action_masking_study", {
        ...     "targets.count": 4, "sensors.measurement_requires_visibility": False})
        >>> state = initial_world(scenario, np.random.default_rng(0))
        >>> _, events = transition(state, np.array([1, 1, 2]), np.random.default_rng(1))
        >>> (credited_information_gain(events) > 0).tolist()  # sensor 1 duplicated sensor 0
        [True, False, True]
    """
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
    """The raw value of one reward component in every episode of a step.

    Args:
        comp: the component (a ``reward.components`` entry of the scenario).
        outcome: the step.

    Returns:
        ``[E]`` for a catalogue component, ``[E, M]`` for a per-sensor one (subsidy,
        penalty, information gain); neither combined nor credited.

    Raises:
        KeyError: an unknown component name.

    Example:
        >>> import numpy as np
        >>> from ssa_marl.scenario import load_scenario
        >>> from ssa_marl.sim.world import initial_world, transition
        >>> scenario = load_scenario("action_masking_study", {"targets.count": 4})
        >>> state = initial_world(scenario, np.random.default_rng(0))
        >>> actions = np.array([1, 0, 2])
        >>> state, events = transition(state, actions, np.random.default_rng(1))
        >>> outcome = StepOutcome(state, events, actions, np.zeros(3, bool))
        >>> subsidy = scenario.reward.components[1]
        >>> subsidy.name, component_values(subsidy, outcome).tolist()
        ('active_action_subsidy', [[0.1, 0.0, 0.1]])
    """
    return COMPONENTS[comp.name](comp, outcome)


def _trace_sigmoid(statistic: Callable[[np.ndarray], np.ndarray]) -> Component:
    def value(comp: RewardComponent, outcome: StepOutcome) -> np.ndarray:
        tr = outcome.state.trace_pos_km2.reshape(outcome.episodes, -1)
        return comp.param("scale") * sigmoid(statistic(tr), comp.param("x0"), comp.param("k"))

    return value


def _active_action_subsidy(comp: RewardComponent, outcome: StepOutcome) -> np.ndarray:
    return comp.param("epsilon") * (outcome.executed.reshape(outcome.episodes, -1) != 0)


def _invalid_action_penalty(comp: RewardComponent, outcome: StepOutcome) -> np.ndarray:
    return -comp.param("epsilon") * outcome.invalid.reshape(outcome.episodes, -1)


def _custody_fraction(comp: RewardComponent, outcome: StepOutcome) -> np.ndarray:
    return outcome.state.custody.reshape(outcome.episodes, -1).mean(axis=1)


def _information_gain(comp: RewardComponent, outcome: StepOutcome) -> np.ndarray:
    return credited_information_gain(outcome.events).reshape(outcome.episodes, -1)


Component = Callable[[RewardComponent, StepOutcome], np.ndarray]
COMPONENTS: dict[str, Component] = {
    # Eq. 3.4-3.6; tr.sum(axis=1) / N is tr.mean(axis=1), without its wrapper
    "mean_trace_sigmoid": _trace_sigmoid(lambda tr: tr.sum(axis=1) / tr.shape[1]),
    "median_trace_sigmoid": _trace_sigmoid(median),  # Eq. 5.21
    "active_action_subsidy": _active_action_subsidy,  # Eq. 3.7
    "invalid_action_penalty": _invalid_action_penalty,  # Eq. 3.9
    "custody_fraction": _custody_fraction,  # Eq. 5.22
    "information_gain": _information_gain,  # Eq. 5.23
}
"""The reward components by name: ``(component, outcome) -> [E]`` (a catalogue component) or
``[E, M]`` (a per-sensor one, :data:`~ssa_marl.scenario.names.PER_SENSOR_COMPONENTS`). A new
component is one function here and its pydantic model in :mod:`ssa_marl.scenario.kinds`."""


def batch_rewards(
    config: Reward, outcome: StepOutcome
) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """The rewards of every episode of a step, combined and credited as the scenario's
    ``reward`` section says.

    Args:
        config: the scenario's ``reward`` section (components, ``combine``, ``credit``).
        outcome: the step (a batch's, or a single world's as ``E = 1``).

    Returns:
        ``(agent_rewards [E, M], network_rewards [E], values)``: ``values`` maps each
        component's name to its raw network value ``[E]`` (a per-sensor component's summed
        over the sensors). The agents' rewards always add up to the network reward under
        ``credit: local``; under ``credit: team`` each agent gets the network reward.

    Example:
        >>> import numpy as np
        >>> from ssa_marl.scenario import load_scenario
        >>> from ssa_marl.sim.batch import initial_batch, transition_batch
        >>> scenario = load_scenario("action_masking_study", {
        ...     "targets.count": 4, "reward.credit": "local"})
        >>> rngs = [np.random.default_rng(s) for s in (0, 1)]
        >>> batch = initial_batch(scenario, rngs)
        >>> actions = np.array([[1, 0, 0], [0, 0, 0]])
        >>> batch, events = transition_batch(batch, actions, rngs)
        >>> agents, network, values = batch_rewards(
        ...     scenario.reward, StepOutcome(batch.state, events, actions, np.zeros((2, 3), bool)))
        >>> agents.shape, bool(np.allclose(agents.sum(axis=1), network))
        ((2, 3), True)
        >>> values["active_action_subsidy"].tolist()
        [0.1, 0.0]
    """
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
    """The rewards of a single world's step (:func:`batch_rewards` of one episode).

    Args:
        config: the scenario's ``reward`` section.
        outcome: the step, with ``[M]`` actions.

    Returns:
        ``(agent_rewards [M], network_reward, values)``: ``values`` maps each component's
        name to its raw network value (a float).

    Example:
        >>> import numpy as np
        >>> from ssa_marl.scenario import load_scenario
        >>> from ssa_marl.sim.world import initial_world, transition
        >>> scenario = load_scenario("action_masking_study", {"targets.count": 4})
        >>> state = initial_world(scenario, np.random.default_rng(0))
        >>> actions = np.array([0, 0, 0])
        >>> state, events = transition(state, actions, np.random.default_rng(1))
        >>> agents, network, values = step_rewards(
        ...     scenario.reward, StepOutcome(state, events, actions, np.zeros(3, bool)))
        >>> agents.shape, round(network, 3), sorted(values)
        ((3,), 0.505, ['active_action_subsidy', 'invalid_action_penalty', 'mean_trace_sigmoid'])
    """
    agents, total, values = batch_rewards(config, outcome)
    return agents[0], float(total[0]), {name: float(v[0]) for name, v in values.items()}
