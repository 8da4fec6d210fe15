"""Data files that scenarios name (``targets.tle_file``): where a relative path is found.

A relative path in a scenario file is taken relative to that file (the loader makes it absolute
when the file is not a bundled one); one left relative is looked up among the bundled data
(``ssa_marl/scenario/scenarios/``, e.g. ``data/sgp4_verification_2006.tle``), then in the working
directory.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path


def bundled_folder() -> Path:
    """The package's bundled scenarios folder (``ssa_marl/scenario/scenarios``)."""
    return Path(str(resources.files("ssa_marl.scenario") / "scenarios"))


def bundled_sweeps_folder() -> Path:
    """The package's bundled sweeps folder (``ssa_marl/scenario/sweeps``)."""
    return Path(str(resources.files("ssa_marl.scenario") / "sweeps"))


def resolve_data_file(name: str) -> Path:
    path = Path(name)
    if path.is_absolute():
        return path
    bundled = bundled_folder() / path
    return bundled if bundled.exists() else path
