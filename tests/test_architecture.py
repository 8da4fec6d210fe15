"""The layers of ``ARCHITECTURE.md``: every import of an ssa_marl module, at module level or
inside a function, points to a lower layer or to the module's own folder."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "ssa_marl"
LAYERS = (  # lowest first; a module may import the layers before its own
    ("errors", "types", "_compat"),
    ("physics",),
    ("scenario",),
    ("estimation",),
    ("sim",),
    ("envs",),
    ("policies",),
    ("experiments",),
    ("training", "rllib", "torchrl"),  # the clients (optional extras): none imports another
    ("cli", "__init__"),
    ("__main__",),
)
RANK = {name: rank for rank, names in enumerate(LAYERS) for name in names}


def _part(module: str) -> str:
    """The top-level part of ``ssa_marl`` a module belongs to (``ssa_marl.sim.world`` -> sim)."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def _imports(path: Path) -> list[tuple[int, str]]:
    tree = ast.parse(path.read_text(), str(path))
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.append((node.lineno, node.module))
            if node.module == "ssa_marl":
                found += [(node.lineno, f"ssa_marl.{a.name}") for a in node.names]
    return [(line, name) for line, name in found if name.split(".")[0] == "ssa_marl"]


def _modules() -> list[Path]:
    return sorted(p for p in PACKAGE.rglob("*.py") if "zoo" not in p.parts)


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_imports_point_down(path):
    own = _part("ssa_marl." + ".".join(path.relative_to(PACKAGE).with_suffix("").parts))
    assert own in RANK, f"{path}: a folder that is not in the layer table"
    wrong = []
    for line, name in _imports(path):
        other = _part(name)
        if other == own:
            continue
        if other not in RANK:
            wrong.append(f"line {line}: {name} (unknown part {other!r})")
        elif RANK[other] >= RANK[own]:
            wrong.append(f"line {line}: {name} ({other} is not below {own})")
    assert not wrong, f"{path.relative_to(PACKAGE)}:\n" + "\n".join(wrong)


def test_every_folder_is_a_layer():
    folders = {p.name for p in PACKAGE.iterdir() if p.is_dir() and (p / "__init__.py").exists()}
    modules = {p.stem for p in PACKAGE.glob("*.py")}
    assert folders | modules <= set(RANK), sorted((folders | modules) - set(RANK))


@pytest.mark.parametrize("layer", ["ssa_marl.physics", "ssa_marl.estimation", "ssa_marl.sim"])
def test_the_numerical_layers_import_no_rl_library(layer):
    code = (
        f"import sys, {layer}; "
        "libraries = ('gymnasium', 'pettingzoo', 'torch', 'torchrl', 'stable_baselines3', 'ray'); "
        "bad = sorted(m for m in libraries"
        " if m in sys.modules); print(bad)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout
