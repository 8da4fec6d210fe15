"""Batched worlds: episode e of a batch is bit for bit the single world of its seed, for every
measurement model, propagator and Earth model; stacking, taking and errors."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ssa_marl.estimation.ukf import _STATE_ARRAYS as BANK_ARRAYS
from ssa_marl.scenario import load_scenario
from ssa_marl.sim.batch import WorldBatch, initial_batch, stack, transition_batch
from ssa_marl.sim.state import StepEvents, WorldState
from ssa_marl.sim.world import initial_world, transition

CASES = {
    "full state, two-body (masking corrected)": ("action_masking_study_corrected",
                                                 {"targets.count": 12}),
    "dissertation square root, Ch. 3 measurement rule": (
        "action_masking_study",
        {"targets.count": 12, "filter.square_root": "dissertation",
         "sensors.measurement_requires_visibility": False}),
    "radar + optical (mixed network)": ("mixed_sensor_network", {"targets.count": 10}),
    "J2 truth with process noise, J2 filter": (
        "action_masking_study_corrected",
        {"targets.count": 10, "truth.propagator": "j2", "filter.dynamics": "j2",
         "truth.process_noise": True}),
    "SGP4 truth, WGS84, radar and optical (TLE catalogue)": ("tle_catalogue_study",
                                                             {"targets.count": 8}),
    "custody, closed-loop forecasts (encoding corrected)": (
        "environment_encoding_study_corrected",
        {"targets.count": 6, "forecast": "closed_loop"}),
    "slew: a slow site, a settling site, one that turns at once": (
        "mixed_sensor_network",
        {"targets.count": 10, "sensors.sites[0].slew_rate_deg_s": 0.3,
         "sensors.sites[1].slew_rate_deg_s": 1.0, "sensors.sites[1].settle_s": 30.0}),
}  # fmt: skip
SEEDS = (11, 12, 13)


def same_state(a: WorldState, b: WorldState) -> None:
    for field in dataclasses.fields(WorldState):
        x, y = getattr(a, field.name), getattr(b, field.name)
        if field.name == "config":
            assert (x.truth_ephemeris is None) == (y.truth_ephemeris is None)
            if x.truth_ephemeris is not None:
                assert np.array_equal(x.truth_ephemeris, y.truth_ephemeris)
        elif field.name == "bank":
            for name in BANK_ARRAYS:  # every array of the bank's state
                assert np.array_equal(getattr(x, name), getattr(y, name)), name
        else:
            assert np.array_equal(x, y), field.name


def same_events(batch_events: StepEvents, e: int, n: int, single: StepEvents) -> None:
    rows = slice(e * n, (e + 1) * n)
    for field in dataclasses.fields(StepEvents):
        x, y = getattr(batch_events, field.name), getattr(single, field.name)
        if field.name in ("step", "time_s"):
            assert x == y
        elif field.name in ("assignment", "active", "failed", "duplicate", "slewing"):
            assert np.array_equal(x[e], y), field.name
        elif field.name == "degenerate_propagations":
            assert x[e] == y
        else:
            assert np.array_equal(x[rows], y), field.name


@pytest.mark.parametrize("case", list(CASES))
def test_each_episode_of_a_batch_is_its_single_world_bit_for_bit(case):
    name, overrides = CASES[case]
    scenario = load_scenario(name, {**overrides, "horizon_steps": 15})
    singles = [initial_world(scenario, np.random.default_rng(s)) for s in SEEDS]
    single_rngs = [np.random.default_rng(s) for s in SEEDS]
    for rng, world in zip(single_rngs, singles, strict=True):  # the same draws as the sampler
        assert world.step == 0
        initial_world(scenario, rng)
    batch_rngs = [np.random.default_rng(s) for s in SEEDS]
    batch = initial_batch(scenario, batch_rngs)
    n, m = batch.num_targets, scenario.num_sensors
    chooser = np.random.default_rng(0)
    for e, world in enumerate(singles):
        same_state(batch.episode(e), world)
    while not batch.done:
        # tasks the estimated-visible targets mostly, with duplicates and failures
        a = np.stack([
            np.where(chooser.random(m) < 0.8,
                     np.argmax(w.est_visibility + chooser.random((n, m)) * 0.1, axis=0) + 1,
                     chooser.integers(0, n + 1, m))
            for w in singles
        ])  # fmt: skip
        batch, events = transition_batch(batch, a, batch_rngs)
        stepped = [transition(w, a[e], rng) for e, (w, rng) in
                   enumerate(zip(singles, single_rngs, strict=True))]  # fmt: skip
        singles = [w for w, _ in stepped]
        for e, (world, single_events) in enumerate(stepped):
            same_state(batch.episode(e), world)
            same_events(events, e, n, single_events)
    assert sum(int(w.measurements.sum()) for w in singles) > 0


def test_take_and_stack_reorder_episodes_and_refuse_other_steps():
    scenario = load_scenario("action_masking_study_corrected", {"targets.count": 5})
    batch = initial_batch(scenario, [np.random.default_rng(s) for s in SEEDS])
    swapped = stack([batch.take([2]), batch.take([0, 1])])
    assert isinstance(swapped, WorldBatch) and swapped.episodes == 3
    same_state(swapped.episode(0), batch.episode(2))
    same_state(swapped.episode(2), batch.episode(1))
    moved, _ = transition_batch(batch.take([0]), np.zeros((1, 3), int), [np.random.default_rng(0)])
    with pytest.raises(ValueError, match="different steps"):
        stack([moved, batch])


def test_bad_assignments_name_the_episode_and_sensor():
    scenario = load_scenario("action_masking_study_corrected", {"targets.count": 5})
    rngs = [np.random.default_rng(s) for s in SEEDS]
    batch = initial_batch(scenario, rngs)
    with pytest.raises(
        ValueError, match=r"episode 1: sensor_2: action must be an integer in 0\.\.5 .* got 6"
    ):
        transition_batch(batch, np.array([[0, 0, 0], [0, 0, 6], [0, 0, 0]]), rngs)
    with pytest.raises(ValueError, match=r"must have shape \(3, 3\)"):
        transition_batch(batch, np.zeros((2, 3), int), rngs)
    with pytest.raises(ValueError, match="one random generator per episode"):
        transition_batch(batch, np.zeros((3, 3), int), rngs[:2])
