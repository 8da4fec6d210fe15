"""Two-line element sets (TLEs) and their SGP4 ephemerides (the ``sgp4`` package, vectorised
with ``SatrecArray``).

A TLE file holds element sets of two lines (``1 ...``, ``2 ...``), each optionally preceded by a
name line (the three-line format); other lines are ignored; a ``.gz`` file is read through gzip.
SGP4 gives TEME positions and velocities; with ``earth.model: wgs84`` the environment's inertial
frame turns into the Earth-fixed one by the Greenwich mean sidereal angle, as TEME does, so the
states are used as they come (km, km/s).
"""

from __future__ import annotations

import gzip
import hashlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ssa_marl._compat import moved_names

if not TYPE_CHECKING:  # the names of 0.5 that live elsewhere now (deprecated; not typed)
    __getattr__ = moved_names(__name__)

SECONDS_PER_DAY = 86400.0
REGIMES = ("leo", "meo", "geo", "heo")
"""The orbit regimes of :attr:`TLE.regime`."""


@dataclass(frozen=True)
class TLE:
    """One two-line element set.

    Attributes:
        name: the object's name (the three-line format's name line, without a leading
            ``"0 "``), or its catalogue number when the file gives no name.
        line1: the element set's line 1 (``"1 ..."``).
        line2: its line 2 (``"2 ..."``).
        line: the file line of its line 1 (from 1; 0 when not read from a file), for
            messages; not part of its identity.
    """

    name: str
    line1: str
    line2: str
    line: int = field(default=0, compare=False)

    @property
    def catalogue_number(self) -> str:
        """The satellite catalogue number (columns 3-7 of line 1, e.g. ``"06251"``)."""
        return self.line1[2:7].strip()

    @property
    def mean_motion_rev_day(self) -> float:
        """The mean motion (revolutions per day; columns 53-63 of line 2)."""
        return float(self.line2[52:63])

    @property
    def eccentricity(self) -> float:
        """The eccentricity (columns 27-33 of line 2, a leading decimal point assumed)."""
        return float("0." + self.line2[26:33].strip())

    @property
    def regime(self) -> str:
        """The orbit regime: ``heo`` (eccentricity at least 0.25: Molniya, Tundra, transfer
        orbits), else ``leo`` (more than 11 revolutions a day: periods under 131 min), ``geo``
        (0.9 to 1.1 revolutions a day: near-geosynchronous) or ``meo`` (the rest).

        Example:
            >>> iss = TLE("ISS", "1 25544U 98067A   08264.51782528 -.00002182  00000-0 "
            ...           "-11606-4 0  2927", "2 25544  51.6416 247.4627 0006703 130.5360 "
            ...           "325.0288 15.72125391563537")
            >>> iss.regime, iss.eccentricity, iss.mean_motion_rev_day
            ('leo', 0.0006703, 15.72125391)
        """
        if self.eccentricity >= 0.25:
            return "heo"
        n = self.mean_motion_rev_day
        if n > 11.0:
            return "leo"
        return "geo" if 0.9 <= n <= 1.1 else "meo"


def tle_checksum(line: str) -> int:
    """The checksum of a TLE line: the sum of its first 68 characters' digits, each ``-``
    counting 1, modulo 10 (what its 69th character must be).

    Args:
        line: a TLE line.

    Returns:
        The checksum, ``0..9``.

    Example:
        >>> tle_checksum("1 25544U 98067A   08264.51782528 -.00002182  00000-0 -11606-4 0  2927")
        7
    """
    return sum(int(c) if c.isdigit() else c == "-" for c in line[:68]) % 10


def check_lines(tle: TLE, where: str) -> None:
    """Refuse an element set whose lines are not TLE lines: 69 characters each, the checksum
    of each right, the same catalogue number on both, and numbers where the elements are.

    Args:
        tle: the element set.
        where: the file and line, for the message (``"cat.tle:12"``).

    Raises:
        ValueError: naming ``where``, the object, the line and what is wrong.

    Example:
        >>> line1 = "1 25544U 98067A   08264.51782528 -.00002182  00000-0 -11606-4 0  2927"
        >>> line2 = "2 25544  51.6416 247.4627 0006703 130.5360 325.0288 15.72125391563537"
        >>> check_lines(TLE("ISS", line1, line2), "iss.tle:2")
        >>> check_lines(TLE("ISS", line1, line2[:60]), "iss.tle:2")
        Traceback (most recent call last):
        ...
        ValueError: iss.tle:2: ISS: line 2 has 60 characters; a TLE line has 69
        >>> check_lines(TLE("ISS", line1[:-1] + "0", line2), "iss.tle:2")
        Traceback (most recent call last):
        ...
        ValueError: iss.tle:2: ISS: line 1's checksum is 7, the line ends with 0 (a mistyped ...
    """
    for number, line in ((1, tle.line1), (2, tle.line2)):
        if len(line) != 69:
            raise ValueError(
                f"{where}: {tle.name}: line {number} has {len(line)} characters; a TLE line has 69"
            )
        if not line[68].isdigit() or int(line[68]) != tle_checksum(line):
            raise ValueError(
                f"{where}: {tle.name}: line {number}'s checksum is {tle_checksum(line)}, the "
                f"line ends with {line[68]} (a mistyped or corrupted line)"
            )
    if tle.line1[2:7] != tle.line2[2:7]:
        raise ValueError(f"{where}: {tle.name}: line 1 is of object {tle.line1[2:7].strip()}, "
                         f"line 2 of object {tle.line2[2:7].strip()}")  # fmt: skip
    numbers = (("epoch", tle.line1[18:32]), ("inclination", tle.line2[8:16]),
               ("eccentricity", "0." + tle.line2[26:33]),
               ("mean motion", tle.line2[52:63]))  # fmt: skip
    for what, text in numbers:
        try:
            float(text)
        except ValueError:
            raise ValueError(
                f"{where}: {tle.name}: the {what} {text.strip()!r} is not a number"
            ) from None


def tle_epoch_jd(tle: TLE) -> float:
    """The Julian date (UTC) of an element set's epoch (line 1, columns 19-32: two-digit year,
    57-99 the 1900s, and day of the year with its fraction).

    Args:
        tle: the element set.

    Returns:
        The epoch's Julian date (days).

    Example:
        >>> line1 = "1 25544U 98067A   08264.51782528 -.00002182  00000-0 -11606-4 0  2927"
        >>> round(tle_epoch_jd(TLE("ISS", line1, "")), 8)  # 2008-09-20 12:25:40 UTC
        2454730.01782528
    """
    year = int(tle.line1[18:20])
    year += 1900 if year >= 57 else 2000
    # Julian date of day 0 (31 December of the year before) of the Gregorian calendar
    jan0 = 1721424.5 + 365 * (year - 1) + (year - 1) // 4 - (year - 1) // 100 + (year - 1) // 400
    return jan0 + float(tle.line1[20:32])


def read_tle_file(path: str | Path) -> list[TLE]:
    """Every element set of a TLE file, in file order; a file's content is parsed once per
    process (a later call for the same path and bytes returns the same element sets).

    Element sets are a line ``1 ...`` followed by a line ``2 ...``; a line just before that is
    not a ``1``, ``2`` or ``#`` line names the object (three-line format). Other lines are
    ignored.

    Args:
        path: the file (two- or three-line format; ``.gz``: gzip-compressed).

    Returns:
        The :class:`TLE` s, in file order.

    Raises:
        OSError: the file cannot be read.
        ValueError: naming the file (and line): it holds no element set, a line 1 without its
            line 2, or a line that is not a TLE line (:func:`check_lines`).

    Example:
        >>> from ssa_marl.scenario.files import resolve_data_file
        >>> tles = read_tle_file(resolve_data_file("data/sgp4_verification_2006.tle"))
        >>> len(tles), tles[0].name, tles[0].catalogue_number
        (13, '06251', '06251')
    """
    path = Path(path)
    raw = path.read_bytes()
    key = (str(path.resolve()), hashlib.sha1(raw).hexdigest())
    if key not in _FILES:  # a scenario's validation, sampling and every worker parse it once
        _FILES[key] = tuple(
            _parse_tle_text(
                path, gzip.decompress(raw).decode("ascii") if path.suffix == ".gz" else raw.decode()
            )
        )
    return list(_FILES[key])


_FILES: dict[tuple[str, str], tuple[TLE, ...]] = {}


def _parse_tle_text(path: Path, text: str) -> list[TLE]:
    """:func:`read_tle_file`'s parsing and checking of one file's text."""
    lines = [line.rstrip() for line in text.splitlines()]
    out: list[TLE] = []
    for i, line in enumerate(lines):
        if not line.startswith("1 "):
            continue
        if i + 1 >= len(lines) or not lines[i + 1].startswith("2 "):
            raise ValueError(f"{path}:{i + 1}: line 1 of an element set without its line 2")
        previous = lines[i - 1].strip() if i > 0 else ""
        named = previous and not previous.startswith(("1 ", "2 ", "#"))
        name = previous.removeprefix("0 ") if named else line[2:7].strip()
        tle = TLE(name, line, lines[i + 1], i + 1)
        check_lines(tle, f"{path}:{i + 1}")
        out.append(tle)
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
