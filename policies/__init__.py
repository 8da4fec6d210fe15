"""Tasking policies: benchmark heuristics, trained models and a registry by name.

>>> from policies import make_policy, POLICIES
>>> sorted(POLICIES)
['coordinated_greedy', 'forecast_greedy', 'greedy', 'null', 'random']
>>> make_policy("greedy").name
'greedy'

A policy *spec* is one of

* a registry name (``greedy``);
* ``module:Class`` for your own (a :class:`~policies.base.Policy` subclass, or any object with
  ``reset(seed)`` and ``act(observation, mask, info)`` and/or ``act_joint``);
* ``sb3:PATH`` for a Stable-Baselines3 model trained by ``ssa-marl train`` (``PATH`` is the
  training directory or a ``.zip`` in it; :class:`policies.sb3.SB3Policy`);
* ``rllib:PATH`` for an RLlib checkpoint of :func:`ssa_marl.rllib.save_checkpoint`
  (:class:`policies.rllib.RLlibPolicy`; the ``ray`` extra);

optionally followed by ``?key=value&key=value``: keyword arguments of the class, each value
read as YAML (``sb3:runs/ppo?deterministic=false``, ``mypkg.mod:Mine?weights=w.npy&k=3``).
"""

from __future__ import annotations

import importlib
from typing import Any

import yaml

from policies.base import CatalogueView, Policy, PolicyError, argmax_random_tie
from policies.heuristics import (
    CoordinatedGreedyPolicy,
    ForecastGreedyPolicy,
    GreedyPolicy,
    NullPolicy,
    RandomPolicy,
)
from ssa_marl.scenario import read_value

POLICIES: dict[str, type[Policy]] = {
    p.name: p
    for p in (RandomPolicy, GreedyPolicy, CoordinatedGreedyPolicy, ForecastGreedyPolicy, NullPolicy)
}
SB3_PREFIX = "sb3:"
RLLIB_PREFIX = "rllib:"


def parse_spec(spec: str) -> tuple[str, dict[str, Any]]:
    """``"name?key=value&..."`` -> ``("name", {key: value, ...})`` (values read as YAML)."""
    if not isinstance(spec, str) or not spec.strip():
        raise PolicyError(f"a policy spec must be a non-empty string, got {spec!r}")
    base, _, query = spec.strip().partition("?")
    kwargs: dict[str, Any] = {}
    for item in filter(None, query.split("&")):
        key, sep, raw = item.partition("=")
        if not sep or not key.strip():
            raise PolicyError(f"policy {spec!r}: argument {item!r} is not key=value")
        try:
            kwargs[key.strip()] = read_value(raw)
        except yaml.YAMLError as exc:
            raise PolicyError(f"policy {spec!r}: argument {item!r}: {exc}") from None
    return base, kwargs


def resolve_policy(spec: str) -> type:
    """The policy class of a spec (registry name, ``module:Class`` or ``sb3:PATH``)."""
    base, _ = parse_spec(spec)
    if base in POLICIES:
        return POLICIES[base]
    if base.startswith(SB3_PREFIX):
        from policies.sb3 import SB3Policy

        return SB3Policy
    if base.startswith(RLLIB_PREFIX):
        from policies.rllib import RLlibPolicy

        return RLlibPolicy
    if ":" not in base:
        raise PolicyError(
            f"unknown policy {base!r}; allowed: {', '.join(POLICIES)}, module:Class, sb3:PATH "
            "or rllib:PATH"
        )
    module_name, _, attr = base.partition(":")
    try:
        module = importlib.import_module(module_name)
        cls = getattr(module, attr)
    except (ImportError, AttributeError) as exc:
        raise PolicyError(f"cannot load policy {base!r}: {exc}") from exc
    if not (hasattr(cls, "act") or hasattr(cls, "act_joint")) or not hasattr(cls, "reset"):
        raise PolicyError(f"policy {base!r} needs reset(seed) and act(...) or act_joint(...)")
    return cls


def make_policy(spec: str):
    """A fresh policy instance of a spec, with the spec's arguments."""
    base, kwargs = parse_spec(spec)
    cls = resolve_policy(spec)
    for prefix in (SB3_PREFIX, RLLIB_PREFIX):
        if base.startswith(prefix):
            kwargs = {"path": base[len(prefix) :], **kwargs}
    try:
        return cls(**kwargs)
    except TypeError as exc:
        raise PolicyError(f"policy {spec!r}: bad arguments {sorted(kwargs)}: {exc}") from None


def check_policy(policy: Any, spec: str, scenario, scheme: str) -> None:
    """Raise :class:`PolicyError` if ``policy`` cannot run ``scenario`` in ``scheme``: a
    centralised-only policy asked to decentralise, or the policy's own ``check`` refusing."""
    if scheme == "decentralised" and getattr(policy, "centralised_only", False):
        raise PolicyError(
            f"policy {spec!r} is centralised only (it chooses the joint action of all sensors);"
            " run it with --scheme centralised or both"
        )
    check = getattr(policy, "check", None)
    if check is not None:
        check(scenario, scheme)


__all__ = [
    "POLICIES",
    "RLLIB_PREFIX",
    "SB3_PREFIX",
    "CatalogueView",
    "CoordinatedGreedyPolicy",
    "ForecastGreedyPolicy",
    "GreedyPolicy",
    "NullPolicy",
    "Policy",
    "PolicyError",
    "RandomPolicy",
    "argmax_random_tie",
    "check_policy",
    "make_policy",
    "parse_spec",
    "resolve_policy",
]
