"""Tests of the ``ray`` extra's RLlib client: skipped as one without it."""

import pytest

pytest.importorskip("ray", reason="needs the ray extra: pip install -e '.[ray]'")
pytest.importorskip("torch", reason="needs torch (the train extra)")
