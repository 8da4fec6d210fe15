"""Tests of the ``train`` extra (Stable-Baselines3): skipped as one without it."""

import pytest

pytest.importorskip("stable_baselines3", reason="needs the train extra: pip install -e '.[train]'")
pytest.importorskip("sb3_contrib", reason="needs the train extra: pip install -e '.[train]'")
