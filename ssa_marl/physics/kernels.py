"""Which implementation runs the hot loops of a step: ``"numpy"`` (the default; vectorised, the
reference results) or ``"numba"`` (compiled loops, the ``fast`` extra).

The compiled kernels (:mod:`ssa_marl.physics.compiled`, :mod:`ssa_marl.estimation.compiled`)
are the Kepler solve, the line-of-sight visibility, and the unscented filter's sigma points,
moments, Cholesky factors and full-state update. They follow the numpy path's algorithms and
safeguards and agree with it to 1e-12 relative (tested), not bit for bit (summation order,
libm and SIMD differ), so they are chosen explicitly and the dissertation scenarios' stored
reference episodes stay numpy's.
"""

from __future__ import annotations

import os

KERNELS = ("numpy", "numba")
_CURRENT = [os.environ.get("SSA_MARL_KERNEL", "numpy")]
if _CURRENT[0] not in KERNELS:
    raise ValueError(f"SSA_MARL_KERNEL must be one of {', '.join(KERNELS)}, got {_CURRENT[0]!r}")


def set_kernel(name: str) -> str:
    """Choose the kernels: ``"numpy"`` or ``"numba"`` (needs numba: ``pip install -e
    '.[fast]'``; the first use after an install compiles them, about 15 s, then numba's cache
    next to the sources serves them). Also the environment variable ``SSA_MARL_KERNEL``, read at
    import (so worker processes inherit it). Returns the previous choice."""
    if name not in KERNELS:
        raise ValueError(f"kernel must be one of {', '.join(KERNELS)}, got {name!r}")
    if name == "numba":
        try:
            import numba  # noqa: F401
        except ImportError:
            raise ImportError("the numba kernels need numba: pip install -e '.[fast]'") from None
    previous, _CURRENT[0] = _CURRENT[0], name
    os.environ["SSA_MARL_KERNEL"] = name
    return previous


def kernel() -> str:
    """The kernels in use: ``"numpy"`` or ``"numba"``."""
    return _CURRENT[0]


def compiled() -> bool:
    """Whether the compiled (numba) kernels are in use."""
    return _CURRENT[0] == "numba"
