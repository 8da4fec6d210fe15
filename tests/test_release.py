"""A release a user can install: ``python -m build`` makes a wheel and an sdist; the wheel,
installed into a fresh virtual environment outside the checkout, runs ``ssa-marl compare`` on a
bundled scenario with a bundled zoo model, and its package data and the 0.4 ``policies`` import
path are in it.

The fresh environment gets the wheel alone (``--no-deps``); its dependencies are those of the
test's own environment, seen through a ``.pth`` file (installing torch and the rest again would
take minutes and gigabytes, and what is tested here is the package, not pip's resolver). The
checkout is never on its path: the commands run in a scratch directory, and the test checks
that ``ssa_marl`` is imported from the new environment."""

from __future__ import annotations

import importlib.util
import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

import ssa_marl

REPO = Path(__file__).resolve().parents[1]

pytestmark = [
    pytest.mark.skipif(importlib.util.find_spec("build") is None, reason="needs build (dev)"),
    pytest.mark.xdist_group("release"),
]


def _source_tree(root: Path) -> Path:
    """A copy of the checkout's files (tracked, and new ones git does not ignore), links kept
    as links: the build writes its ``build/`` and ``*.egg-info`` there, not in the checkout."""
    listed = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard"],
                            cwd=REPO, capture_output=True, text=True, check=True)  # fmt: skip
    for name in listed.stdout.splitlines():
        source, target = REPO / name, root / name
        if not source.exists() and not source.is_symlink():
            continue  # deleted in the working tree
        target.parent.mkdir(parents=True, exist_ok=True)
        if source.is_symlink():
            target.symlink_to(os.readlink(source))
        else:
            shutil.copy2(source, target)
    return root


@pytest.fixture(scope="module")
def dist(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("dist")
    source = _source_tree(tmp_path_factory.mktemp("source"))
    subprocess.run([sys.executable, "-m", "build", "--no-isolation", "--wheel", "--sdist",
                    "--outdir", str(out), str(source)], check=True, capture_output=True,
                   timeout=600)  # fmt: skip
    return out


def test_the_wheel_and_the_sdist_are_built_with_the_package_data(dist):
    (wheel,) = dist.glob(f"ssa_marl-{ssa_marl.__version__}-*.whl")
    assert len(list(dist.glob(f"ssa_marl-{ssa_marl.__version__}.tar.gz"))) == 1
    names = set(zipfile.ZipFile(wheel).namelist())
    for needed in ("ssa_marl/py.typed", "ssa_marl/scenario/scenarios/action_masking_study.yaml",
                   "ssa_marl/scenario/scenarios/data/sgp4_verification_2006.tle",
                   "ssa_marl/scenario/sweeps/tiny.yaml",
                   "ssa_marl/training/zoo/encoding10_ts/policy.safetensors",
                   "ssa_marl/training/zoo/encoding10_ts/train.yaml",
                   "ssa_marl/torchrl/conf/task/ssa_marl/action_masking_study_corrected.yaml",
                   "policies/__init__.py"):  # fmt: skip
        assert needed in names, needed
    assert not any(n.startswith(("tests/", "docs/", "benchmarks/")) for n in names)


@pytest.fixture(scope="module")
def venv(dist, tmp_path_factory) -> Path:
    pytest.importorskip("sb3_contrib")  # the zoo model needs the train extra
    root = tmp_path_factory.mktemp("venv")
    subprocess.run([sys._base_executable, "-m", "venv", str(root)], check=True, timeout=300)
    site = next(root.glob("lib/python*/site-packages"))
    (site / "ssa_marl_test_dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    (wheel,) = dist.glob("*.whl")
    subprocess.run([str(root / "bin" / "python"), "-m", "pip", "install", "--no-deps",
                    "--no-index", "--quiet", str(wheel)], check=True, timeout=300)  # fmt: skip
    return root


def test_the_installed_wheel_compares_a_zoo_model_outside_the_checkout(venv, tmp_path):
    python = venv / "bin" / "python"
    where = subprocess.run([str(python), "-c", "import ssa_marl; print(ssa_marl.__file__)"],
                           cwd=tmp_path, capture_output=True, text=True, check=True)  # fmt: skip
    assert Path(where.stdout.strip()).is_relative_to(venv), where.stdout
    out = tmp_path / "run"
    done = subprocess.run(
        [str(venv / "bin" / "ssa-marl"), "compare", "environment_encoding_study_corrected",
         "--policies", "sb3:zoo/encoding10_ts,greedy", "--scheme", "decentralised",
         "--episodes", "1", "--set", "horizon_steps=5", "--quiet", "--out", str(out)],
        cwd=tmp_path, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]
    assert "ran 2 episodes" in done.stdout
    assert "sb3:zoo/encoding10_ts" in (out / "report.md").read_text()


def test_the_0_4_policies_package_imports_from_the_installed_wheel(venv, tmp_path):
    code = "import policies; print(policies.make_policy('greedy').name, policies.__name__)"
    done = subprocess.run([str(venv / "bin" / "python"), "-c", code], cwd=tmp_path,
                          capture_output=True, text=True, timeout=120)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["greedy", "ssa_marl.policies"]
    assert "policies is deprecated" in done.stderr
