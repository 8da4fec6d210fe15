"""Tests of the TorchRL route (the ``torchrl`` extra): skipped as one without it."""

import pytest

pytest.importorskip("torchrl", reason="needs the torchrl extra: pip install -e '.[torchrl]'")

import torch

torch.set_num_threads(1)
