"""ssa_marl: multi-agent RL environments for space-situational-awareness sensor tasking.

>>> import ssa_marl
>>> env = ssa_marl.parallel_env("action_masking_study", **{"targets.count": 20})
>>> observations, infos = env.reset(seed=0)
>>> env.agents
['sensor_0', 'sensor_1', 'sensor_2']
>>> observations["sensor_0"]["action_mask"].shape
(21,)
"""

from ssa_marl.env import SSAParallelEnv, env, parallel_env
from ssa_marl.scenario import Scenario, ScenarioError, load_scenario
from ssa_marl.tasker import CentralisedTasker

__version__ = "0.1.0"
__all__ = [
    "CentralisedTasker",
    "SSAParallelEnv",
    "Scenario",
    "ScenarioError",
    "__version__",
    "env",
    "load_scenario",
    "parallel_env",
]
