"""What every env constructor shares: the default scenario and the scenario overrides.

:data:`DEFAULT_SCENARIO` is the scenario of an env made with no arguments (the parallel env,
the centralised tasker, the batched vector envs); :func:`merged_overrides` reads a
constructor's ``overrides=`` and, deprecated since 0.5, overrides given as keywords.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from typing import Any

from ssa_marl.scenario import Scenario

DEFAULT_SCENARIO = "action_masking_study_corrected"
"""The scenario of ``parallel_env()`` with no arguments: fit for learning."""


def merged_overrides(
    overrides: Mapping[str, Any] | None, keywords: Mapping[str, Any], where: str
) -> dict[str, Any] | None:
    """The scenario overrides of an env constructor: ``overrides`` and, deprecated since 0.5,
    overrides given as keywords (``**{"targets.count": 40}``).

    Args:
        overrides: the ``overrides=`` mapping of dotted scenario keys and values, or ``None``.
        keywords: the constructor's extra keyword arguments (deprecated overrides); they win
            over ``overrides`` on the same key.
        where: the constructor's name, for the warning.

    Returns:
        The merged overrides, or ``None`` when there are none.

    Raises:
        TypeError: a keyword is not a scenario key (``frameskip``, say), as for any function
            given an unexpected keyword: wrappers that probe a constructor's keywords
            (TorchRL's ``GymEnv``) rely on it.

    Warns:
        DeprecationWarning: once per call, when ``keywords`` is not empty.

    Example:
        >>> merged_overrides({"targets.count": 5}, {}, "parallel_env")
        {'targets.count': 5}
        >>> merged_overrides(None, {}, "parallel_env") is None
        True
        >>> import warnings
        >>> with warnings.catch_warnings(record=True) as caught:
        ...     warnings.simplefilter("always")
        ...     merged_overrides(None, {"targets.count": 5}, "parallel_env")
        {'targets.count': 5}
        >>> caught[0].category.__name__
        'DeprecationWarning'
    """
    for key in keywords:
        if str(key).split(".")[0] not in Scenario.model_fields:
            raise TypeError(f"{where}() got an unexpected keyword argument {key!r}")
    if keywords:
        warnings.warn(
            f"{where}(**overrides) is deprecated since ssa_marl 0.5: pass "
            f"overrides={dict(keywords)!r}",
            DeprecationWarning,
            stacklevel=3,
        )
    merged = {**(overrides or {}), **keywords}
    return merged or None
