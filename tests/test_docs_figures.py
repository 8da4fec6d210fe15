"""Figures of the docs that a script computes, held to the script that makes them.

The filter-consistency table of ``docs/performance.md`` is the output of
``benchmarks/filter_consistency.py``: its rows are the script's configurations, in order, and
each row re-run by the script agrees with the docs within 0.2 % (the printed digits and another
CPU's round-off). The suite re-runs the rows in :data:`IN_THE_SUITE`; ``make
check-docs-figures`` (``SSA_MARL_DOCS_FIGURES=all``) re-runs every row. A row the docs say is
round-off (:data:`ROUND_OFF`) is held only to what they say reproduces.
"""

from __future__ import annotations

import importlib.util
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SCRIPT = REPO / "benchmarks" / "filter_consistency.py"
DOC = REPO / "docs" / "performance.md"
IN_THE_SUITE = ("corrected", "action_masking_study (dissertation P0, Q, R = 0)")
ROUND_OFF = ("action_masking_study (dissertation P0, Q, R = 0)",)
RELATIVE = 2e-3


def _configurations() -> list[str]:
    spec = importlib.util.spec_from_file_location("filter_consistency", SCRIPT)
    assert spec and spec.loader
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return list(module.CONFIGURATIONS)


def _rows(text: str) -> dict[str, list[str]]:
    """``{configuration: cells}`` of a Markdown table (backticks and the header dropped)."""
    rows = {}
    for line in text.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if line.startswith("|") and cells[0] not in ("configuration", "---"):
            rows[cells[0].replace("`", "")] = cells[1:]
    return rows


def _docs_table() -> dict[str, list[str]]:
    section = DOC.read_text().split("## Filter consistency", 1)[1].split("\n## ", 1)[0]
    table = re.search(r"^\| configuration .*?(?=\n\n)", section, re.S | re.M)
    assert table, "docs/performance.md: no filter-consistency table"
    return _rows(table.group(0))


def _number(cell: str) -> float:
    return float(cell.replace("%", "").strip())


def test_the_table_has_the_script_s_rows_in_its_order():
    assert list(_docs_table()) == _configurations()


@pytest.mark.parametrize("label", _configurations())
def test_a_row_of_the_docs_is_what_the_script_computes(label):
    if label not in IN_THE_SUITE and os.environ.get("SSA_MARL_DOCS_FIGURES") != "all":
        pytest.skip("re-run by make check-docs-figures (the suite re-runs two rows)")
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    done = subprocess.run([sys.executable, str(SCRIPT), "--only", label], capture_output=True,
                          text=True, timeout=600, env=env)  # fmt: skip
    assert done.returncode == 0, done.stderr
    ours, theirs = _rows(done.stdout)[label], _docs_table()[label]
    anees, median, inside, singular = (_number(c) for c in ours)
    if label in ROUND_OFF:  # what the docs say reproduces: the singular fraction, ANEES >> 6
        assert singular == pytest.approx(_number(theirs[3]), abs=0.5)
        assert anees > 20.0 and median > 6.0
        return
    for value, documented in zip((anees, median), theirs[:2], strict=True):
        assert value == pytest.approx(_number(documented), rel=RELATIVE), (label, ours, theirs)
    assert inside == pytest.approx(_number(theirs[2]), abs=1.0)  # whole percentage points
    assert singular == pytest.approx(_number(theirs[3]), abs=0.1)
