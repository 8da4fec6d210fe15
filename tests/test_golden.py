"""The dissertation scenarios' episodes are those stored before the refactors of the seams
(``tests/golden.py``): time series, metrics and observations of greedy, random and coordinated
greedy in both filter modes. Bit-identical on the machine that stored them; the tolerance only
absorbs CPUs whose numpy SIMD paths round elementary functions differently."""

from __future__ import annotations

import numpy as np
import pytest

from ssa_marl.physics import kernels
from tests.golden import CASES, PATH, record


@pytest.fixture(autouse=True)
def numpy_kernels():
    """The stored episodes are the numpy kernels' (``SSA_MARL_KERNEL=numba`` runs differ by
    round-off, which the dissertation's R = 0 filter amplifies)."""
    previous = kernels.set_kernel("numpy")
    yield
    kernels.set_kernel(previous)


@pytest.fixture(scope="module")
def stored() -> dict[str, np.ndarray]:
    with np.load(PATH) as data:
        return {k: data[k] for k in data.files}


@pytest.mark.parametrize("case", list(CASES))
def test_episode_matches_the_stored_one(case, stored):
    now = record(case)
    assert sorted(now) == sorted(k for k in stored if k.startswith(f"{case}/"))
    names = list(now.pop(f"{case}/metric_names"))
    metrics = dict(zip(names, now.pop(f"{case}/metrics"), strict=True))
    old = dict(zip(stored[f"{case}/metric_names"], stored[f"{case}/metrics"], strict=True))
    assert set(old) <= set(metrics)  # metrics may be added, never lost
    np.testing.assert_allclose([metrics[k] for k in old], list(old.values()), rtol=1e-9,
                               atol=1e-12)  # fmt: skip
    for key, value in now.items():
        np.testing.assert_allclose(value, stored[key], rtol=1e-9, atol=1e-12, err_msg=key)
