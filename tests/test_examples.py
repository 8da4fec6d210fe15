"""The example scripts run end to end on tiny budgets (the `train` extra)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("sb3_contrib")

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def load(name: str):
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


def test_cleanrl_style_ppo_on_the_parallel_env():
    example = load("cleanrl_ppo")
    args = example.Args(targets=6, horizon=40, total_steps=256, rollout_steps=128, update_epochs=1)
    result = example.main(args)
    assert result["episodes"] == 6  # 256 steps of 40-step episodes


@pytest.mark.parametrize("scheme", ["centralised", "decentralised"])
def test_maskable_ppo_example(scheme):
    final = load("maskable_ppo").main(scheme, steps=300, targets=6)
    assert np.isfinite(final) and final > 0
