"""Tasking policies: benchmark heuristics and a registry by name.

>>> from policies import make_policy, POLICIES
>>> sorted(POLICIES)
['coordinated_greedy', 'forecast_greedy', 'greedy', 'null', 'random']
>>> make_policy("greedy").name
'greedy'

User policies plug in as ``module:Class`` (a :class:`~policies.base.Policy` subclass, or any
object with ``reset(seed)`` and ``act(observation, mask, info)`` and/or ``act_joint``).
"""

from __future__ import annotations

import importlib

from policies.base import CatalogueView, Policy, argmax_random_tie
from policies.heuristics import (
    CoordinatedGreedyPolicy,
    ForecastGreedyPolicy,
    GreedyPolicy,
    NullPolicy,
    RandomPolicy,
)

POLICIES: dict[str, type[Policy]] = {
    p.name: p
    for p in (RandomPolicy, GreedyPolicy, CoordinatedGreedyPolicy, ForecastGreedyPolicy, NullPolicy)
}


def resolve_policy(spec: str) -> type:
    """The policy class for a registry name or a ``module:Class`` path."""
    if spec in POLICIES:
        return POLICIES[spec]
    if ":" not in spec:
        raise ValueError(f"unknown policy {spec!r}; allowed: {', '.join(POLICIES)} or module:Class")
    module_name, _, attr = spec.partition(":")
    try:
        module = importlib.import_module(module_name)
        cls = getattr(module, attr)
    except (ImportError, AttributeError) as exc:
        raise ValueError(f"cannot load policy {spec!r}: {exc}") from exc
    if not (hasattr(cls, "act") or hasattr(cls, "act_joint")) or not hasattr(cls, "reset"):
        raise ValueError(f"policy {spec!r} needs reset(seed) and act(...) or act_joint(...)")
    return cls


def make_policy(spec: str):
    """A fresh policy instance for a registry name or ``module:Class``."""
    return resolve_policy(spec)()


__all__ = [
    "POLICIES",
    "CatalogueView",
    "CoordinatedGreedyPolicy",
    "ForecastGreedyPolicy",
    "GreedyPolicy",
    "NullPolicy",
    "Policy",
    "RandomPolicy",
    "argmax_random_tie",
    "make_policy",
    "resolve_policy",
]
