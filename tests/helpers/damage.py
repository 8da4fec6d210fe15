"""Damaged copies of a model directory: what the tests of every client use to show that each
file a policy spec reads, flipped or cut anywhere, is one message line and exit status 2."""

from __future__ import annotations

import itertools
import shutil
from pathlib import Path

from ssa_marl.cli import main
from ssa_marl.experiments.training_runs import MANIFEST_FILE

_COPIES = itertools.count()


def damaged_copy(run: Path, root: Path, file: str, kind: str, offset: int, mask: int = 0xFF,
                 manifest: bool = True) -> Path:  # fmt: skip
    """A copy of the run directory ``run`` under ``root`` with ``file`` damaged: byte
    ``offset`` (clipped to the file) XORed with ``mask`` (``kind="flip"``), or the file cut to
    its first ``offset`` bytes (``kind="cut"``); without its ``SHA256SUMS`` unless
    ``manifest`` (a run written before 0.6)."""
    target = root / f"copy{next(_COPIES)}"
    shutil.copytree(run, target)
    if not manifest:
        (target / MANIFEST_FILE).unlink()
    path = target / file
    data = bytearray(path.read_bytes())
    offset = max(0, min(offset, len(data) - 1))
    if kind == "flip":
        data[offset] ^= mask
    elif kind == "cut":
        del data[offset:]
    else:
        raise ValueError(kind)
    path.write_bytes(bytes(data))
    return target


def offsets(size: int) -> list[int]:
    """Where the deterministic damages go in a file of ``size`` bytes: its first byte, the
    start of a safetensors header (byte 8), the middle and the last byte."""
    return sorted({0, min(8, size - 1), size // 2, size - 1})


def run_spec(capsys, scenario: list[str], spec: str, *flags: str) -> tuple[int, str, str]:
    """``ssa-marl run SCENARIO --policy SPEC`` in process: ``(status, stdout, stderr)``."""
    code = main(["run", *scenario, "--every", "0", "--policy", spec, *flags])
    out, err = capsys.readouterr()
    return code, out, err


def assert_one_line(code: int, out: str, err: str, names: str) -> None:
    """Exit status 2, nothing on stdout, and one line on stderr naming ``names``."""
    assert code == 2, (code, out, err)
    assert out == "" and "Traceback" not in err, err
    assert err.count("\n") == 1 and err.startswith("ssa-marl run: error: "), err
    assert names in err, err
