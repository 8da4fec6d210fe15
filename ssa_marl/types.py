"""The shared vocabulary: the tasking schemes, the agents' names and the array aliases.

>>> from ssa_marl.types import Scheme, agent_name, check_scheme
>>> [s.value for s in Scheme]
['decentralised', 'centralised']
>>> check_scheme("centralised"), agent_name(2)
('centralised', 'sensor_2')
"""

from __future__ import annotations

import enum

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
"""A float64 array; its shape is written beside it (``# [N, 6]``)."""
IntArray = npt.NDArray[np.int64]
"""An int64 array (actions, counts, indices); its shape is written beside it."""
BoolArray = npt.NDArray[np.bool_]
"""A boolean array (masks, flags); its shape is written beside it."""


class Scheme(str, enum.Enum):
    """Who decides: one policy instance per sensor agent (``decentralised``), or one for the
    joint action of every sensor (``centralised``, the dissertation's ``MultiDiscrete``)."""

    DECENTRALISED = "decentralised"
    CENTRALISED = "centralised"


SCHEMES: tuple[str, ...] = tuple(s.value for s in Scheme)
"""The scheme names, in the order every message lists them."""


def check_scheme(value: object, error: type[Exception] = ValueError, what: str = "scheme") -> str:
    """The scheme name of ``value`` (a :class:`Scheme` or its name).

    Args:
        value: what the caller was given.
        error: the exception class to raise (the caller's kind, e.g.
            :class:`~ssa_marl.errors.ExperimentError`).
        what: how the message names the argument (``"--scheme"``).

    Returns:
        ``"decentralised"`` or ``"centralised"``.

    Raises:
        error: ``value`` is not a scheme.

    Example:
        >>> check_scheme(Scheme.CENTRALISED)
        'centralised'
        >>> check_scheme("both")
        Traceback (most recent call last):
        ...
        ValueError: scheme must be one of decentralised, centralised, got 'both'
    """
    if isinstance(value, Scheme):
        return value.value
    if isinstance(value, str) and value in SCHEMES:
        return value
    raise error(f"{what} must be one of {', '.join(SCHEMES)}, got {value!r}")


AGENT_PREFIX = "sensor_"
"""What every agent's name starts with; the sensor's index follows (``sensor_2``)."""


def agent_name(sensor: int) -> str:
    """The PettingZoo agent name of one sensor.

    Args:
        sensor: the sensor's index ``m`` in ``0..M-1`` (the order of the scenario's
            ``sensors.sites``).

    Returns:
        ``"sensor_m"``, the key of that sensor in the parallel env's observations, actions,
        rewards and infos (and the name error messages give it).

    Example:
        >>> agent_name(0)
        'sensor_0'
    """
    return f"{AGENT_PREFIX}{sensor}"


def agent_names(num_sensors: int) -> list[str]:
    """Every agent name of a network, in sensor order.

    Args:
        num_sensors: ``M``, the number of sensors (sites) of the scenario.

    Returns:
        ``[agent_name(0), ..., agent_name(M - 1)]``: the parallel env's ``possible_agents``.

    Example:
        >>> agent_names(3)
        ['sensor_0', 'sensor_1', 'sensor_2']
    """
    return [agent_name(m) for m in range(num_sensors)]
