"""Shared test configuration."""

from __future__ import annotations

import os

os.environ.setdefault("MPLBACKEND", "Agg")

try:  # training tests: one thread (default threads make small-MLP PPO 4-30x slower on 2 cores)
    import torch

    torch.set_num_threads(1)
except ImportError:  # pragma: no cover - the train extra is optional
    pass


SLOW = ("training", "rllib", "benchmarl", "test_release.py", "test_ray.py", "test_latest.py")
"""The tests marked ``slow`` (``make test-fast`` skips them, ``make test`` runs all): training
(the Stable-Baselines3, RLlib and BenchMARL folders), Ray, the newest torchrl's own suite, and
the wheel installed outside the checkout."""


def pytest_collection_modifyitems(config, items):
    """Mark the tests of :data:`SLOW` ``slow``."""
    import pytest

    tests = os.path.dirname(__file__)
    for item in items:
        parts = os.path.relpath(str(item.path), tests).split(os.sep)
        if any(part in SLOW for part in parts):
            item.add_marker(pytest.mark.slow)
