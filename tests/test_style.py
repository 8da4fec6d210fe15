"""The style checks: ``make lint``, ``make test``'s lines and the pre-commit hooks run the same
tools at the same versions, and the spelling check can fail (a planted misspelling is caught,
the project's domain words are not)."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def _pins(text: str) -> dict[str, str]:
    return dict(re.findall(r"\b(ruff|codespell)==([0-9.]+)", text))


def test_lint_pre_commit_and_the_dev_extra_pin_the_same_tools():
    dev = _pins((REPO / "pyproject.toml").read_text())
    assert set(dev) == {"ruff", "codespell"}
    makefile = (REPO / "Makefile").read_text()
    lint_tools = re.search(r"^LINT_TOOLS := (.*)$", makefile, re.M)
    assert lint_tools and _pins(lint_tools.group(1)) == dev
    assert _pins((REPO / ".pre-commit-config.yaml").read_text()) == dev


def _codespell() -> str:
    found = shutil.which("codespell", path=str(Path(sys.executable).parent))
    if found is None:
        pytest.skip("codespell is in the dev extra")
    return found


def test_the_spelling_check_catches_a_planted_misspelling_and_spares_domain_words(tmp_path):
    """Run with the project's configuration (``[tool.codespell]``) on a copy beside it."""
    (tmp_path / "pyproject.toml").write_text((REPO / "pyproject.toml").read_text())
    good = tmp_path / "good.py"
    good.write_text('"""The NEES of a filter, and F_fo, the failed-observation fraction."""\n')
    bad = tmp_path / "bad.py"
    bad.write_text('"""The recieved measurement."""\n')  # codespell:ignore
    for path, code in ((good, 0), (bad, 65)):  # 65: codespell found misspellings
        done = subprocess.run(
            [_codespell(), path.name], cwd=tmp_path, capture_output=True, text=True, timeout=60
        )
        assert done.returncode == code, done.stdout + done.stderr
    assert "recieved ==> received" in done.stdout  # codespell:ignore
