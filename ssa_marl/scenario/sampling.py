"""Initial conditions of an episode from a scenario and a ``numpy.random.Generator``.

Draw order (fixed; it defines reproducibility — changing it changes every seeded episode):

1. the orbital elements in the order ``sma_km, ecc, inc_deg, raan_deg, argp_deg,
   arg_lat_deg``: each ``{uniform: [lo, hi]}`` draws ``rng.uniform(lo, hi, N)``; fixed numbers
   and per-target lists draw nothing. From a TLE catalogue (``targets.tle_file``) instead: the
   subset, only when N is smaller than the catalogue (:func:`catalogue_pool`: the file's element
   sets of ``targets.regimes`` that SGP4 propagates over the horizon): per orbit regime in the
   order ``geo, heo, leo, meo``, its share of N (largest remainders) drawn with
   ``rng.choice(size, k, replace=False)``, then sorted in file order; the truth is SGP4's at the
   scenario's ``epoch``;
2. the initial covariance scale, if ``{uniform: [lo, hi]}``: ``rng.uniform(lo, hi, N)``;
3. the initial estimate error, if ``initial_estimate_error: sampled``:
   ``sqrt(diag P0_n) * rng.standard_normal((N, 6))`` (``none``: no draw, estimate = truth).

Only the generator passed in is used; the global ``np.random`` state is never touched.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ssa_marl._compat import moved_names
from ssa_marl.physics.earth import julian_date
from ssa_marl.physics.frames import elements_to_state
from ssa_marl.physics.tle import TLE, ephemeris, read_tle_file
from ssa_marl.scenario.files import resolve_data_file
from ssa_marl.scenario.names import parse_epoch
from ssa_marl.scenario.schema import ELEMENT_KEYS, Scenario
from ssa_marl.scenario.specs import ElementSpec, Uniform

if not TYPE_CHECKING:  # the names of 0.5 that live elsewhere now (deprecated; not typed)
    __getattr__ = moved_names(__name__)

_RADIAN_KEYS = {
    "inc_deg": "inc_rad",
    "raan_deg": "raan_rad",
    "argp_deg": "argp_rad",
    "arg_lat_deg": "arg_lat_rad",
}


@dataclass(frozen=True)
class InitialConditions:
    """Initial truth, estimates and covariances of the N targets (ECI, km and km/s).

    Attributes:
        elements: the sampled orbital elements, each ``[N]``: ``sma_km``, ``ecc``,
            ``inc_rad``, ``raan_rad``, ``argp_rad``, ``arg_lat_rad`` (empty from a catalogue).
        true_states: ``[N, 6]`` true ECI states (km, km/s).
        estimates: ``[N, 6]`` the filter's initial estimates.
        covariances: ``[N, 6, 6]`` their covariances, ``diag(P0) * covariance_scale[n]``.
        covariance_scale: ``[N]`` the per-target scale of ``P0``.
        catalogue: the targets' element sets, from a TLE catalogue (else empty).
    """

    # each [N]: sma_km, ecc, inc_rad, raan_rad, argp_rad, arg_lat_rad (empty from a catalogue)
    elements: dict[str, np.ndarray]
    true_states: np.ndarray  # [N, 6] km, km/s ECI
    estimates: np.ndarray  # [N, 6] km, km/s ECI
    covariances: np.ndarray  # [N, 6, 6] diag(P0) * covariance_scale[n]
    covariance_scale: np.ndarray  # [N] per-target scale of P0
    catalogue: tuple[TLE, ...] = ()  # the element sets of the targets, from a TLE catalogue


def draw_spec(spec: ElementSpec, n: int, rng: np.random.Generator) -> np.ndarray:
    """The per-target values of one element spec; only a :class:`Uniform` consumes random
    numbers (``rng.uniform(lo, hi, n)``).

    Args:
        spec: a fixed number, a :class:`Uniform` or a tuple with one value per target.
        n: the number of targets.
        rng: the generator a :class:`Uniform` draws from.

    Returns:
        ``[n]`` values (a tuple's own values, as given).

    Example:
        >>> import numpy as np
        >>> draw_spec(Uniform(1.0, 2.0), 3, np.random.default_rng(0)).round(6).tolist()
        [1.636962, 1.269787, 1.040974]
        >>> draw_spec(5.0, 2, np.random.default_rng(0)).tolist()
        [5.0, 5.0]
    """
    if isinstance(spec, Uniform):
        return rng.uniform(spec.lo, spec.hi, n)
    if isinstance(spec, tuple):
        return np.array(spec, dtype=float)
    return np.full(n, float(spec))


def sample_initial_conditions(scenario: Scenario, rng: np.random.Generator) -> InitialConditions:
    """Draw the targets' initial conditions of an episode from ``rng`` alone.

    The draw order is fixed (it defines reproducibility): the orbital elements in the order
    ``sma_km, ecc, inc_deg, raan_deg, argp_deg, arg_lat_deg`` (only uniforms draw), or from a
    TLE catalogue the subset of targets (only when ``targets.count`` is smaller than the
    file) with the truth from SGP4 at the epoch; then the initial covariance scale (if
    uniform); then the initial estimate errors ``sqrt(diag P0_n) * N(0, 1)`` (unless
    ``initial_estimate_error: none``, when the estimates are the truth).

    Args:
        scenario: the validated scenario.
        rng: the only source of randomness (the global ``np.random`` state is not touched).

    Returns:
        The :class:`InitialConditions` of the ``targets.count`` targets.

    Raises:
        TypeError: ``rng`` is not a ``numpy.random.Generator``.
        ValueError: SGP4 cannot propagate an element set of the catalogue at the epoch.

    Example:
        >>> import numpy as np
        >>> from ssa_marl.scenario import load_scenario
        >>> scenario = load_scenario("action_masking_study", {"targets.count": 5})
        >>> initial = sample_initial_conditions(scenario, np.random.default_rng(0))
        >>> initial.true_states.shape, initial.covariances.shape, initial.catalogue
        ((5, 6), (5, 6, 6), ())
        >>> again = sample_initial_conditions(scenario, np.random.default_rng(0))
        >>> bool((again.estimates == initial.estimates).all())
        True
    """
    if not isinstance(rng, np.random.Generator):
        raise TypeError(
            f"rng must be a numpy.random.Generator (np.random.default_rng(seed)), "
            f"got {type(rng).__name__}"
        )
    n = scenario.targets.count
    catalogue: tuple[TLE, ...] = ()
    if scenario.targets.tle_file is not None:
        elements: dict[str, np.ndarray] = {}
        pool, _ = catalogue_pool(scenario)
        catalogue = draw_catalogue(pool, n, rng)
        states, errors = ephemeris(list(catalogue), scenario_epoch_jd(scenario), np.zeros(1))
        check_propagated(catalogue, errors, scenario.targets.tle_file)
        true_states = states[:, 0]
    else:
        spec = scenario.targets.elements
        drawn = {key: draw_spec(getattr(spec, key), n, rng) for key in ELEMENT_KEYS}  # in order
        elements = {
            _RADIAN_KEYS.get(k, k): np.deg2rad(v) if k in _RADIAN_KEYS else v
            for k, v in drawn.items()
        }
        true_states = elements_to_state(
            elements["sma_km"],
            elements["ecc"],
            elements["inc_rad"],
            elements["raan_rad"],
            elements["argp_rad"],
            elements["arg_lat_rad"],
        )

    filt = scenario.filter
    scale = draw_spec(filt.initial_covariance_scale, n, rng)
    p0_diag = scale[:, None] * np.asarray(filt.initial_covariance_diag, dtype=float)  # [N, 6]
    covariances = p0_diag[:, :, None] * np.eye(6)  # [N, 6, 6]
    if filt.initial_estimate_error == "sampled":
        estimates = true_states + np.sqrt(p0_diag) * rng.standard_normal((n, 6))
    else:
        estimates = true_states.copy()
    return InitialConditions(
        elements=elements,
        true_states=true_states,
        estimates=estimates,
        covariances=covariances,
        covariance_scale=scale,
        catalogue=catalogue,
    )


def scenario_epoch_jd(scenario: Scenario) -> float:
    """Julian date of the scenario's ``epoch`` (UTC).

    Args:
        scenario: a scenario with an ``epoch``.

    Returns:
        The Julian date (days).

    Raises:
        ValueError: the scenario has no epoch.

    Example:
        >>> from ssa_marl.scenario import load_scenario
        >>> scenario_epoch_jd(load_scenario("tle_catalogue_study"))  # 2006-06-26T00:00:00Z
        2453912.5
    """
    return julian_date(parse_epoch(scenario.epoch))


LOG = logging.getLogger("ssa_marl.scenario")
"""Where a catalogue's left-out element sets are reported (a warning, once per process)."""
_POOLS: dict[tuple, tuple[tuple[TLE, ...], tuple[TLE, ...]]] = {}
CHECK_EVERY_STEPS = 8
"""SGP4 is checked over the horizon at every 8th step and the last (a decayed orbit stays
decayed); a failure between them stops the episode that drew it with a clear error."""


def catalogue_pool(scenario: Scenario) -> tuple[tuple[TLE, ...], tuple[TLE, ...]]:
    """The element sets a TLE scenario draws its targets from, and those it leaves out.

    The file's element sets of ``targets.regimes`` (all without it), less those SGP4 cannot
    propagate from the scenario's ``epoch`` over its horizon (checked at every
    :data:`CHECK_EVERY_STEPS`-th step and the last). Computed once per process for a file,
    epoch, horizon and regimes; the first time it leaves some out it logs a warning naming
    them (the ``ssa_marl.scenario`` logger; a log, not a Python warning, so that clients that
    treat warnings as errors run).

    Args:
        scenario: a validated scenario with ``targets.tle_file``.

    Returns:
        ``(pool, left_out)``: the element sets in file order.

    Raises:
        ValueError: some cannot be propagated and ``targets.unpropagatable`` is ``refuse``
            (naming them and the file).

    Example:
        >>> from ssa_marl.scenario import load_scenario
        >>> pool, left_out = catalogue_pool(load_scenario("tle_catalogue_study"))
        >>> len(pool), left_out
        (13, ())
    """
    targets = scenario.targets
    assert targets.tle_file is not None  # a TLE scenario
    path = resolve_data_file(targets.tle_file)
    stat = path.stat()
    key = (str(path.resolve()), stat.st_mtime_ns, targets.regimes, scenario.epoch,
           scenario.time_step_s, scenario.horizon_steps)  # fmt: skip
    if key not in _POOLS:
        tles = [
            t for t in read_tle_file(path) if targets.regimes is None or t.regime in targets.regimes
        ]
        steps = np.unique(np.r_[np.arange(0, scenario.horizon_steps + 1, CHECK_EVERY_STEPS),
                                scenario.horizon_steps])  # fmt: skip
        _, errors = ephemeris(tles, scenario_epoch_jd(scenario), steps * scenario.time_step_s)
        pool = tuple(t for t, e in zip(tles, errors, strict=True) if e == 0)
        left_out = tuple(t for t, e in zip(tles, errors, strict=True) if e != 0)
        _POOLS[key] = (pool, left_out)
        if left_out and targets.unpropagatable == "skip":
            LOG.warning(
                "%s: left out %d of %d element sets that SGP4 cannot propagate over the "
                "horizon (decayed or bad elements): %s; targets.unpropagatable: refuse stops "
                "instead", targets.tle_file, len(left_out), len(tles), _names(left_out),
            )  # fmt: skip
    pool, left_out = _POOLS[key]
    if left_out and targets.unpropagatable == "refuse":
        check_propagated(left_out, np.ones(len(left_out), np.int64), targets.tle_file)
    return pool, left_out


def _names(tles: tuple[TLE, ...], most: int = 10) -> str:
    named = [f"{t.name} ({t.catalogue_number})" for t in tles[:most]]
    return ", ".join(named) + (f" and {len(tles) - most} more" if len(tles) > most else "")


def draw_catalogue(pool: tuple[TLE, ...], n: int, rng: np.random.Generator) -> tuple[TLE, ...]:
    """``n`` element sets of ``pool``: all of them, or a seeded subset with the pool's mix of
    orbit regimes (:attr:`~ssa_marl.physics.tle.TLE.regime`; each regime's share of ``n`` by
    largest remainders, drawn without replacement), in the pool's order.

    Args:
        pool: the element sets to draw from (:func:`catalogue_pool`).
        n: how many, at most ``len(pool)``.
        rng: the generator of the draw.

    Returns:
        The subset, in the pool's order.

    Raises:
        ValueError: ``n`` is larger than the pool.

    Example:
        >>> import numpy as np
        >>> from ssa_marl.scenario import load_scenario
        >>> pool, _ = catalogue_pool(load_scenario("tle_catalogue_study"))
        >>> sorted(t.regime for t in pool)  # 13 objects of Vallado's verification file
        ['geo', 'geo', 'geo', 'geo', 'heo', 'heo', 'heo', 'heo', 'leo', 'leo', 'leo', 'meo', 'meo']
        >>> sorted(t.regime for t in draw_catalogue(pool, 6, np.random.default_rng(0)))
        ['geo', 'geo', 'heo', 'heo', 'leo', 'meo']
    """
    if n > len(pool):
        raise ValueError(
            f"{n} targets asked of a catalogue of {len(pool)} element sets that SGP4 can propagate"
        )
    if n == len(pool):
        return tuple(pool)
    regimes = np.array([t.regime for t in pool])
    names, sizes = np.unique(regimes, return_counts=True)  # sorted: geo, heo, leo, meo
    quota = n * sizes / len(pool)
    counts = np.floor(quota).astype(np.int64)
    extra = np.argsort(-(quota - counts), kind="stable")[: n - counts.sum()]
    counts[extra] += 1
    picked = [rng.choice(np.flatnonzero(regimes == name), int(k), replace=False)
              for name, k in zip(names, counts, strict=True)]  # fmt: skip
    return tuple(pool[i] for i in np.sort(np.concatenate(picked)))


def check_propagated(catalogue: tuple[TLE, ...], errors: np.ndarray, source: str) -> None:
    """Refuse a catalogue of which SGP4 could not propagate an element set.

    Args:
        catalogue: the element sets.
        errors: ``[N]`` their SGP4 error codes (:func:`~ssa_marl.physics.tle.ephemeris`; 0 is
            success).
        source: the file, for the message.

    Raises:
        ValueError: naming every failed element set (name and catalogue number) and the file.

    Example:
        >>> import numpy as np
        >>> from ssa_marl.physics.tle import TLE
        >>> tle = TLE("ISS", "1 25544U ...", "2 25544 ...")
        >>> check_propagated((tle,), np.array([0]), "iss.tle")  # propagated: nothing happens
        >>> check_propagated((tle,), np.array([6]), "iss.tle")
        Traceback (most recent call last):
        ...
        ValueError: SGP4 cannot propagate ISS (25544) of iss.tle at the scenario's epoch ...
    """
    failed = [
        f"{t.name} ({t.catalogue_number})" for t, e in zip(catalogue, errors, strict=True) if e
    ]
    if failed:
        raise ValueError(
            f"SGP4 cannot propagate {', '.join(failed)} of {source} at the scenario's epoch "
            "and horizon (decayed or invalid elements); remove them from the file"
        )
