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
    name: str
    line1: str
    line2: str

    @property
    def catalogue_number(self) -> str:
        return self.line1[2:7].strip()


def read_tle_file(path: str | Path) -> list[TLE]:
    """Every element set of a TLE file, in file order. ``ValueError`` naming the file if it
    holds none or a line 1 without its line 2."""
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
    """SGP4 states ``[N, T, 6]`` (TEME, km and km/s) of ``tles`` at ``epoch_jd + times_s`` and
    the SGP4 error code of each satellite (``[N]``, 0 = every time propagated)."""
    from sgp4.api import Satrec, SatrecArray

    array = SatrecArray([Satrec.twoline2rv(t.line1, t.line2) for t in tles])
    times = np.asarray(times_s, dtype=float) / SECONDS_PER_DAY
    whole = np.floor(epoch_jd)
    jd = np.full(times.shape, whole)
    fr = (epoch_jd - whole) + times
    errors, r, v = array.sgp4(jd, fr)
    return np.concatenate([r, v], axis=-1), errors.max(axis=1)
