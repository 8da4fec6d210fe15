"""The TorchRL tests again with the newest TorchRL: ``make test`` installs the TorchRL that
BenchMARL accepts (< 0.12) into the venv and the newest beside it (``.venv/torchrl-latest``, put
first on the path here), so the torchrl extra is tested with both."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[2]
LATEST = Path(sys.prefix) / "torchrl-latest"


@pytest.mark.skipif(not LATEST.is_dir(), reason=f"no {LATEST} (make test installs it)")
def test_the_torchrl_tests_pass_with_the_newest_torchrl():
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(LATEST), str(ROOT)])}
    version = subprocess.run(
        [sys.executable, "-c", "import torchrl; print(torchrl.__version__)"],
        env=env, capture_output=True, text=True, check=True,
    ).stdout.strip()  # fmt: skip
    import torchrl

    assert version != torchrl.__version__, "the newest TorchRL is the venv's: nothing to test"
    here = Path(__file__).parent
    tests = [str(p) for p in sorted(here.glob("test_*.py")) if p.name != Path(__file__).name]
    run = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *tests],
        env=env, cwd=ROOT, capture_output=True, text=True,
    )  # fmt: skip
    assert run.returncode == 0, f"torchrl {version}:\n{run.stdout[-4000:]}\n{run.stderr[-2000:]}"
