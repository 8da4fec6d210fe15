"""Scenario layer: validated, immutable configuration and the initial-condition generator.

>>> from ssa_marl.scenario import load_scenario
>>> s = load_scenario("action_masking_study", {"targets.count": 40})
>>> s.num_sensors, s.num_targets, s.horizon_steps
(3, 40, 288)

The YAML format, defaults and draw order are documented in ``docs/scenarios.md``.
"""

from ssa_marl.scenario.loader import (
    apply_overrides,
    bundled_scenarios,
    load_scenario,
    parse_override,
    read_value,
)
from ssa_marl.scenario.sampling import InitialConditions, draw_spec, sample_initial_conditions
from ssa_marl.scenario.schema import (
    ELEMENT_KEYS,
    Elements,
    ElementSpec,
    Filter,
    Masks,
    Observation,
    Problem,
    Reward,
    RewardComponent,
    Scenario,
    ScenarioError,
    Sensors,
    SigmaPoints,
    Site,
    Targets,
    Uniform,
)

__all__ = [
    "ELEMENT_KEYS",
    "ElementSpec",
    "Elements",
    "Filter",
    "InitialConditions",
    "Masks",
    "Observation",
    "Problem",
    "Reward",
    "RewardComponent",
    "Scenario",
    "ScenarioError",
    "Sensors",
    "SigmaPoints",
    "Site",
    "Targets",
    "Uniform",
    "apply_overrides",
    "bundled_scenarios",
    "draw_spec",
    "load_scenario",
    "parse_override",
    "read_value",
    "sample_initial_conditions",
]
