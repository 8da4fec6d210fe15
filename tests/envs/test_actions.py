"""One rule for actions: the world, the parallel env, the centralised tasker and the batched
copies accept the same values and refuse the same values with the same message."""

from __future__ import annotations

import numpy as np
import pytest

import ssa_marl
from ssa_marl.envs import BatchedTaskers, CentralisedTasker
from ssa_marl.errors import ActionError
from ssa_marl.sim import initial_world, transition

SCENARIO = ("action_masking_study_corrected", {"targets.count": 6, "masks.enforce": False})
N = 6
REFUSED = [1.5, np.float64(2.5), True, np.bool_(False), -1, N + 1, np.int64(N + 1), "3", None,
           float("nan"), [1]]  # fmt: skip
ACCEPTED = [2, 2.0, np.int32(2), np.int64(2), np.float32(2.0), np.array(2), np.uint8(2)]


def _message(value) -> str:
    shown = value.item() if isinstance(value, np.generic) else value
    return f"action must be an integer in 0..{N} (0 = null, n + 1 = target n), got {shown!r}"


def _entry_points():
    penv = ssa_marl.parallel_env(SCENARIO[0], overrides=SCENARIO[1])
    tasker = CentralisedTasker(ssa_marl.parallel_env(SCENARIO[0], overrides=SCENARIO[1]))
    engine = BatchedTaskers(SCENARIO[0], 2, SCENARIO[1])
    world = initial_world(ssa_marl.load_scenario(*SCENARIO), np.random.default_rng(0))

    def parallel(value):
        penv.reset(seed=0)
        return penv.step({"sensor_0": 0, "sensor_1": value, "sensor_2": 0})

    def central(value):
        tasker.reset(seed=0)
        return tasker.step([0, value, 0])

    def batched(value):
        engine.reset([0, 1])
        return engine.step([[0, 0, 0], [0, value, 0]])

    def sim(value):
        return transition(world, [0, value, 0], np.random.default_rng(0))

    return {"parallel": (parallel, ""), "tasker": (central, ""), "batched": (batched, "copy 1: "),
            "world": (sim, "")}  # fmt: skip


ENTRY_POINTS = _entry_points()


@pytest.mark.parametrize("where", list(ENTRY_POINTS))
@pytest.mark.parametrize("value", REFUSED, ids=repr)
def test_every_entry_point_refuses_a_bad_action_in_the_same_words(where, value):
    step, lead = ENTRY_POINTS[where]
    with pytest.raises(ActionError) as info:
        step(value)
    assert str(info.value) == f"{lead}sensor_1: {_message(value)}"


@pytest.mark.parametrize("where", list(ENTRY_POINTS))
@pytest.mark.parametrize("value", ACCEPTED, ids=repr)
def test_every_entry_point_takes_an_integral_action(where, value):
    step, _ = ENTRY_POINTS[where]
    step(value)  # no error


def test_an_array_of_floats_is_judged_by_its_values():
    world = initial_world(ssa_marl.load_scenario(*SCENARIO), np.random.default_rng(0))
    transition(world, np.array([0.0, 2.0, 6.0]), np.random.default_rng(0))
    with pytest.raises(ActionError, match=r"^sensor_2: .* got 6\.5$"):
        transition(world, np.array([0.0, 2.0, 6.5]), np.random.default_rng(0))
