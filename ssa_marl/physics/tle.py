"""Two-line element sets (TLEs) and their SGP4 ephemerides (the ``sgp4`` package, vectorised
with ``SatrecArray``).

A TLE file holds element sets of two lines (``1 ...``, ``2 ...``), each optionally preceded by a
name line (the three-line format); other lines are ignored. SGP4 gives TEME positions and
velocities; with ``earth.model: wgs84`` the environment's inertial frame turns into the
Earth-fixed one by the Greenwich mean sidereal angle, as TEME does, so the states are used as
they come (km, km/s).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

SECONDS_PER_DAY = 86400.0


@dataclass(frozen=True)
class TLE:
    """One two-line element set.

    Attributes:
        name: the object's name (the three-line format's name line, without a leading
            ``"0 "``), or its catalogue number when the file gives no name.
        line1: the element set's line 1 (``"1 ..."``).
        line2: its line 2 (``"2 ..."``).
    """

    name: str
    line1: str
    line2: str

    @property
    def catalogue_number(self) -> str:
        """The satellite catalogue number (columns 3-7 of line 1, e.g. ``"06251"``)."""
        return self.line1[2:7].strip()


def read_tle_file(path: str | Path) -> list[TLE]:
    """Every element set of a TLE file, in file order.

    Element sets are a line ``1 ...`` followed by a line ``2 ...``; a line just before that is
    not a ``1``, ``2`` or ``#`` line names the object (three-line format). Other lines are
    ignored.

    Args:
        path: the file (two- or three-line format).

    Returns:
        The :class:`TLE` s, in file order.

    Raises:
        OSError: the file cannot be read.
        ValueError: naming the file (and line): it holds no element set, or a line 1 without
            its line 2.

    Example:
        >>> from ssa_marl.scenario.files import resolve_data_file
        >>> tles = read_tle_file(resolve_data_file("data/sgp4_verification_2006.tle"))
        >>> len(tles), tles[0].name, tles[0].catalogue_number
        (13, '06251', '06251')
    """
    path = Path(path)
    lines = [line.rstrip() for line in path.read_text().splitlines()]
    out: list[TLE] = []
    for i, line in enumerate(lines):
        if not line.startswith("1 "):
            continue
        if i + 1 >= len(lines) or not lines[i + 1].startswith("2 "):
            raise ValueError(f"{path}:{i + 1}: line 1 of an element set without its line 2")
        previous = lines[i - 1].strip() if i > 0 else ""
        named = previous and not previous.startswith(("1 ", "2 ", "#"))
        name = previous.removeprefix("0 ") if named else line[2:7].strip()
        out.append(TLE(name, line, lines[i + 1]))
    if not out:
        raise ValueError(f"{path}: no two-line element sets found")
    return out


def ephemeris(
    tles: list[TLE], epoch_jd: float, times_s: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """SGP4 states of element sets at times after an epoch (vectorised with ``SatrecArray``).

    Args:
        tles: the ``N`` element sets.
        epoch_jd: the Julian date (UTC) of time 0 (days).
        times_s: ``[T]`` times after ``epoch_jd`` (s).

    Returns:
        ``(states [N, T, 6], errors [N])``: TEME positions (km) and velocities (km/s) of each
        satellite at each time, and the largest SGP4 error code of each satellite over the
        times (0: every time propagated; else e.g. a decayed orbit).

    Example:
        >>> import numpy as np
        >>> from ssa_marl.scenario.files import resolve_data_file
        >>> tles = read_tle_file(resolve_data_file("data/sgp4_verification_2006.tle"))
        >>> states, errors = ephemeris(tles[:2], 2453911.82412014, np.array([0.0, 60.0]))
        >>> states.shape, errors.tolist()
        ((2, 2, 6), [0, 0])
        >>> round(float(np.linalg.norm(states[0, 0, :3])))  # km from the Earth's centre
        6759
    """
    from sgp4.api import Satrec, SatrecArray

    array = SatrecArray([Satrec.twoline2rv(t.line1, t.line2) for t in tles])
    times = np.asarray(times_s, dtype=float) / SECONDS_PER_DAY
    whole = np.floor(epoch_jd)
    jd = np.full(times.shape, whole)
    fr = (epoch_jd - whole) + times
    errors, r, v = array.sgp4(jd, fr)
    return np.concatenate([r, v], axis=-1), errors.max(axis=1)
