"""Scenario layer: validated, immutable configuration and the initial-condition generator.

>>> from ssa_marl.scenario import load_scenario
>>> s = load_scenario("action_masking_study", {"targets.count": 40})
>>> s.num_sensors, s.num_targets, s.horizon_steps
(3, 40, 288)

The YAML format, defaults and draw order are documented in ``docs/scenarios.md``. The section
models (``Sensors``, ``Targets``, ``Filter``, ...) are in :mod:`ssa_marl.scenario.schema`.
"""

from ssa_marl.errors import ScenarioError
from ssa_marl.scenario.loader import bundled_scenarios, load_scenario, scenario_names
from ssa_marl.scenario.overrides import parse_override
from ssa_marl.scenario.sampling import InitialConditions, sample_initial_conditions
from ssa_marl.scenario.schema import Masks, Observation, Reward, Scenario

__all__ = [
    "InitialConditions",
    "Masks",
    "Observation",
    "Reward",
    "Scenario",
    "ScenarioError",
    "bundled_scenarios",
    "load_scenario",
    "parse_override",
    "sample_initial_conditions",
    "scenario_names",
]
