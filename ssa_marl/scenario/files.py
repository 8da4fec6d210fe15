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
    """The package's bundled scenarios folder (``ssa_marl/scenario/scenarios``), found with
    :mod:`importlib.resources` wherever the package is installed.

    Returns:
        The folder's path.

    Example:
        >>> folder = bundled_folder()
        >>> folder.name, (folder / "action_masking_study.yaml").is_file()
        ('scenarios', True)
    """
    return Path(str(resources.files("ssa_marl.scenario") / "scenarios"))


def bundled_sweeps_folder() -> Path:
    """The package's bundled sweeps folder (``ssa_marl/scenario/sweeps``), found with
    :mod:`importlib.resources` wherever the package is installed.

    Returns:
        The folder's path.

    Example:
        >>> folder = bundled_sweeps_folder()
        >>> folder.name, (folder / "tiny.yaml").is_file()
        ('sweeps', True)
    """
    return Path(str(resources.files("ssa_marl.scenario") / "sweeps"))


def resolve_data_file(name: str) -> Path:
    """Where a data file a scenario names (``targets.tle_file``) is.

    Args:
        name: an absolute path, or a relative one: looked up among the bundled data
            (relative to :func:`bundled_folder`, e.g. ``data/sgp4_verification_2006.tle``),
            else taken relative to the working directory.

    Returns:
        An absolute ``name`` as given; else the bundled file if it exists, else ``name`` as
        a relative path (not checked to exist).

    Example:
        >>> resolve_data_file("data/sgp4_verification_2006.tle").is_file()
        True
        >>> str(resolve_data_file("my_catalogue.tle"))
        'my_catalogue.tle'
    """
    path = Path(name)
    if path.is_absolute():
        return path
    bundled = bundled_folder() / path
    return bundled if bundled.exists() else path
