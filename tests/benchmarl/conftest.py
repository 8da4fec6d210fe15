"""Tests of the ``benchmarl`` extra (BenchMARL on our tasks): skipped as one without it."""

import pytest

pytest.importorskip("benchmarl", reason="needs the benchmarl extra: pip install -e '.[benchmarl]'")

import torch

torch.set_num_threads(1)
