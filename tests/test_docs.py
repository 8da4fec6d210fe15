"""The README and the docs as a user meets them: their links resolve inside the repository, and
their code runs.

* Every ``python`` block runs, as written, in a fresh interpreter in a scratch directory (with
  the repository's top-level folders linked in, as a checkout has them).
* Every ``ssa-marl`` command of a ``bash`` block runs, the commands of one block in order in one
  scratch directory (so that a file one command writes is there for the next, as for a user),
  on smoke budgets: tiny catalogues and horizons, one episode, a few dozen training steps. What
  is checked is that the command, its arguments, scenario names, files and policy specs are
  right; the numbers are the documents' own business. Other commands must name files that
  exist.
* A comment ``<!-- docs-test: skip (reason) -->`` before a block skips it (a training run of
  minutes, a Ray cluster); ``<!-- docs-test: replace "A" "B" -->`` runs the block with ``A``
  replaced by ``B`` (a smaller budget).
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
DOCUMENTS = [REPO / "README.md", REPO / "ARCHITECTURE.md", *sorted((REPO / "docs").glob("*.md"))]
TOP_LEVEL = ("scenarios", "sweeps", "zoo", "docs", "examples", "benchmarks", "scripts", "tests")
FENCE = re.compile(r"(?:<!-- docs-test: (.*?) -->\n)?```(\w*)\n(.*?)```", re.S)
SMOKE = ["--set", "targets.count=3", "--set", "horizon_steps=3"]


@dataclass(frozen=True)
class Block:
    document: Path
    line: int
    language: str
    code: str
    directive: str

    @property
    def id(self) -> str:
        return f"{self.document.relative_to(REPO)}:{self.line}"


def _blocks(language: str) -> list[Block]:
    out = []
    for document in DOCUMENTS:
        text = document.read_text(encoding="utf-8")
        for match in FENCE.finditer(text):
            if match.group(2) == language:
                line = text.count("\n", 0, match.start(2)) + 1
                out.append(Block(document, line, language, match.group(3), match.group(1) or ""))
    return out


def _prepare(block: Block) -> str:
    if block.directive.startswith("skip"):
        pytest.skip(f"{block.id}: {block.directive}")
    code = block.code
    for old, new in re.findall(r'replace "(.*?)" "(.*?)"', block.directive):
        assert old in code, f"{block.id}: the replaced text {old!r} is not in the block"
        code = code.replace(old, new)
    return code


@pytest.fixture
def scratch(tmp_path) -> Path:
    for name in TOP_LEVEL:
        (tmp_path / name).symlink_to(REPO / name)
    return tmp_path


EXTRAS = {"train": "stable_baselines3", "ray": "ray", "torchrl": "torchrl",
          "benchmarl": "benchmarl", "fast": "numba", "plot": "matplotlib"}  # fmt: skip
"""The optional extras and a module each brings: a block that fails only for want of one that
is not installed is skipped, as the extras' own tests are (the core-only job)."""


def _skip_without_an_extra(block: Block, stderr: str) -> None:
    """Skip ``block`` if ``stderr`` says it needed a module of an extra that is not installed
    (Python's ``No module named`` or our ``pip install -e '.[extra]'``)."""
    import importlib.util

    modules = {*EXTRAS.values(), "torch", "sb3_contrib", "tensordict", "safetensors"}
    for module in sorted(modules):
        if importlib.util.find_spec(module) is None and f"No module named '{module}'" in stderr:
            pytest.skip(f"{block.id}: needs {module} (an extra not installed)")
    for extra, module in EXTRAS.items():
        if importlib.util.find_spec(module) is None and f".[{extra}]" in stderr:
            pytest.skip(f"{block.id}: needs the {extra} extra")


def _environment() -> dict[str, str]:
    env = {**os.environ, "MPLBACKEND": "Agg", "OMP_NUM_THREADS": "1"}
    env.pop("PYTHONPATH", None)  # the installed package, as a user has it
    return env


@pytest.mark.parametrize("block", _blocks("python"), ids=lambda b: b.id)
def test_a_python_block_runs(block, scratch):
    code = "import torch\ntorch.set_num_threads(1)\n" if "torch" in sys.modules else ""
    code += _prepare(block)
    done = subprocess.run([sys.executable, "-c", code], cwd=scratch, capture_output=True,
                          text=True, timeout=600, env=_environment())  # fmt: skip
    if done.returncode != 0:
        _skip_without_an_extra(block, done.stderr)
    assert done.returncode == 0, f"{block.id}\n{done.stderr[-3000:]}"


def _commands(code: str) -> list[list[str]]:
    joined = re.sub(r"\\\n\s*", " ", code)
    commands = []
    for line in joined.splitlines():
        line = line.split(" #")[0].strip()
        if line and not line.startswith("#"):
            commands.append(shlex.split(line))
    return commands


def _smoke(words: list[str]) -> list[str]:
    """An ``ssa-marl`` command on smoke budgets (module docstring)."""
    command, args = words[0], list(words[1:])
    budgets = {"--episodes": "1", "--timesteps": "64", "--pretrain-steps": "32", "--every": "0",
               "--workers": "1"}  # fmt: skip
    for flag, value in budgets.items():
        if flag in args:
            args[args.index(flag) + 1] = value
    extra = [] if command in ("sweep", "benchmark") else list(SMOKE)  # no SCENARIO to shrink
    if command == "train" and "benchmarl" in args:  # --framework benchmarl
        small = (
            "on_policy_collected_frames_per_batch=32",
            "on_policy_minibatch_size=16",
            "on_policy_n_minibatch_iters=1",
            "off_policy_collected_frames_per_batch=32",
            "off_policy_n_optimizer_steps=1",
            "off_policy_train_batch_size=16",
        )
        extra += ["--num-envs", "2", *[word for kv in small for word in ("--hyper", kv)]]
    elif command == "train":
        extra += ["--hyper", "rollout_steps=32", "--hyper", "batch_size=32", "--hyper",
                  "n_epochs=1"]  # fmt: skip
    if command in ("compare", "train", "sweep", "benchmark"):
        extra.append("--quiet")
    return [command, *args, *extra]


@pytest.mark.parametrize("block", _blocks("bash"), ids=lambda b: b.id)
def test_a_shell_block_runs(block, scratch):
    for words in _commands(_prepare(block)):
        program = Path(words[0]).name
        if program == "ssa-marl":
            argv = [sys.executable, "-m", "ssa_marl.cli", *_smoke(words[1:])]
            done = subprocess.run(
                argv, cwd=scratch, capture_output=True, text=True, timeout=600, env=_environment()
            )
            if done.returncode != 0:
                _skip_without_an_extra(block, done.stderr)
            assert done.returncode == 0, f"{block.id}: {shlex.join(words)}\n{done.stderr[-3000:]}"
        elif program in ("python", "python3"):
            assert (REPO / words[1]).is_file(), f"{block.id}: {words[1]} does not exist"
        elif program == "make":
            targets = re.findall(r"^([a-z-]+):", (REPO / "Makefile").read_text(), re.M)
            assert words[1] in targets, f"{block.id}: no make target {words[1]!r}"
        else:
            pytest.fail(f"{block.id}: {program!r}: say how to check it or mark the block skipped")


LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")


@pytest.mark.parametrize("document", DOCUMENTS, ids=lambda d: str(d.relative_to(REPO)))
def test_links_resolve_inside_the_repository(document):
    text = document.read_text(encoding="utf-8")
    broken = []
    for target in LINK.findall(text):
        if target.startswith(("http://", "https://", "#", "mailto:")):
            continue
        path = (document.parent / target.split("#")[0]).resolve()
        if not path.is_relative_to(REPO):
            broken.append(f"{target}: outside the repository")
        elif not path.exists():
            broken.append(f"{target}: no such file")
    assert not broken, broken
    assert "../shared" not in text, "a reference outside the repository"


_PLANTED_MODULE = '''
def speed(distance_km: float, time_s: float) -> float:
    """The mean speed.

    Args:
        distance_km: the distance.
        {parameter}: the time.
    """
    return distance_km / time_s
'''


def _planted_site(folder: Path, parameter: str) -> Path:
    """A small documentation site of one module documented by mkdocstrings, as ours is; with
    ``parameter`` other than ``time_s`` its docstring names a parameter the signature lacks (the
    griffe warning that a ``--quiet`` strict build let through)."""
    (folder / "docs").mkdir()
    (folder / "docs" / "index.md").write_text("# Planted\n\n::: planted_module\n")
    (folder / "planted_module.py").write_text(_PLANTED_MODULE.format(parameter=parameter))
    config = folder / "mkdocs.yml"
    config.write_text(
        "site_name: planted\ndocs_dir: docs\nplugins:\n  - mkdocstrings:\n      handlers:\n"
        f"        python:\n          paths: [{str(folder)!r}]\n"
        "          options: {docstring_style: google}\n"
    )
    return config


def _docs_check(config: Path, site: Path) -> subprocess.CompletedProcess:
    """``make docs-check`` (the strict build ``make test`` runs) on another site."""
    if shutil.which("make") is None:
        pytest.skip("no make on this machine")
    pytest.importorskip("mkdocstrings", reason="the docs extra")
    return subprocess.run(
        ["make", "--no-print-directory", "-C", str(REPO), "docs-check", f"VENV={sys.prefix}",
         f"DOCS_CONFIG={config}", f"DOCS_SITE={site}"],
        capture_output=True, text=True, timeout=600, env=_environment(),
    )  # fmt: skip


def test_the_docs_check_fails_on_a_planted_warning(tmp_path):
    """A warning fails ``make test``'s docs build: the check can fail (a ``--quiet`` build
    counted no warnings and passed for a release while ``make docs`` failed)."""
    (tmp_path / "bad").mkdir()
    done = _docs_check(_planted_site(tmp_path / "bad", "duration_s"), tmp_path / "bad-site")
    output = done.stdout + done.stderr
    assert done.returncode != 0, output
    assert "Parameter 'duration_s' does not appear in the function signature" in output
    assert re.search(r"Aborted with \d+ warnings? in strict mode", output), output


def test_the_docs_check_passes_the_same_site_without_the_fault(tmp_path):
    """The control of the planted warning: the same site, its docstring right, builds."""
    done = _docs_check(_planted_site(tmp_path, "time_s"), tmp_path / "site")
    assert done.returncode == 0, done.stdout + done.stderr
    assert (tmp_path / "site" / "index.html").read_text().count("distance_km") >= 1


def test_make_test_runs_the_docs_check_without_quiet():
    """``make test`` runs the target the planted warning fails, and no build hides warnings."""
    makefile = (REPO / "Makefile").read_text()
    recipe = re.search(r"^test:.*\n((?:\t.*\n)+)", makefile, re.M)
    assert recipe and "$(MAKE) --no-print-directory docs-check" in recipe.group(1)
    builds = [line for line in makefile.splitlines() if "mkdocs build" in line]
    assert builds and not [line for line in builds if "--quiet" in line or " -q" in line], builds
