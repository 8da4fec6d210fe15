"""The layers of ``ARCHITECTURE.md``: every import of an ssa_marl module, at module level or
inside a function, points to a lower layer or to the module's own folder; and no module imports
itself back through others (no import cycle, inside a folder or across)."""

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


def _module_name(root: Path, path: Path) -> str:
    parts = list(path.relative_to(root.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def import_graph(root: Path) -> dict[str, set[str]]:
    """``{module: the package's modules it imports}`` of the package at ``root``: every import,
    at module level or inside a function, but those under ``if TYPE_CHECKING:`` (they never
    run); ``from package import name`` counts as importing ``package.name`` when that is a
    module."""
    modules = {_module_name(root, p): p for p in root.rglob("*.py") if "zoo" not in p.parts}
    graph = {}
    for name, path in modules.items():
        tree = ast.parse(path.read_text(), str(path))
        guards = [n for n in ast.walk(tree) if isinstance(n, ast.If)
                  and "TYPE_CHECKING" in ast.unparse(n.test)]  # fmt: skip
        typing_only = {id(n) for guard in guards for n in ast.walk(guard)}
        found = set()
        for node in ast.walk(tree):
            if id(node) in typing_only:
                continue
            if isinstance(node, ast.Import):
                found |= {a.name for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                for a in node.names:
                    inner = f"{node.module}.{a.name}"
                    found.add(inner if inner in modules else node.module)
        graph[name] = {m for m in found if m in modules and m != name}
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The import cycles of ``graph``: its strongly connected components of more than one
    module (Tarjan's algorithm), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_the_package_has_no_import_cycle():
    """A cycle makes a module's meaning depend on which of its members was imported first;
    the kernel seams (``vectorised.py`` and ``compiled.py`` under ``kernels.py``) are leaves."""
    assert cycles(import_graph(PACKAGE)) == []


def test_the_cycle_check_finds_a_planted_cycle(tmp_path):
    """The check can fail: a function-level import closing a loop is a cycle; one under
    ``TYPE_CHECKING`` is not."""
    package = tmp_path / "pkg"
    (package / "sub").mkdir(parents=True)
    (package / "__init__.py").write_text("")
    (package / "sub" / "__init__.py").write_text("")
    (package / "sub" / "a.py").write_text("from pkg.sub import b\n")
    (package / "sub" / "b.py").write_text("def f():\n    from pkg.sub.c import g\n")
    (package / "sub" / "c.py").write_text("import pkg.sub.a\n")
    (package / "sub" / "d.py").write_text(
        "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from pkg.sub import a\n"
    )
    (package / "sub" / "e.py").write_text("from pkg.sub import d\n")
    assert cycles(import_graph(package)) == [["pkg.sub.a", "pkg.sub.b", "pkg.sub.c"]]


def test_no_package_binds_a_submodule_s_name_to_something_else():
    """``from ssa_marl.experiments import compare`` is the function, so the module may not be
    called ``compare`` too (the module would be hidden, and importing it would rebind the
    name)."""
    wrong = []
    for init in PACKAGE.rglob("__init__.py"):
        package = _module_name(PACKAGE, init)
        submodules = {p.stem for p in init.parent.glob("*.py")} | {
            p.name for p in init.parent.iterdir() if (p / "__init__.py").exists()
        }
        for node in ast.parse(init.read_text()).body:
            if isinstance(node, ast.ImportFrom) and node.module:
                for alias in node.names:
                    bound = alias.asname or alias.name
                    if (
                        bound in submodules
                        and f"{node.module}.{alias.name}" != f"{package}.{bound}"
                    ):
                        wrong.append(f"{package}.{bound} is {node.module}.{alias.name}")
    assert not wrong, wrong
