"""Tasking policies: benchmark heuristics, trained models and a registry by name.

>>> from ssa_marl.policies import make_policy, POLICIES
>>> sorted(POLICIES)
['assignment', 'coordinated_greedy', 'endgame', 'forecast_greedy', 'greedy', 'null', 'random',
 'rollout']
>>> make_policy("greedy").name
'greedy'

A policy *spec* is one of

* a registry name (``greedy``);
* ``module:Class`` for your own (a :class:`~ssa_marl.policies.base.Policy` subclass, or any
  object with ``reset(seed)`` and ``act(observation, mask, info)`` and/or ``act_joint``);
* ``sb3:PATH`` for a Stable-Baselines3 model trained by ``ssa-marl train`` (``PATH`` is the
  training directory or a ``.zip`` in it; :class:`ssa_marl.training.policy.SB3Policy`);
* ``benchmarl:PATH`` for a BenchMARL run of ``ssa-marl train --framework benchmarl`` (the run
  directory or a checkpoint ``.pt`` in it; :class:`ssa_marl.torchrl.policy.BenchmarlPolicy`; the
  ``benchmarl`` extra);
* ``rllib:PATH`` for an RLlib checkpoint of :func:`ssa_marl.rllib.save_checkpoint`
  (:class:`ssa_marl.rllib.policy.RLlibPolicy`; the ``ray`` extra);

optionally followed by ``?key=value&key=value``: keyword arguments of the class, each value
read as YAML (``sb3:runs/ppo?deterministic=false``, ``mypkg.mod:Mine?weights=w.npy&k=3``).
"""

from ssa_marl._compat import redirect_policies

redirect_policies(__name__)  # the 0.4 top-level name ``policies``: deprecated, this module

from ssa_marl.envs.view import CatalogueView  # noqa: E402
from ssa_marl.errors import PolicyError  # noqa: E402
from ssa_marl.policies.base import Policy, argmax_random_tie, distinct_choice, masked_choice  # noqa: E402
from ssa_marl.policies.endgame import EndgamePolicy  # noqa: E402
from ssa_marl.policies.heuristics import (  # noqa: E402
    AssignmentPolicy,
    CoordinatedGreedyPolicy,
    ForecastGreedyPolicy,
    GreedyPolicy,
    NullPolicy,
    RandomPolicy,
)
from ssa_marl.policies.planners import RolloutPolicy  # noqa: E402
from ssa_marl.policies.registry import POLICIES, check_policy, make_policy  # noqa: E402

__all__ = [
    "POLICIES",
    "AssignmentPolicy",
    "CatalogueView",
    "CoordinatedGreedyPolicy",
    "EndgamePolicy",
    "ForecastGreedyPolicy",
    "GreedyPolicy",
    "NullPolicy",
    "Policy",
    "PolicyError",
    "RandomPolicy",
    "RolloutPolicy",
    "argmax_random_tie",
    "check_policy",
    "distinct_choice",
    "make_policy",
    "masked_choice",
]
