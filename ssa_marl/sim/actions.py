"""The one rule for actions, for the world, a batch of episodes and every environment: an
action is an integer in ``0..N`` (0 the null action, ``n + 1`` target ``n``); a float of
integral value is taken as that integer, a bool never is. One message, naming the sensor.
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np

from ssa_marl.errors import ActionError
from ssa_marl.types import agent_name


def action_problem(value: Any, num_targets: int) -> str | None:
    """What is wrong with one sensor's action, if anything.

    An action is an integer (a Python or numpy integer, or a float with an integral value;
    never a bool) in ``0..num_targets``: 0 the null action, ``n + 1`` target ``n``.

    Args:
        value: the action as given.
        num_targets: ``N``.

    Returns:
        ``None`` for a valid action, else the message saying what is wrong (without the
        sensor's name, which :func:`validate_assignment` adds).

    Example:
        >>> action_problem(3, 5) is None, action_problem(2.0, 5) is None
        (True, True)
        >>> action_problem(True, 5)
        'action must be an integer in 0..5 (0 = null, n + 1 = target n), got True'
    """
    if type(value) is int:  # the common case, checked cheaply
        ok = 0 <= value <= num_targets
    else:
        arr = np.asarray(value)
        ok = (
            arr.shape == ()
            and not isinstance(value, (bool, np.bool_))
            and (
                np.issubdtype(arr.dtype, np.integer)
                or (arr.dtype.kind == "f" and bool(np.isfinite(arr)) and float(arr) == int(arr))
            )
            and 0 <= int(arr) <= num_targets
        )
    if ok:
        return None
    return (
        f"action must be an integer in 0..{num_targets} (0 = null, n + 1 = target n), got {value!r}"
    )


def validate_assignment(
    assignment: Any, num_sensors: int, num_targets: int, episodes: int | None = None,
    lead: str = "episode",
) -> np.ndarray:  # fmt: skip
    """The one rule for actions, for the world, a batch and every environment.

    Args:
        assignment: ``[M]`` actions, one per sensor (``[E, M]`` given ``episodes``); 0 is the
            null action, ``n + 1`` target ``n``.
        num_sensors: ``M``.
        num_targets: ``N``.
        episodes: ``E`` for a batch, else ``None``.
        lead: what the message calls an entry of the batch axis (``"copy"`` for a vector env).

    Returns:
        An int64 copy of ``assignment``.

    Raises:
        ActionError: a wrong shape, or an entry that is not an integer in ``0..N`` (see
            :func:`action_problem`); the message names the sensor (``sensor_1``, or
            ``episode 2: sensor_1``).

    Example:
        >>> validate_assignment([0, 2.0, 12], 3, 12).tolist()
        [0, 2, 12]
        >>> validate_assignment([0, 13, 0], 3, 12)
        Traceback (most recent call last):
        ...
        ssa_marl.errors.ActionError: sensor_1: action must be an integer in 0..12 ... got 13
    """
    shape = (num_sensors,) if episodes is None else (episodes, num_sensors)
    if (  # the parallel env's common case: M Python ints in range, checked cheaply
        episodes is None
        and isinstance(assignment, list)
        and len(assignment) == num_sensors
        and all(type(v) is int and 0 <= v <= num_targets for v in assignment)
    ):
        return np.array(assignment, dtype=np.int64)
    # A list keeps its items as they are (numpy would turn [0, True] into [0, 1]).
    a = np.asarray(assignment, dtype=object if isinstance(assignment, list) else None)
    if a.shape != shape:
        raise ActionError(
            f"actions must have shape {shape} (one per sensor"
            f"{'' if episodes is None else f' of each {lead}'}), got {a.shape}"
        )
    if a.dtype.kind in "iu" and a.size and a.min() >= 0 and a.max() <= num_targets:
        return a.astype(np.int64)  # the common case: one vectorised check
    for index in np.ndindex(shape):
        value = a[index]
        problem = action_problem(
            value.item() if isinstance(value, np.generic) else value, num_targets
        )
        if problem is not None:
            where = agent_name(index[-1])
            if episodes is not None:
                where = f"{lead} {index[0]}: {where}"
            raise ActionError(f"{where}: {problem}")
    return a.astype(np.int64)


def duplicate_taskings(joint: np.ndarray) -> np.ndarray:
    """Which taskings repeat a lower-numbered sensor's target (the null action never does).

    Args:
        joint: ``[E, M]`` joint actions (``0`` the null action, ``n + 1`` target ``n``).

    Returns:
        ``[E, M]`` bool: sensor ``m`` tasks a target that a sensor ``k < m`` tasked too.

    Example:
        >>> duplicate_taskings(np.array([[1, 1, 0, 0], [2, 3, 2, 3]])).astype(int).tolist()
        [[0, 1, 0, 0], [0, 0, 1, 1]]
    """
    joint = np.asarray(joint)
    same = joint[:, :, None] == joint[:, None, :]  # [E, m, k]
    return (joint > 0) & (same & _earlier(joint.shape[1])).any(axis=2)


@functools.cache
def _earlier(num_sensors: int) -> np.ndarray:
    """``[m, k]``: sensor ``k`` comes before sensor ``m`` in the list (built once per size)."""
    return np.tri(num_sensors, k=-1, dtype=bool)
