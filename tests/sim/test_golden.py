"""The dissertation scenarios' episodes are those stored before the refactors of the seams
(``tests/sim/golden.py``): decisions, events and counts exactly; time series, real-valued metrics
and observation sums within a tolerance that holds on any CPU.

Why a tolerance, and why this one. The stored values are bit-identical on the machine that
stored them, but numpy's elementary functions and reductions round differently in the last bit
on other CPUs (SIMD width, BLAS kernels), and these scenarios' filters diverge (R = 0 and the
dissertation's square root), which amplifies such round-off: on an AMD EPYC (AVX2) the largest
difference against the stored values is 2.3e-6 relative (a z-scored information gain of a
near-singular posterior; traces and observations differ by at most 1e-7). The compiled kernels,
which round differently in every operation, stay within 3.5e-5 (``test_a_rounding_of_every_
operation_stays_within_the_tolerance``). ``RTOL = 1e-4`` covers both with margin, while any
change of behaviour shows exactly: a different decision, mask, event or count fails at once,
and a change of a formula moves these values by far more than 1e-4. ``ATOL`` only absorbs
values at round-off level (a reward of 3e-29)."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest

from ssa_marl.physics import kernels
from tests.sim.golden import CASES, EXACT, PATH, record

RTOL = 1e-4
ATOL = 1e-12


@pytest.fixture(scope="module")
def stored() -> dict[str, np.ndarray]:
    with np.load(PATH) as data:
        return {k: data[k] for k in data.files}


def _compare(case: str, now: dict[str, np.ndarray], stored: dict[str, np.ndarray]) -> None:
    names = list(now.pop(f"{case}/metric_names")) + list(now.pop(f"{case}/count_names"))
    values = [*now.pop(f"{case}/metrics"), *now[f"{case}/count_values"]]
    metrics = dict(zip(names, values, strict=True))
    counts = dict(zip(stored[f"{case}/count_names"], stored[f"{case}/count_values"], strict=True))
    old = dict(zip(stored[f"{case}/metric_names"], stored[f"{case}/metrics"], strict=True))
    assert set(old) <= set(metrics)  # metrics may be added, never lost
    assert {k: metrics[k] for k in counts} == counts  # counts: exactly
    np.testing.assert_allclose([metrics[k] for k in old], list(old.values()), rtol=RTOL, atol=ATOL)
    exact = {f"{case}/{k}" for k in EXACT}
    for key, value in now.items():
        if key in exact:
            np.testing.assert_array_equal(value, stored[key], err_msg=key)
        elif key.endswith("_names"):
            continue
        else:
            np.testing.assert_allclose(value, stored[key], rtol=RTOL, atol=ATOL, err_msg=key)


@pytest.mark.parametrize("case", list(CASES))
def test_episode_matches_the_stored_one(case, stored):
    previous = kernels.set_kernel("numpy")  # the stored episodes are the numpy kernels'
    try:
        now = record(case)
    finally:
        kernels.set_kernel(previous)
    assert sorted(now) == sorted(k for k in stored if k.startswith(f"{case}/"))
    _compare(case, now, stored)


@pytest.mark.skipif(importlib.util.find_spec("numba") is None, reason="needs the fast extra")
@pytest.mark.parametrize("case", ["masking_greedy", "encoding_random_dissertation"])
def test_a_rounding_of_every_operation_stays_within_the_tolerance(case, stored):
    """The compiled kernels compute every step with other roundings (summation order, libm):
    a harder perturbation than another CPU's, and the same decisions within ``RTOL``."""
    previous = kernels.set_kernel("numba")
    try:
        now = record(case)
    finally:
        kernels.set_kernel(previous)
    _compare(case, now, stored)


def test_the_exact_arrays_are_decisions_not_values(stored):
    """The exactly compared arrays hold integers and flags, never a real value."""
    for case in CASES:
        for name in EXACT:
            assert stored[f"{case}/{name}"].dtype.kind in "biu", (case, name)
        assert stored[f"{case}/actions"].shape[1] == (1 if "encoding" in case else 3)
