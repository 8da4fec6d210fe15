"""Which implementation runs the hot loops of a step: ``"numpy"`` (the default; vectorised, the
reference results) or ``"numba"`` (compiled loops, the ``fast`` extra).

A kernel is a strategy object chosen once: a world takes the current choice when it is built
(every reset), and the objects it is made of (the Earth model, the propagators, the UKF bank)
keep the implementations of that choice; no function asks which kernel is in use. This layer's
object is :class:`PhysicsKernels` (the Kepler solve, the spherical Earth's visibility and the
J2 integration);
the estimation layer has its own (:class:`ssa_marl.estimation.kernels.FilterKernels`).

The numpy kernels (:mod:`ssa_marl.physics.vectorised`) and the compiled ones
(:mod:`ssa_marl.physics.compiled`; the estimation layer's pair likewise) have the same names.
The compiled ones follow the numpy path's algorithms and safeguards and agree with it to 1e-12
relative (tested), not bit for bit (summation order, libm and SIMD differ), so they are chosen
explicitly and the dissertation scenarios' stored reference episodes stay numpy's. The modules
that use the kernels import only this chooser.
"""

from __future__ import annotations

import importlib
import os
from collections.abc import Callable
from dataclasses import dataclass
from typing import Generic, TypeVar

import numpy as np

KERNELS = ("numpy", "numba")
_CURRENT = [os.environ.get("SSA_MARL_KERNEL", "numpy")]
if _CURRENT[0] not in KERNELS:
    raise ValueError(f"SSA_MARL_KERNEL must be one of {', '.join(KERNELS)}, got {_CURRENT[0]!r}")


def set_kernel(name: str) -> str:
    """Choose the kernels of the worlds built from now on (and of the physics and filter
    functions called without an explicit kernel).

    Args:
        name: ``"numpy"`` or ``"numba"`` (needs numba: ``pip install -e '.[fast]'``; the first
            use after an install compiles the kernels, about 15 s, then numba's cache next to
            the sources serves them). Also the environment variable ``SSA_MARL_KERNEL``, read
            at import (so worker processes inherit it).

    Returns:
        The previous choice.

    Raises:
        ValueError: an unknown name.
        ImportError: ``"numba"`` without numba installed.

    Example:
        >>> from ssa_marl.physics.kernels import kernel, set_kernel
        >>> previous = set_kernel("numpy")
        >>> kernel()
        'numpy'
        >>> _ = set_kernel(previous)
    """
    if name not in KERNELS:
        raise ValueError(f"kernel must be one of {', '.join(KERNELS)}, got {name!r}")
    if name == "numba":
        try:
            importlib.import_module("numba")
        except ImportError:
            raise ImportError("the numba kernels need numba: pip install -e '.[fast]'") from None
    previous, _CURRENT[0] = _CURRENT[0], name
    os.environ["SSA_MARL_KERNEL"] = name
    return previous


def kernel() -> str:
    """The kernels chosen now (by :func:`set_kernel` or ``SSA_MARL_KERNEL``).

    Returns:
        ``"numpy"`` or ``"numba"``.

    Example:
        >>> kernel() in KERNELS
        True
    """
    return _CURRENT[0]


def compiled() -> bool:
    """Whether the compiled (numba) kernels are chosen now.

    Returns:
        ``True`` when :func:`kernel` is ``"numba"``.

    Example:
        >>> compiled() == (kernel() == "numba")
        True
    """
    return _CURRENT[0] == "numba"


T = TypeVar("T")

KeplerSolve = Callable[[np.ndarray, float, float], tuple[np.ndarray, np.ndarray]]
"""``(states [K, 6], dt_s, mu) -> (states [K, 6], degenerate [K])``, finite input."""
ElevationMargin = Callable[[np.ndarray, np.ndarray, np.ndarray, float], np.ndarray]
"""``(positions [N, 3], sites [M, 3], their unit verticals [M, 3], mask rad) -> [N, M]``: the
topocentric elevation minus the mask (rad; > 0 visible)."""
J2Integration = Callable[[np.ndarray, float, int], np.ndarray]
"""``(states [K, 6], substep h s, substeps) -> states [K, 6]``: RK4 under a point mass plus J2
(states away from the Earth's centre)."""
SphereVisibility = Callable[[np.ndarray, np.ndarray, float, float], np.ndarray]
"""``(ECI positions [N, 3], ECEF sites [M, 3], Earth angle rad, min elevation rad) -> [N, M]``
(Eq. 5.3: by how much, in rad, the line of sight clears the spherical Earth; > 0 visible)."""


@dataclass(frozen=True)
class PhysicsKernels:
    """The physics layer's hot loops, one implementation each.

    Attributes:
        name: the kernel name, ``"numpy"`` or ``"numba"``.
        kepler: the Kepler solve (:data:`KeplerSolve`).
        sphere_visibility: the spherical Earth's visibility (:data:`SphereVisibility`).
        j2_rk4: the J2 integration (:data:`J2Integration`).
        elevation_margin: the topocentric elevation above the mask (:data:`ElevationMargin`).
    """

    name: str
    kepler: KeplerSolve
    sphere_visibility: SphereVisibility
    j2_rk4: J2Integration
    elevation_margin: ElevationMargin


def _numpy() -> PhysicsKernels:
    from ssa_marl.physics import vectorised

    return PhysicsKernels("numpy", vectorised.kepler, vectorised.sphere_visibility,
                          vectorised.j2_rk4, vectorised.elevation_margin)  # fmt: skip


def _numba() -> PhysicsKernels:
    from ssa_marl.physics import compiled  # numba: imported when first chosen

    return PhysicsKernels("numba", compiled.kepler, compiled.sphere_visibility, compiled.j2_rk4,
                          compiled.elevation_margin)  # fmt: skip


class KernelChoice(Generic[T]):
    """A layer's strategy objects by kernel name, each built on first use (the numba ones
    import numba then) and kept: ``choice(name)``, or ``choice()`` for the current choice.

    Args:
        builders: one builder per kernel name, in the order of :data:`KERNELS`
            (``{"numpy": ..., "numba": ...}``), each returning that kernel's object.

    Example:
        >>> choice = KernelChoice({"numpy": lambda: "vectorised", "numba": lambda: "compiled"})
        >>> choice("numpy"), choice("numpy") is choice("numpy")
        ('vectorised', True)
        >>> choice("fortran")
        Traceback (most recent call last):
        ...
        ValueError: kernel must be one of numpy, numba, got 'fortran'
    """

    def __init__(self, builders: dict[str, Callable[[], T]]) -> None:
        assert tuple(builders) == KERNELS
        self._builders = builders
        self._built: dict[str, T] = {}

    def __call__(self, name: str | None = None) -> T:
        """The object of kernel ``name`` (default: the current choice, :func:`kernel`), built
        on the first call; ``ValueError`` for an unknown name."""
        name = name or kernel()
        if name not in self._built:
            if name not in self._builders:
                raise ValueError(f"kernel must be one of {', '.join(KERNELS)}, got {name!r}")
            self._built[name] = self._builders[name]()
        return self._built[name]


physics_kernels = KernelChoice({"numpy": _numpy, "numba": _numba})
"""The :class:`PhysicsKernels` of a kernel name (default: the current choice, :func:`kernel`):
``physics_kernels("numpy").name == "numpy"``."""
