"""Initial conditions of an episode from a scenario and a ``numpy.random.Generator``.

Draw order (fixed; it defines reproducibility — changing it changes every seeded episode):

1. the orbital elements in the order ``sma_km, ecc, inc_deg, raan_deg, argp_deg,
   arg_lat_deg``: each ``{uniform: [lo, hi]}`` draws ``rng.uniform(lo, hi, N)``; fixed numbers
   and per-target lists draw nothing. From a TLE catalogue (``targets.tle_file``) instead: the
   subset, ``rng.choice(size, N, replace=False)`` (sorted), only when N is smaller than the
   file; the truth is SGP4's at the scenario's ``epoch``;
2. the initial covariance scale, if ``{uniform: [lo, hi]}``: ``rng.uniform(lo, hi, N)``;
3. the initial estimate error, if ``initial_estimate_error: sampled``:
   ``sqrt(diag P0_n) * rng.standard_normal((N, 6))`` (``none``: no draw, estimate = truth).

Only the generator passed in is used; the global ``np.random`` state is never touched.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ssa_marl.physics.earth import julian_date
from ssa_marl.physics.frames import elements_to_state
from ssa_marl.physics.tle import TLE, ephemeris, read_tle_file
from ssa_marl.scenario.files import resolve_data_file
from ssa_marl.scenario.schema import ELEMENT_KEYS, ElementSpec, Scenario, Uniform, parse_epoch

_RADIAN_KEYS = {
    "inc_deg": "inc_rad",
    "raan_deg": "raan_rad",
    "argp_deg": "argp_rad",
    "arg_lat_deg": "arg_lat_rad",
}


@dataclass(frozen=True)
class InitialConditions:
    """Initial truth, estimates and covariances of the N targets (ECI, km and km/s)."""

    # each [N]: sma_km, ecc, inc_rad, raan_rad, argp_rad, arg_lat_rad (empty from a catalogue)
    elements: dict[str, np.ndarray]
    true_states: np.ndarray  # [N, 6] km, km/s ECI
    estimates: np.ndarray  # [N, 6] km, km/s ECI
    covariances: np.ndarray  # [N, 6, 6] diag(P0) * covariance_scale[n]
    covariance_scale: np.ndarray  # [N] per-target scale of P0
    catalogue: tuple[TLE, ...] = ()  # the element sets of the targets, from a TLE catalogue


def draw_spec(spec: ElementSpec, n: int, rng: np.random.Generator) -> np.ndarray:
    """Values ``[n]`` of one spec; only a :class:`Uniform` consumes random numbers."""
    if isinstance(spec, Uniform):
        return rng.uniform(spec.lo, spec.hi, n)
    if isinstance(spec, tuple):
        return np.array(spec, dtype=float)
    return np.full(n, float(spec))


def sample_initial_conditions(scenario: Scenario, rng: np.random.Generator) -> InitialConditions:
    """Draw the targets' initial conditions (see the module docstring for the draw order)."""
    if not isinstance(rng, np.random.Generator):
        raise TypeError(
            f"rng must be a numpy.random.Generator (np.random.default_rng(seed)), "
            f"got {type(rng).__name__}"
        )
    n = scenario.targets.count
    catalogue: tuple[TLE, ...] = ()
    if scenario.targets.tle_file is not None:
        elements: dict[str, np.ndarray] = {}
        catalogue = _draw_catalogue(scenario, rng)
        states, errors = ephemeris(list(catalogue), epoch_julian_date(scenario), np.zeros(1))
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


def epoch_julian_date(scenario: Scenario) -> float:
    """Julian date of the scenario's ``epoch`` (UTC)."""
    return julian_date(parse_epoch(scenario.epoch))


def _draw_catalogue(scenario: Scenario, rng: np.random.Generator) -> tuple[TLE, ...]:
    tles = read_tle_file(resolve_data_file(scenario.targets.tle_file))
    n = scenario.targets.count
    if n == len(tles):
        return tuple(tles)
    return tuple(tles[i] for i in np.sort(rng.choice(len(tles), n, replace=False)))


def check_propagated(catalogue: tuple[TLE, ...], errors: np.ndarray, source: str) -> None:
    failed = [
        f"{t.name} ({t.catalogue_number})" for t, e in zip(catalogue, errors, strict=True) if e
    ]
    if failed:
        raise ValueError(
            f"SGP4 cannot propagate {', '.join(failed)} of {source} at the scenario's epoch "
            "and horizon (decayed or invalid elements); remove them from the file"
        )
