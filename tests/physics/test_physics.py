"""Physics layer: Kepler propagation against a tight-tolerance integrator, frames, visibility."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from ssa_marl.physics import EARTH_MU_KM3_S2 as MU
from ssa_marl.physics import (
    EARTH_RADIUS_KM,
    EARTH_ROTATION_RATE_RAD_S,
    ecef_to_eci,
    eci_to_lon_lat_deg,
    elements_to_state,
    geodetic_to_ecef,
    propagate,
    propagate_counted,
    stumpff,
    visibility_map,
)
from ssa_marl.physics.constants import EARTH_J2
from ssa_marl.physics.propagators import PROPAGATORS, j2, j2_acceleration, propagator


def two_body_rhs(_t: float, y: np.ndarray) -> np.ndarray:
    r = y[:3]
    return np.concatenate([y[3:], -MU * r / np.linalg.norm(r) ** 3])


def integrate(state: np.ndarray, duration_s: float) -> np.ndarray:
    sol = solve_ivp(two_body_rhs, (0.0, duration_s), state, method="DOP853", rtol=1e-12, atol=1e-12)
    return sol.y[:, -1]


def random_elliptic_states(rng: np.random.Generator, count: int) -> np.ndarray:
    """LEO-to-GEO elliptic orbits with perigee above 200 km altitude."""
    sma = rng.uniform(6778.0, 42164.0, count)
    ecc = rng.uniform(0.0, 0.7, count)
    ecc = np.minimum(ecc, 1.0 - (EARTH_RADIUS_KM + 200.0) / sma)
    angles = rng.uniform(0.0, 2 * np.pi, (4, count))
    inc = rng.uniform(0.0, np.pi, count)
    return elements_to_state(sma, ecc, inc, angles[0], angles[1], angles[2])


def test_kepler_matches_integrator_over_an_episode():
    """<= 1 mm after 288 steps of 100 s, for random LEO-GEO elliptic orbits."""
    rng = np.random.default_rng(2024)
    states = random_elliptic_states(rng, 12)
    x = states.copy()
    for _ in range(288):
        x = propagate(x, 100.0)
    for i in range(len(states)):
        reference = integrate(states[i], 288 * 100.0)
        error_mm = np.linalg.norm(x[i, :3] - reference[:3]) * 1e6
        assert error_mm <= 1.0, f"orbit {i}: {error_mm:.3f} mm"


def test_hyperbolic_states_propagate_correctly():
    rng = np.random.default_rng(7)
    r = rng.normal(size=(6, 3))
    r *= rng.uniform(6600.0, 20000.0, (6, 1)) / np.linalg.norm(r, axis=1, keepdims=True)
    v = rng.normal(size=(6, 3))
    escape = np.sqrt(2 * MU / np.linalg.norm(r, axis=1, keepdims=True))
    v *= rng.uniform(1.05, 3.0, (6, 1)) * escape / np.linalg.norm(v, axis=1, keepdims=True)
    states = np.concatenate([r, v], axis=1)
    out, degenerate = propagate_counted(states, 3000.0)
    assert not degenerate.any()
    for i in range(len(states)):
        assert np.linalg.norm(out[i, :3] - integrate(states[i], 3000.0)[:3]) < 1e-6  # km


def test_backward_propagation_inverts_forward():
    states = random_elliptic_states(np.random.default_rng(3), 20)
    back = propagate(propagate(states, 5000.0), -5000.0)
    np.testing.assert_allclose(back[:, :3], states[:, :3], atol=1e-8)
    np.testing.assert_allclose(back[:, 3:], states[:, 3:], atol=1e-11)


def test_batch_shape_and_zero_step():
    states = random_elliptic_states(np.random.default_rng(4), 6).reshape(2, 3, 6)
    out = propagate(states, 100.0)
    assert out.shape == (2, 3, 6)
    np.testing.assert_array_equal(propagate(states, 0.0), states)
    np.testing.assert_allclose(out[1, 2], propagate(states[1, 2], 100.0), rtol=0, atol=0)


def test_degenerate_states_are_finite_and_counted():
    states = np.array(
        [
            [0.0, 0.0, 0.0, 1.0, 0.0, 0.0],  # at the origin: no solution
            [7000.0, 0.0, 0.0, -7.0, 0.0, 0.0],  # radial: falls through the origin
            [1e-3, 0.0, 0.0, 0.0, 3000.0, 0.0],  # a 1e-7 s orbit around the origin
            [7000.0, 0.0, 0.0, 0.0, 7.5, 0.0],  # ordinary orbit
        ]
    )
    out, degenerate = propagate_counted(states, 2000.0)
    assert np.isfinite(out).all()
    assert degenerate.tolist() == [True, False, False, False]
    np.testing.assert_array_equal(out[0], [2000.0, 0, 0, 1.0, 0, 0])  # straight line
    # The radial fall is continued through the origin (the regularised two-body solution).
    energy = 0.5 * out[1, 3:] @ out[1, 3:] - MU / np.linalg.norm(out[1, :3])
    assert energy == pytest.approx(0.5 * 49.0 - MU / 7000.0, rel=1e-9)


def test_non_finite_input_is_rejected():
    with pytest.raises(ValueError, match="finite"):
        propagate(np.array([np.nan, 0, 0, 0, 7.5, 0]), 10.0)


@settings(max_examples=150, deadline=None)
@given(
    r=st.floats(6400.0, 50000.0),
    speed_ratio=st.floats(0.3, 2.5),
    direction=st.tuples(*[st.floats(-1.0, 1.0)] * 6),
    dt=st.floats(-20000.0, 20000.0),
)
def test_energy_and_angular_momentum_conserved(r, speed_ratio, direction, dt):
    d = np.asarray(direction)
    if np.linalg.norm(d[:3]) < 1e-3 or np.linalg.norm(d[3:]) < 1e-3:
        return
    pos = r * d[:3] / np.linalg.norm(d[:3])
    vel = speed_ratio * np.sqrt(MU / r) * d[3:] / np.linalg.norm(d[3:])
    h0 = np.cross(pos, vel)
    if np.linalg.norm(h0) < 1e-3 * r * np.linalg.norm(vel):  # near-radial: passes the origin
        return
    out, degenerate = propagate_counted(np.concatenate([pos, vel]), dt)
    assert np.isfinite(out).all()
    if degenerate:
        return
    energy = lambda s: 0.5 * s[3:] @ s[3:] - MU / np.linalg.norm(s[:3])  # noqa: E731
    e0, e1 = energy(np.concatenate([pos, vel])), energy(out)
    assert abs(e1 - e0) <= 1e-9 * max(abs(e0), MU / r)
    h1 = np.cross(out[:3], out[3:])
    np.testing.assert_allclose(h1, h0, rtol=0, atol=1e-9 * np.linalg.norm(h0))


def test_stumpff_series_and_closed_forms_agree():
    z = np.array([-1.0 - 1e-12, -1.0 + 1e-12, 1.0 - 1e-12, 1.0 + 1e-12])
    c, s = stumpff(z)
    np.testing.assert_allclose(c[0], c[1], rtol=1e-11)
    np.testing.assert_allclose(s[2], s[3], rtol=1e-11)
    c0, s0 = stumpff(np.array([0.0]))
    assert c0[0] == 0.5 and s0[0] == pytest.approx(1 / 6)


def test_elements_to_state_circular_and_elliptic():
    state = elements_to_state(7000.0, 0.0, 0.0, 0.0, 0.0, 0.0)  # equatorial circular
    np.testing.assert_allclose(state, [7000.0, 0, 0, 0, np.sqrt(MU / 7000.0), 0], atol=1e-12)
    sma, ecc, inc = 12000.0, 0.3, np.radians(63.4)
    perigee = elements_to_state(sma, ecc, inc, 1.0, 0.5, 0.5)  # arg_lat = argp: nu = 0
    r, v = perigee[:3], perigee[3:]
    assert np.linalg.norm(r) == pytest.approx(sma * (1 - ecc), rel=1e-13)
    assert v @ v == pytest.approx(MU * (2 / np.linalg.norm(r) - 1 / sma), rel=1e-13)
    h = np.cross(r, v)
    assert np.arccos(h[2] / np.linalg.norm(h)) == pytest.approx(inc, rel=1e-12)
    assert np.linalg.norm(h) == pytest.approx(np.sqrt(MU * sma * (1 - ecc**2)), rel=1e-13)


def test_elements_to_state_reproduces_vallado_example_2_6():
    """Vallado, *Fundamentals of Astrodynamics and Applications* (4th ed.), Example 2-6 (COE2RV):
    p = 11067.790 km, e = 0.83285, i = 87.87 deg, RAAN = 227.89 deg, argp = 53.38 deg,
    nu = 92.335 deg -> r = (6525.368, 6861.532, 6449.119) km, v = (4.902279, 5.533140,
    -1.975710) km/s, as printed (to the metre and mm/s). Every angle enters with its own sign,
    so a flipped sin(RAAN), cos(i) or argp/nu mix-up moves r by thousands of km."""
    p_km, ecc = 11067.790, 0.83285
    inc, raan, argp, nu = np.radians([87.87, 227.89, 53.38, 92.335])
    state = elements_to_state(p_km / (1 - ecc**2), ecc, inc, raan, argp, argp + nu, 398600.4418)
    np.testing.assert_allclose(state[:3], [6525.368, 6861.532, 6449.119], atol=2e-3)
    np.testing.assert_allclose(state[3:], [4.902279, 5.533140, -1.975710], atol=2e-6)


def test_site_rotation_with_earth():
    ecef = geodetic_to_ecef(np.radians([0.0, 45.0]), np.radians([0.0, 0.0]), np.array([0.0, 1.0]))
    np.testing.assert_allclose(ecef[0], [EARTH_RADIUS_KM, 0, 0])
    assert np.linalg.norm(ecef[1]) == pytest.approx(EARTH_RADIUS_KM + 1.0)
    np.testing.assert_allclose(ecef_to_eci(ecef, 0.0), ecef)
    quarter_turn_s = (np.pi / 2) / EARTH_ROTATION_RATE_RAD_S
    np.testing.assert_allclose(
        ecef_to_eci(ecef[0], quarter_turn_s), [0, EARTH_RADIUS_KM, 0], atol=1e-9
    )
    lonlat = eci_to_lon_lat_deg(ecef_to_eci(ecef, 1234.0, 0.3), 1234.0, 0.3)
    np.testing.assert_allclose(lonlat, [[0.0, 0.0], [0.0, 45.0]], atol=1e-9)


def elevation_rad(target: np.ndarray, site: np.ndarray) -> np.ndarray:
    """Elevation of targets [N, 3] above the local horizontal plane of a site [3]."""
    los = target - site
    up = site / np.linalg.norm(site)
    return np.arcsin(los @ up / np.linalg.norm(los, axis=1))


@pytest.mark.parametrize("min_elevation_deg", [0.0, 10.0, 30.0])
def test_visibility_sign_matches_elevation_for_ground_sites(min_elevation_deg):
    rng = np.random.default_rng(11)
    site = geodetic_to_ecef(np.radians(20.0), np.radians(-40.0), 0.0)
    directions = rng.normal(size=(4000, 3))
    targets = (directions / np.linalg.norm(directions, axis=1, keepdims=True)) * rng.uniform(
        6500.0, 45000.0, (4000, 1)
    )
    v = visibility_map(targets, site[None], np.radians(min_elevation_deg))[:, 0]
    el = elevation_rad(targets, site)
    clear = np.abs(el - np.radians(min_elevation_deg)) > 1e-9
    np.testing.assert_array_equal((v > 0)[clear], (el > np.radians(min_elevation_deg))[clear])


@pytest.mark.parametrize("min_elevation_deg", [0.0, 10.0])
def test_visibility_agrees_with_pymap3d_elevation(min_elevation_deg):
    """Topocentric elevation from an independent library (pymap3d's ``ecef2aer`` on a sphere
    of our radius): ``v > 0`` exactly when the elevation clears the limit, and our site
    position is pymap3d's geodetic-to-ECEF of the same site."""
    pymap3d = pytest.importorskip("pymap3d")
    sphere = pymap3d.Ellipsoid(EARTH_RADIUS_KM * 1e3, EARTH_RADIUS_KM * 1e3, name="sphere")
    lat, lon = 35.0, 140.0
    site = geodetic_to_ecef(np.radians(lat), np.radians(lon), 0.0)
    np.testing.assert_allclose(
        np.array(pymap3d.geodetic2ecef(lat, lon, 0.0, ell=sphere)) / 1e3, site, atol=1e-9
    )
    rng = np.random.default_rng(5)
    directions = rng.normal(size=(3000, 3))
    targets = directions / np.linalg.norm(directions, axis=1, keepdims=True)
    targets *= rng.uniform(6800.0, 42000.0, (3000, 1))
    _, el_deg, _ = pymap3d.ecef2aer(*(targets.T * 1e3), lat, lon, 0.0, ell=sphere, deg=True)
    np.testing.assert_allclose(np.degrees(elevation_rad(targets, site)), el_deg, atol=1e-7)
    v = visibility_map(targets, site[None], np.radians(min_elevation_deg))[:, 0]
    clear = np.abs(el_deg - min_elevation_deg) > 1e-6
    np.testing.assert_array_equal((v > 0)[clear], (el_deg > min_elevation_deg)[clear])


def test_visibility_is_eq_5_3():
    r1 = np.array([[7000.0, 100.0, -300.0]])
    r2 = np.array([[0.0, 8000.0, 500.0]])
    expected = (
        np.arccos(EARTH_RADIUS_KM / np.linalg.norm(r1))
        + np.arccos(EARTH_RADIUS_KM / np.linalg.norm(r2))
        - np.arccos((r1 @ r2.T)[0, 0] / (np.linalg.norm(r1) * np.linalg.norm(r2)))
    )
    assert visibility_map(r1, r2)[0, 0] == pytest.approx(expected, rel=1e-14)
    sites = geodetic_to_ecef(np.zeros(3), np.radians([0.0, 90.0, 180.0]), np.zeros(3))
    overhead = np.array([[7000.0, 0.0, 0.0]])
    assert visibility_map(overhead, sites).shape == (1, 3)
    assert list(visibility_map(overhead, sites)[0] > 0) == [True, False, False]


def test_subsurface_positions_are_never_visible():
    sites = geodetic_to_ecef(np.zeros(1), np.zeros(1), np.zeros(1))
    inside = np.array([[6000.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    v = visibility_map(inside, sites)
    assert np.isfinite(v).all() and (v <= 0).all()


def test_physics_and_estimation_import_no_rl_library():
    code = (
        "import sys; import ssa_marl.physics, ssa_marl.estimation; "
        "bad = [m for m in ('gymnasium', 'pettingzoo', 'torch', 'stable_baselines3') "
        "if m in sys.modules]; print(bad); assert not bad"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


# --------------------------------------------------------------------------------------------
# Propagators: J2


def j2_rhs(_t: float, y: np.ndarray) -> np.ndarray:
    return np.concatenate([y[3:], j2_acceleration(y[:3])])


def test_j2_acceleration_is_the_gradient_of_the_j2_potential():
    """Oracle: central differences of V = mu/r (1 - J2 (Re/r)^2 (3 z^2/r^2 - 1) / 2)."""

    def potential(p):
        r = np.linalg.norm(p)
        return MU / r * (1 - EARTH_J2 * (EARTH_RADIUS_KM / r) ** 2 * (3 * p[2] ** 2 / r**2 - 1) / 2)

    rng = np.random.default_rng(3)
    for p in rng.normal(size=(20, 3)) * 4000 + np.array([0, 0, 0]):
        p = p / np.linalg.norm(p) * rng.uniform(6600, 42000)
        h = 1e-3
        grad = [(potential(p + h * e) - potential(p - h * e)) / (2 * h) for e in np.eye(3)]
        np.testing.assert_allclose(j2_acceleration(p), grad, rtol=1e-7)


def test_j2_step_matches_a_tight_integrator_to_metres():
    rng = np.random.default_rng(4)
    states = random_elliptic_states(rng, 30)
    moved, degenerate = j2(states, 100.0)
    assert not degenerate.any()
    reference = np.array([
        solve_ivp(j2_rhs, (0, 100.0), s, method="DOP853", rtol=1e-12, atol=1e-12).y[:, -1]
        for s in states
    ])  # fmt: skip
    assert np.abs(moved[:, :3] - reference[:, :3]).max() < 1e-3  # km: a metre
    assert np.abs(moved[:, 3:] - reference[:, 3:]).max() < 1e-6  # km/s: a mm/s
    kepler, _ = propagate_counted(states, 100.0)
    assert np.abs(moved[:, :3] - kepler[:, :3]).max() > 1e-2  # J2 is not two-body


def test_j2_regresses_the_node_as_published():
    """Secular nodal rate dRAAN/dt = -3/2 n J2 (Re/p)^2 cos(i) (Vallado Eq. 9-41): a 700 km
    sun-synchronous orbit (i = 98.19 deg) precesses about +0.9856 deg per day."""
    sma, inc = EARTH_RADIUS_KM + 700.0, np.radians(98.19)
    state = elements_to_state(sma, 0.0, inc, 0.0, 0.0, 0.0)
    period = 2 * np.pi * np.sqrt(sma**3 / MU)
    orbits = 15
    y = state
    for _ in range(60 * orbits):
        y, _ = j2(y, period / 60)
    h = np.cross(y[:3], y[3:])
    raan = np.arctan2(h[0], -h[1])
    expected = -1.5 * np.sqrt(MU / sma**3) * EARTH_J2 * (EARTH_RADIUS_KM / sma) ** 2 * np.cos(inc)
    assert raan / (orbits * period) == pytest.approx(expected, rel=0.02)
    assert np.degrees(expected) * 86400 == pytest.approx(0.9856, abs=0.01)


def test_propagators_flag_degenerate_states_and_keep_batch_shape():
    states = np.array([[7000.0, 0, 0, 0, 7.5, 0], [0, 0, 0, 1, 0, 0]])
    for propagate_fn in (propagator(name) for name in PROPAGATORS):
        moved, degenerate = propagate_fn(states, 100.0)
        assert moved.shape == states.shape and degenerate.tolist() == [False, True]
        np.testing.assert_allclose(moved[1], [100, 0, 0, 1, 0, 0])
        with pytest.raises(ValueError, match="finite"):
            propagate_fn(np.full((1, 6), np.nan), 1.0)
    batch = random_elliptic_states(np.random.default_rng(5), 6).reshape(2, 3, 6)
    assert j2(batch, 50.0)[0].shape == (2, 3, 6)
    np.testing.assert_array_equal(j2(batch, 0.0)[0], batch)


def test_the_compiled_kepler_kernel_agrees_with_numpy_to_1e_12():
    pytest.importorskip("numba")
    from ssa_marl.physics import kepler, kernels

    rng = np.random.default_rng(3)
    radius = rng.uniform(6500.0, 45000.0, 4000)
    direction = rng.normal(size=(4000, 3))
    position = direction / np.linalg.norm(direction, axis=1, keepdims=True) * radius[:, None]
    speed = np.sqrt(MU / radius) * rng.uniform(0.2, 1.6, 4000)  # up to hyperbolic
    velocity = rng.normal(size=(4000, 3))
    velocity *= (speed / np.linalg.norm(velocity, axis=1))[:, None]
    states = np.concatenate([position, velocity], axis=1)
    states[:5, :3] = 0.0  # at the origin: degenerate
    states[5:10, 3:] *= 1e4  # far hyperbolic: degenerate on long steps
    results = {}
    for name in ("numpy", "numba"):
        previous = kernels.set_kernel(name)
        try:
            results[name] = [
                kepler.propagate_counted(states, dt) for dt in (100.0, -3000.0, 86400.0)
            ]
        finally:
            kernels.set_kernel(previous)
    for (a, flags_a), (b, flags_b) in zip(results["numpy"], results["numba"], strict=True):
        assert np.array_equal(flags_a, flags_b) and flags_a[:5].all() and flags_a.mean() < 0.1
        scale = np.linalg.norm(a[:, :3], axis=1)[:, None], np.linalg.norm(a[:, 3:], axis=1)[:, None]
        assert (np.abs(a[:, :3] - b[:, :3]) <= 1e-12 * scale[0]).all()
        assert (np.abs(a[:, 3:] - b[:, 3:]) <= 1e-12 * scale[1]).all()
    with pytest.raises(ValueError, match="kernel must be one of numpy, numba"):
        kernels.set_kernel("fortran")
