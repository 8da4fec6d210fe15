"""The front door (``import ssa_marl``) as a user's type checker and IDE meet it: every name it
serves has its real type (the lazy ones through a ``TYPE_CHECKING`` import, not ``Any``), and a
misspelt name is an error, checked by running mypy on a user's snippet."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

import ssa_marl

REPO = Path(__file__).resolve().parents[1]
SNIPPET = """
import ssa_marl

reveal_type(ssa_marl.parallel_env)
reveal_type(ssa_marl.parallel_env())
reveal_type(ssa_marl.CentralisedTasker)
reveal_type(ssa_marl.make_policy("greedy"))
reveal_type(ssa_marl.initial_world)
reveal_type(ssa_marl.load_scenario("action_masking_study"))
reveal_type(ssa_marl.scenario_names())
"""


@pytest.fixture(scope="module")
def revealed(tmp_path_factory) -> tuple[list[str], str]:
    pytest.importorskip("mypy", reason="the dev extra")
    snippet = tmp_path_factory.mktemp("user") / "snippet.py"
    snippet.write_text(SNIPPET + "ssa_marl.parralel_env\n")
    # From the checkout, with its mypy settings: the package as the wheel installs it (mypy does
    # not follow an editable install's import hook), and the cache make test's mypy warmed.
    done = subprocess.run([sys.executable, "-m", "mypy", str(snippet)], cwd=REPO,
                          capture_output=True, text=True, timeout=600)  # fmt: skip
    return re.findall(r'Revealed type is "(.*)"', done.stdout), done.stdout


def test_a_user_s_type_checker_sees_the_real_types_of_the_front_door(revealed):
    types, output = revealed
    assert len(types) == 7, output
    assert "ssa_marl.envs.parallel.SSAParallelEnv" in types[0]  # the factory's return type
    assert types[1] == "ssa_marl.envs.parallel.SSAParallelEnv"
    assert types[
        2
    ] == "def (*args: Any, **kwargs: Any) -> ssa_marl.envs.tasker.CentralisedTasker" or (
        "ssa_marl.envs.tasker.CentralisedTasker" in types[2]
    )
    assert types[3] == "ssa_marl.policies.base.Policy"
    assert "ssa_marl.sim.state.WorldState" in types[4]
    assert types[5] == "ssa_marl.scenario.schema.Scenario"
    assert types[6] in ("list[str]", "builtins.list[builtins.str]")  # by mypy version
    assert not [t for t in types if t == "Any"], types


def test_a_misspelt_front_door_name_is_a_type_error(revealed):
    """No module ``__getattr__`` for type checkers: the misspelling is caught, not ``Any``."""
    _, output = revealed
    assert 'Module has no attribute "parralel_env"' in output, output


def test_the_lazy_names_are_the_objects_their_modules_define():
    import importlib

    for name, module in ssa_marl._LAZY.items():
        if module.startswith("ssa_marl.training") and importlib.util.find_spec("torch") is None:
            continue
        assert getattr(ssa_marl, name) is getattr(importlib.import_module(module), name)
    assert "action_masking_study_corrected" in ssa_marl.scenario_names()
    assert ssa_marl.scenario_names() == sorted(ssa_marl.scenario_names())
