"""The simulated world: its state, configuration and transition, batches of episodes and the
access-window forecasts. The only place simulation state changes; no RL library is imported.

>>> import numpy as np
>>> from ssa_marl.scenario import load_scenario
>>> from ssa_marl.sim import initial_world, transition
>>> rng = np.random.default_rng(0)
>>> state = initial_world(load_scenario("action_masking_study", {"targets.count": 10}), rng)
>>> state, events = transition(state, np.array([0, 1, 2]), rng)
>>> state.step, events.assignment.tolist()
(1, [0, 1, 2])
"""

from ssa_marl.sim.batch import WorldBatch, initial_batch, stack, transition_batch
from ssa_marl.sim.config import WorldConfig
from ssa_marl.sim.state import StepEvents, WorldState
from ssa_marl.sim.world import initial_world, initial_worlds, transition

__all__ = [
    "StepEvents",
    "WorldBatch",
    "WorldConfig",
    "WorldState",
    "initial_batch",
    "initial_world",
    "initial_worlds",
    "stack",
    "transition",
    "transition_batch",
]
