"""Every episode metric against a hand-computed episode (Sec. 3.9, 5.9)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from ssa_marl.experiments.metrics import METRICS, EpisodeRecorder, custody_threshold_time
from ssa_marl.sim.state import StepEvents

N, M = 3, 2


def fake_world(trace, custody, fallbacks=0, slew=None):
    bank = SimpleNamespace(
        sqrt_fallbacks=np.array([fallbacks, 0, 0]),
        psd_repairs=np.array([0, 1, 0]),
        reinitialisations=np.zeros(3, int),
        rejected_updates=np.zeros(3, int),
    )
    return SimpleNamespace(
        trace_pos_km2=np.asarray(trace, float),
        custody=np.asarray(custody, bool),
        num_targets=N,
        bank=bank,
        config=SimpleNamespace(slew=slew),
    )


def events(assignment, failed, duplicate, measured, slewing=(False, False)):
    a = np.asarray(assignment)
    z = np.zeros((N, M))
    return StepEvents(
        step=0,
        time_s=0.0,
        assignment=a,
        active=a > 0,
        failed=np.asarray(failed),
        duplicate=np.asarray(duplicate),
        slewing=np.asarray(slewing),
        measured=np.asarray(measured, bool),
        est_visibility=z,
        true_visibility=z,
        prior_covariance=np.zeros((N, 6, 6)),
        posterior_covariance=np.zeros((N, 6, 6)),
        information_gain_nats=np.zeros(N),
        degenerate_propagations=0,
    )


def mask(*columns):
    """Mask [(N+1), M] from the allowed action lists of each sensor."""
    out = np.zeros((N + 1, M), bool)
    for m, allowed in enumerate(columns):
        out[list(allowed), m] = True
    return out


@pytest.fixture
def episode():
    """Four steps, hand-designed.

    step 1: mask s0 {0,1,2}, s1 {0};       actions [1, 0]; s0 measures target 0
    step 2: mask s0 {0,3},   s1 {0,3};     actions [3, 3]; s0 fails, s1 duplicates (measures 2)
    step 3: mask s0 {0},     s1 {0,1};     actions [0, 0]; s1 wastes an opportunity
    step 4: mask s0 {0,2},   s1 {0,2,3};   actions [2, 1]; s1's target 0 was masked (invalid)
            and s1 is still slewing to it
    """
    rec = EpisodeRecorder(custody_tracked=True)
    rec.start(fake_world([10, 20, 30], [1, 1, 1], slew="limits"))
    steps = [
        (
            mask([0, 1, 2], [0]),
            events([1, 0], [False, False], [False, False], [1, 0, 0]),
            [False, False],
            fake_world([5, 25, 40], [1, 1, 1]),
            1.0,
        ),
        (
            mask([0, 3], [0, 3]),
            events([3, 3], [True, False], [False, True], [0, 0, 1]),
            [False, False],
            fake_world([9, 30, 8], [1, 1, 0]),
            0.5,
        ),
        (
            mask([0], [0, 1]),
            events([0, 0], [False, False], [False, False], [0, 0, 0]),
            [False, False],
            fake_world([14, 35, 12], [1, 0, 0]),
            -0.25,
        ),
        (
            mask([0, 2], [0, 2, 3]),
            events([2, 1], [False, False], [False, False], [0, 1, 0], [False, True]),
            [False, True],
            fake_world([19, 7, 16], [1, 0, 0], fallbacks=4),
            2.0,
        ),
    ]
    for args in steps:
        rec.record(*[np.asarray(a) if isinstance(a, list) else a for a in args])
    return rec


def test_hand_computed_episode(episode):
    got = episode.metrics()
    assert set(got) == set(METRICS)
    expected = {
        "mean_trace_pos_final_km2": (19 + 7 + 16) / 3,  # Eq. 3.4 at T
        "median_trace_pos_final_km2": 16.0,
        "mean_trace_pos_avg_km2": np.mean([20, 70 / 3, 47 / 3, 61 / 3, 14]),
        "median_trace_pos_avg_km2": np.mean([20, 25, 9, 14, 16]),
        "null_action_fraction": 3 / 8,  # Eq. 3.14: s1 step 1, both at step 3
        "invalid_action_fraction": 1 / 8,  # Eq. 3.15
        "nontrivial_opportunities": 6,  # Eq. 3.16: s0 at steps 1, 2, 4; s1 at steps 2, 3, 4
        "nontrivial_opportunity_fraction": 6 / 8,  # Eq. 5.31
        "wasted_opportunity_fraction": 1 / 6,  # Eq. 3.17: s1 at step 3
        "failed_observation_fraction": 1 / 5,  # Eq. 5.30: 5 attempts, 1 failed
        "custody_fraction_final": 1 / 3,  # Eq. 5.26
        "t_custody_0_9": 2,  # Eq. 5.33: C = [1, 1, 2/3, 1/3, 1/3] first <= 0.9 at t = 2
        "t_custody_0_7": 2,
        "return": 3.25,  # Eq. 5.25
        "duplicate_tasking_fraction": 1 / 5,
        "slewing": 1,  # s1 at step 4
        "slewing_fraction": 1 / 5,
        "unique_targets_measured": 3,
        "measurements": 3,
        "sqrt_fallbacks": 4,
        "psd_repairs": 1,
        "reinitialisations": 0,
        "rejected_updates": 0,
        "steps": 4,
    }
    for key, value in expected.items():
        assert got[key] == pytest.approx(value), key


def test_timeseries(episode):
    series = episode.timeseries()
    np.testing.assert_array_equal(series["step"], np.arange(5))
    np.testing.assert_allclose(series["mean_trace_pos_km2"], [20, 70 / 3, 47 / 3, 61 / 3, 14])
    np.testing.assert_allclose(series["custody_fraction"], [1, 1, 2 / 3, 1 / 3, 1 / 3])
    np.testing.assert_allclose(series["reward"], [1.0, 0.5, -0.25, 2.0])


def test_undefined_metrics_are_none():
    rec = EpisodeRecorder(custody_tracked=False)
    rec.start(fake_world([1, 1, 1], [1, 1, 1]))
    rec.record(
        mask([0], [0]),
        events([0, 0], [False] * 2, [False] * 2, [0, 0, 0]),
        np.zeros(2, bool),
        fake_world([2, 2, 2], [1, 1, 1]),
        0.0,
    )
    got = rec.metrics()
    for key in (
        "wasted_opportunity_fraction",
        "failed_observation_fraction",
        "duplicate_tasking_fraction",
        "slewing",  # no site has slew limits
        "slewing_fraction",
        "custody_fraction_final",
        "t_custody_0_9",
        "t_custody_0_7",
    ):
        assert got[key] is None, key
    assert got["nontrivial_opportunities"] == 0 and got["null_action_fraction"] == 1.0


def test_custody_threshold_time():
    assert custody_threshold_time(np.array([1.0, 0.95, 0.92, 0.85]), 0.9) == 3
    assert custody_threshold_time(np.array([1.0, 0.95, 0.91]), 0.9) is None  # never reached
    assert custody_threshold_time(np.array([1.0, 0.9, 0.9, 0.5]), 0.9) == 1  # first minimiser
    assert custody_threshold_time(np.array([1.0, 0.6]), 0.7) == 1
