"""Shared test configuration."""

from __future__ import annotations

import os

os.environ.setdefault("MPLBACKEND", "Agg")

try:  # training tests: one thread (default threads make small-MLP PPO 4-30x slower on 2 cores)
    import torch

    torch.set_num_threads(1)
except ImportError:  # pragma: no cover - the train extra is optional
    pass
