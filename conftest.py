"""Collection of the doctests in the package: the folders of an optional extra that is not
installed are skipped, as their tests are, and so is an example that imports one."""

import importlib.util

collect_ignore = ["policies"]  # the 0.4 import path: a link to ssa_marl/policies
if importlib.util.find_spec("stable_baselines3") is None:  # the train extra
    collect_ignore.append("ssa_marl/training")
if importlib.util.find_spec("ray") is None:  # the ray extra
    collect_ignore.append("ssa_marl/rllib")
if importlib.util.find_spec("torchrl") is None:  # the torchrl extra
    collect_ignore.append("ssa_marl/torchrl")
if importlib.util.find_spec("numba") is None:  # the fast extra
    collect_ignore += ["ssa_marl/physics/compiled.py", "ssa_marl/estimation/compiled.py"]


def pytest_collection_modifyitems(config, items):
    """Skip a docstring example that imports a module of an extra that is not installed (the
    example of a core module that also shows an extra's side, ``write_weights``'s torch)."""
    import re

    import pytest

    for item in items:
        test = getattr(item, "dtest", None)
        if test is None:
            continue
        source = "".join(example.source for example in test.examples)
        for module in re.findall(r"^\s*(?:import|from) (\w+)", source, re.M):
            if importlib.util.find_spec(module) is None:
                item.add_marker(pytest.mark.skip(reason=f"the example needs {module}"))
                break
