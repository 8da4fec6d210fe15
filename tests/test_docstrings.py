"""The reference documentation's contract, checked on every public callable of the package:
a docstring that stands on its own (never deferring to another), ``Args:`` when it takes
arguments, ``Returns:`` when it returns something, and an ``Example:`` that runs as a doctest
(functions and classes; the doctests run with the rest of the suite). Modules of an optional
extra that is not installed are skipped, as their tests are."""

from __future__ import annotations

import enum
import importlib
import importlib.util
import inspect
import pkgutil

import pytest

import ssa_marl

DEFERRING = ("(module docstring)", "see the module docstring", "(see the module docstring)")
EXTRAS = {"ssa_marl.training": "stable_baselines3", "ssa_marl.rllib": "ray",
          "ssa_marl.torchrl": "torchrl"}  # fmt: skip
NO_EXAMPLE = ("ssa_marl.physics.compiled", "ssa_marl.estimation.compiled", "ssa_marl._compat")
"""Modules whose callables need no example: numba loops (tested against the numpy kernels) and
the import machinery of the old names."""
WIRING = "add_parser"
"""The argparse wiring of each ``ssa_marl.cli`` command: no example (its defaults are tested
together, ``tests/test_cli.py``), where eight near-identical ones said nothing a reader
needs."""


def _modules() -> list[str]:
    names = ["ssa_marl"]
    for info in pkgutil.walk_packages(ssa_marl.__path__, "ssa_marl."):
        if info.name.endswith("__main__"):  # importing it runs the command line
            continue
        extra = next((e for p, e in EXTRAS.items() if info.name.startswith(p)), None)
        if extra is not None and importlib.util.find_spec(extra) is None:
            continue
        if info.name.endswith(".compiled") and importlib.util.find_spec("numba") is None:
            continue
        names.append(info.name)
    return names


def _public(module) -> list[tuple[str, object]]:
    """The public functions and classes defined in ``module`` (not those it imports)."""
    names = getattr(module, "__all__", None) or [n for n in vars(module) if not n.startswith("_")]
    out = []
    for name in names:
        try:
            obj = getattr(module, name, None)
        except ImportError as exc:  # a lazy name of an extra that is not installed
            if exc.name is None or exc.name.startswith("ssa_marl"):
                raise
            continue
        if (inspect.isfunction(obj) or inspect.isclass(obj)) and getattr(
            obj, "__module__", None
        ) == module.__name__:
            out.append((name, obj))
    return out


def _parameters(fn) -> list[str]:
    try:
        signature = inspect.signature(fn)
    except (TypeError, ValueError):
        return []
    return [p for p in signature.parameters if p not in ("self", "cls")]


def _problems(qualname: str, obj, module_name: str, method: bool = False) -> list[str]:
    doc = inspect.getdoc(obj) or ""
    if not doc:
        return [f"{qualname}: no docstring"]
    problems = []
    if any(phrase in doc for phrase in DEFERRING):
        problems.append(f"{qualname}: defers to another docstring")
    if method:
        return problems
    target = obj.__init__ if inspect.isclass(obj) else obj
    if _parameters(target) and "Args:" not in doc and not inspect.isclass(obj):
        problems.append(f"{qualname}: no Args:")
    if (
        inspect.isclass(obj)
        and "__init__" in vars(obj)  # a constructor of its own (else its base's documents it)
        and _parameters(target)
        and "Args:" not in doc
        and "Args:" not in (inspect.getdoc(target) or "")
        and not _is_record(obj)
    ):
        problems.append(f"{qualname}: no Args: (class or __init__)")
    if inspect.isfunction(obj):
        returns = inspect.signature(obj).return_annotation
        if returns not in (None, "None", inspect.Signature.empty) and not (
            "Returns:" in doc or "Yields:" in doc
        ):
            problems.append(f"{qualname}: no Returns:")
    wiring = module_name.startswith("ssa_marl.cli.") and qualname.endswith(f".{WIRING}")
    if module_name not in NO_EXAMPLE and ">>>" not in doc and not _is_record(obj) and not wiring:
        problems.append(f"{qualname}: no Example (doctest)")
    return problems


def _is_record(obj) -> bool:
    """A record of documented fields (a dataclass, named tuple, pydantic model or enum: its
    fields are its arguments) or an exception class: no example needed."""
    return inspect.isclass(obj) and (
        hasattr(obj, "__dataclass_fields__")
        or hasattr(obj, "_fields")
        or hasattr(obj, "model_fields")
        or issubclass(obj, (BaseException, enum.Enum))
    )


@pytest.mark.parametrize("module_name", _modules())
def test_every_public_callable_is_documented(module_name):
    module = importlib.import_module(module_name)
    problems = [] if module.__doc__ else [f"{module_name}: no module docstring"]
    for name, obj in _public(module):
        problems += _problems(f"{module_name}.{name}", obj, module_name)
        if inspect.isclass(obj):
            for attr, member in vars(obj).items():
                if attr.startswith("_") or not (
                    inspect.isfunction(member)
                    or isinstance(member, (staticmethod, classmethod, property))
                ):
                    continue
                member = getattr(member, "__func__", getattr(member, "fget", member))
                problems += _problems(f"{module_name}.{name}.{attr}", member, module_name, True)
    assert not problems, "\n".join(problems)
