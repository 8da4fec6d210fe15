"""The policy registry: names and specs (``greedy``, ``module:Class``, ``sb3:PATH``,
``benchmarl:PATH``, ``rllib:PATH``, each with ``?key=value`` arguments) to policy instances."""

from __future__ import annotations

import difflib
import importlib
import inspect
from typing import Any

from ssa_marl.errors import PolicyError
from ssa_marl.policies.base import Policy, observed_scenario
from ssa_marl.policies.endgame import EndgamePolicy
from ssa_marl.policies.heuristics import (
    AssignmentPolicy,
    CoordinatedGreedyPolicy,
    ForecastGreedyPolicy,
    GreedyPolicy,
    NullPolicy,
    RandomPolicy,
)
from ssa_marl.policies.planners import RolloutPolicy
from ssa_marl.scenario.reading import read_key_value

POLICIES: dict[str, type[Policy]] = {
    p.name: p
    for p in (RandomPolicy, GreedyPolicy, CoordinatedGreedyPolicy, ForecastGreedyPolicy,
              AssignmentPolicy, RolloutPolicy, EndgamePolicy, NullPolicy)
}  # fmt: skip
"""The heuristics by registry name."""
SB3_PREFIX = "sb3:"
"""The prefix of a Stable-Baselines3 model's spec (``sb3:PATH``)."""
RLLIB_PREFIX = "rllib:"
"""The prefix of an RLlib checkpoint's spec (``rllib:PATH``)."""
BENCHMARL_PREFIX = "benchmarl:"
"""The prefix of a BenchMARL run's spec (``benchmarl:PATH``)."""
PICKLED_PREFIXES = (SB3_PREFIX, RLLIB_PREFIX)
"""Specs whose files may be pickles (an SB3 ``.zip`` without weights beside it, an RLlib
checkpoint): they load only with ``trust=true``."""
PICKLE_NOTE = (
    "a pickle: loading it runs whatever code the file carries. Load it only if you trust "
    "where it came from, with ?trust=true in its spec or --trust-models"
)
"""Why a pickled model file needs the explicit opt-in."""
MODEL_PREFIXES = {  # prefix: (the class that loads such a model, the extra it needs)
    SB3_PREFIX: ("ssa_marl.training.policy:SB3Policy", "train"),
    BENCHMARL_PREFIX: ("ssa_marl.torchrl.policy:BenchmarlPolicy", "benchmarl"),
    RLLIB_PREFIX: ("ssa_marl.rllib.policy:RLlibPolicy", "ray"),
}
"""Trained models by prefix. Their loaders live in the client's folder (the extra that can read
such a model), named here rather than imported, so that this layer stays below them."""


def parse_spec(spec: str) -> tuple[str, dict[str, Any]]:
    """Split a policy spec into its base and its arguments.

    Args:
        spec: ``"base?key=value&key=value"`` (the ``?...`` part optional).

    Returns:
        ``(base, kwargs)``: the spec before ``?`` (stripped) and its arguments, each value
        read as YAML.

    Raises:
        PolicyError: ``spec`` is not a non-empty string, or an argument is not ``key=value``.

    Example:
        >>> parse_spec("sb3:runs/ppo?deterministic=false&k=3")
        ('sb3:runs/ppo', {'deterministic': False, 'k': 3})
        >>> parse_spec("greedy")
        ('greedy', {})
    """
    if not isinstance(spec, str) or not spec.strip():
        raise PolicyError(f"a policy spec must be a non-empty string, got {spec!r}")
    base, _, query = spec.strip().partition("?")
    kwargs: dict[str, Any] = {}
    for item in filter(None, query.split("&")):
        try:
            key, value = read_key_value(item)
        except ValueError as exc:
            raise PolicyError(f"policy {spec!r}: argument {item!r}: {exc}") from None
        kwargs[key] = value
    return base, kwargs


def trusted(spec: str) -> str:
    """A spec with ``trust=true`` added when it names a model file that may be a pickle
    (``sb3:``, ``rllib:``), for ``--trust-models``; other specs unchanged.

    Args:
        spec: a policy spec.

    Returns:
        The spec, trusted.

    Example:
        >>> trusted("sb3:elsewhere/model.zip"), trusted("rllib:ckpt?deterministic=false")
        ('sb3:elsewhere/model.zip?trust=true', 'rllib:ckpt?deterministic=false&trust=true')
        >>> trusted("greedy"), trusted("sb3:zoo/x?trust=false")
        ('greedy', 'sb3:zoo/x?trust=false')
    """
    base, kwargs = parse_spec(spec)
    if not base.startswith(PICKLED_PREFIXES) or "trust" in kwargs:
        return spec
    return f"{spec}{'&' if '?' in spec else '?'}trust=true"


def _load_class(target: str, spec: str) -> type:
    module_name, _, attr = target.partition(":")
    try:
        return getattr(importlib.import_module(module_name), attr)
    except (ImportError, AttributeError) as exc:
        raise PolicyError(f"cannot load policy {spec!r}: {exc}") from exc


def resolve_policy(spec: str) -> type:
    """The policy class of a spec.

    Args:
        spec: a registry name, ``sb3:PATH``, ``benchmarl:PATH``, ``rllib:PATH`` or
            ``module:Class`` (arguments after ``?`` are ignored here).

    Returns:
        The class (not an instance).

    Raises:
        PolicyError: an unknown name, a class that cannot be imported or that is no policy, a
            model prefix whose extra is not installed.

    Example:
        >>> resolve_policy("greedy?x=1").__name__
        'GreedyPolicy'
    """
    base, _ = parse_spec(spec)
    if base in POLICIES:
        return POLICIES[base]
    for prefix, (target, extra) in MODEL_PREFIXES.items():
        if base.startswith(prefix):
            try:
                return _load_class(target, spec)
            except PolicyError as exc:
                raise PolicyError(
                    f"policy {spec!r} needs the {extra} extra (pip install -e '.[{extra}]'): "
                    f"{exc.__cause__}"
                ) from None
    if ":" not in base:
        raise PolicyError(
            f"unknown policy {base!r}; allowed: {', '.join(POLICIES)}, module:Class, sb3:PATH, "
            "benchmarl:PATH or rllib:PATH"
        )
    cls = _load_class(base, spec)
    if not (hasattr(cls, "act") or hasattr(cls, "act_joint")) or not hasattr(cls, "reset"):
        raise PolicyError(f"policy {base!r} needs reset(seed) and act(...) or act_joint(...)")
    return cls


def _check_arguments(cls: type, spec: str, given: list[str], hidden: tuple[str, ...]) -> None:
    """:class:`PolicyError` naming an argument ``cls`` does not take, with the ones it takes
    (never those the spec itself fills in, ``hidden``)."""
    try:
        parameters = inspect.signature(cls).parameters
    except (TypeError, ValueError):  # pragma: no cover - a class without a signature
        return
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in parameters.values()):
        return
    kinds = (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)
    allowed = [n for n, p in parameters.items() if p.kind in kinds and n not in hidden]
    for name in given:
        if name not in allowed:
            close = difflib.get_close_matches(name, allowed, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise PolicyError(
                f"policy {spec!r}: unknown argument {name!r}{hint}; allowed: "
                f"{', '.join(allowed) or 'none'}"
            )


def make_policy(spec: str) -> Policy:
    """A fresh policy instance of a spec, with the spec's arguments.

    Args:
        spec: a registry name (``"greedy"``), ``"sb3:DIR"``, ``"rllib:DIR"`` or
            ``"module:Class"``, optionally followed by ``?key=value&...`` (keyword arguments of
            the class, each value read as YAML).

    Returns:
        The policy (call ``reset(seed)`` before each episode).

    Raises:
        PolicyError: the spec cannot be built (unknown name, missing file, an argument the
            class does not take, a bad value).

    Example:
        >>> make_policy("random").name
        'random'
        >>> make_policy("greedy?colour=red")
        Traceback (most recent call last):
        ...
        ssa_marl.errors.PolicyError: policy 'greedy?colour=red': unknown argument 'colour'; ...none
    """
    base, kwargs = parse_spec(spec)
    cls = resolve_policy(spec)
    hidden: tuple[str, ...] = ()
    for prefix in MODEL_PREFIXES:
        if base.startswith(prefix):
            kwargs = {"path": base[len(prefix) :], **kwargs}
            hidden = ("path",)
    _check_arguments(cls, spec, [k for k in kwargs if k not in hidden], hidden)
    try:
        return cls(**kwargs)
    except TypeError as exc:
        raise PolicyError(f"policy {spec!r}: {exc}") from None


def check_policy(policy: Any, spec: str, scenario, scheme: str) -> None:
    """Refuse a policy that cannot run a scenario in a scheme, before any episode.

    Args:
        policy: the policy instance (:func:`make_policy`).
        spec: its spec, for the message.
        scenario: the :class:`~ssa_marl.scenario.Scenario` to be run.
        scheme: ``"decentralised"`` or ``"centralised"``.

    Raises:
        PolicyError: a centralised-only policy asked to decentralise, observation settings of
            the policy's own that do not fit the scenario (:func:`~ssa_marl.policies.base.
            observed_scenario`), or the policy's own ``check(scenario, scheme)`` refusing.

    Example:
        >>> from ssa_marl.scenario import load_scenario
        >>> scenario = load_scenario("action_masking_study")
        >>> check_policy(make_policy("greedy"), "greedy", scenario, "decentralised")
        >>> check_policy(make_policy("coordinated_greedy"), "coordinated_greedy", scenario,
        ...              "decentralised")
        Traceback (most recent call last):
        ...
        ssa_marl.errors.PolicyError: policy 'coordinated_greedy' is centralised only ...
    """
    if scheme == "decentralised" and getattr(policy, "centralised_only", False):
        raise PolicyError(
            f"policy {spec!r} is centralised only (it chooses the joint action of all sensors);"
            " run it with --scheme centralised or both"
        )
    observed_scenario(policy, scenario, spec)  # its own observation settings fit the scenario
    check = getattr(policy, "check", None)
    if check is not None:
        check(scenario, scheme)
