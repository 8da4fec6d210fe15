"""ssa_marl: multi-agent RL environments for space-situational-awareness sensor tasking.

>>> import ssa_marl
>>> scenario = ssa_marl.load_scenario("action_masking_study", {"targets.count": 40})
>>> scenario.num_targets, scenario.num_sensors
(40, 3)
"""

from ssa_marl.scenario import ScenarioError, load_scenario

__version__ = "0.1.0"
__all__ = ["ScenarioError", "__version__", "load_scenario"]
