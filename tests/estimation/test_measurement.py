"""Measurement models: geometry against pymap3d and finite differences, the unscented update
against filterpy, angle wrapping, re-initialisation, and the models in the world."""

from __future__ import annotations

import numpy as np
import pytest
from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter

from ssa_marl.estimation import UKFBank
from ssa_marl.estimation.measurement import measurement_model, site_frames, wrap_angle
from ssa_marl.physics import EARTH_RADIUS_KM, elements_to_state, geodetic_to_ecef
from ssa_marl.physics.constants import EARTH_ROTATION_RATE_RAD_S
from ssa_marl.physics.frames import ecef_to_eci
from ssa_marl.physics.kepler import propagate
from ssa_marl.scenario import load_scenario
from ssa_marl.sim.world import initial_world, transition

RADAR = measurement_model("range_az_el", (0.02, 2e-4, 2e-4, 1e-5), range_rate=True)
OPTICAL = measurement_model("ra_dec", (1e-5, 1e-5))


def frame_at(lat: float, lon: float, t: float = 0.0):
    ecef = geodetic_to_ecef(np.radians(lat), np.radians(lon), 0.0)
    eci = ecef_to_eci(ecef[None], t)
    return site_frames(eci, EARTH_ROTATION_RATE_RAD_S, eci / np.linalg.norm(eci))[0]


def targets(count: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return elements_to_state(
        rng.uniform(6800, 8000, count), 0.0, rng.uniform(0, np.pi, count),
        rng.uniform(0, 2 * np.pi, count), 0.0, rng.uniform(0, 2 * np.pi, count),
    )  # fmt: skip


def test_range_azimuth_elevation_agree_with_pymap3d():
    pymap3d = pytest.importorskip("pymap3d")
    sphere = pymap3d.Ellipsoid(EARTH_RADIUS_KM * 1e3, EARTH_RADIUS_KM * 1e3, name="sphere")
    lat, lon = 28.5, -80.6
    site = frame_at(lat, lon)  # t = 0: ECI = ECEF
    x = targets(500)
    z = RADAR.h(x, site)
    az, el, rng = pymap3d.ecef2aer(*(x[:, :3].T * 1e3), lat, lon, 0.0, ell=sphere, deg=True)
    az, el = np.radians(az), np.radians(el)
    np.testing.assert_allclose(z[:, 0], rng / 1e3, rtol=1e-12)
    np.testing.assert_allclose(wrap_angle(z[:, 1] - az), 0, atol=1e-9)
    np.testing.assert_allclose(z[:, 2], el, atol=1e-9)


def test_range_rate_is_the_time_derivative_of_range():
    h = 0.05  # s
    site_at = [frame_at(-20.0, 130.0, t) for t in (1000.0 - h, 1000.0, 1000.0 + h)]
    x = targets(50, seed=1)
    before, after = propagate(x, -h), propagate(x, h)
    numeric = (RADAR.h(after, site_at[2])[:, 0] - RADAR.h(before, site_at[0])[:, 0]) / (2 * h)
    np.testing.assert_allclose(RADAR.h(x, site_at[1])[:, 3], numeric, atol=1e-6)


def test_right_ascension_declination_point_along_the_line_of_sight():
    site = frame_at(40.0, 10.0, 5000.0)
    x = targets(200, seed=2)
    ra, dec = OPTICAL.h(x, site).T
    direction = np.stack([np.cos(dec) * np.cos(ra), np.cos(dec) * np.sin(ra), np.sin(dec)], 1)
    los = x[:, :3] - site.position
    np.testing.assert_allclose(
        direction, los / np.linalg.norm(los, axis=1, keepdims=True), atol=1e-12
    )
    assert ((ra >= 0) & (ra < 2 * np.pi)).all()


def filterpy_update(x, P, z, model, site):
    """One update with filterpy 2.0's UKF (its sigma points at x, P; angle-aware mean)."""
    points = MerweScaledSigmaPoints(6, alpha=1e-3, beta=2.0, kappa=-3.0)

    def z_mean(sigmas, weights):
        return sigmas[0] + weights @ model.residual(sigmas, sigmas[0])

    ukf = UnscentedKalmanFilter(6, model.dim, 100.0, hx=lambda s: model.h(s, site),
                                fx=lambda s, dt: s, points=points, z_mean_fn=z_mean,
                                residual_z=model.residual)  # fmt: skip
    ukf.x, ukf.P, ukf.R = x.copy(), P.copy(), model.R
    ukf.sigmas_f = points.sigma_points(x, P)
    ukf.update(z)
    return ukf.x, ukf.P


@pytest.mark.parametrize("model", [RADAR, OPTICAL], ids=["radar", "optical"])
def test_unscented_update_matches_filterpy(model):
    site = frame_at(10.0, 0.0)
    truth = np.array([[7000.0, 300.0, 1200.0, -1.0, 7.0, 1.5]])
    P = np.diag([4.0, 9.0, 1.0, 1e-5, 4e-6, 1e-6])
    P[0, 1] = P[1, 0] = 2.0
    x = truth + np.array([[1.0, -2.0, 0.5, 1e-3, -1e-3, 0.0]])
    bank = UKFBank(x, P[None], np.zeros((6, 6)), alpha=1e-3, beta=2.0, kappa=-3.0)
    z = model.measure(truth, site, np.random.default_rng(0))
    bank.update_nonlinear([0], z, model, site)
    ref_x, ref_P = filterpy_update(x[0], P, z[0], model, site)
    np.testing.assert_allclose(bank.x[0], ref_x, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(bank.P[0], ref_P, rtol=1e-6, atol=1e-12)
    assert np.trace(bank.P[0, :3, :3]) < np.trace(P[:3, :3])
    assert np.linalg.norm(bank.x[0, :3] - truth[0, :3]) < np.linalg.norm(x[0, :3] - truth[0, :3])


def test_azimuth_and_right_ascension_residuals_wrap():
    """A target just east of north (az ~ 0) measured just west of it (az ~ 2 pi): a small
    innovation, not a jump of 2 pi."""
    site = frame_at(0.0, 0.0)
    north = site.position + 800.0 * (site.enu[1] + 0.7 * site.enu[2])
    truth = np.concatenate([north, [0.0, 0.0, 7.5]])[None]
    z = RADAR.h(truth, site)
    assert z[0, 1] < 1e-9 or z[0, 1] > 2 * np.pi - 1e-9
    for shift in (-1e-4, 1e-4):
        measured = z.copy()
        measured[0, 1] = (z[0, 1] + shift) % (2 * np.pi)
        P = np.diag([1.0, 1.0, 1.0, 1e-6, 1e-6, 1e-6])
        bank = UKFBank(truth, P[None], np.zeros((6, 6)), alpha=1e-3, beta=2.0, kappa=-3.0)
        bank.update_nonlinear([0], measured, RADAR, site)
        assert np.linalg.norm(bank.x[0, :3] - truth[0, :3]) < 0.2  # km: 800 km x 1e-4 rad


def test_failed_updates_reinitialise_from_range_but_never_from_angles(monkeypatch):
    import ssa_marl.estimation.ukf as ukf

    site = frame_at(0.0, 0.0)
    truth = np.array([[site.position[0] + 900.0, 200.0, 300.0, 0.0, 7.5, 0.0]])
    P = np.diag([1.0, 1.0, 1.0, 1e-6, 1e-6, 1e-6])[None]
    rebuilt = RADAR.reinitialise(RADAR.h(truth, site), truth + 5.0, P, site)
    np.testing.assert_allclose(rebuilt[0][0, :3], truth[0, :3], atol=1e-9)  # from the range
    np.testing.assert_array_equal(rebuilt[0][0, 3:], truth[0, 3:] + 5.0)  # velocity: prior
    assert OPTICAL.reinitialise(OPTICAL.h(truth, site), truth, P, site) is None
    # a failed update (non-finite gain) takes those paths and is counted
    monkeypatch.setattr(ukf, "solve_symmetric", lambda S, *rhs: [b * np.nan for b in rhs])
    for model, reinitialised in ((RADAR, True), (OPTICAL, False)):
        bank = UKFBank(truth + 5.0, P, np.zeros((6, 6)), alpha=1e-3, beta=2, kappa=-3)
        bank.update_nonlinear([0], model.h(truth, site), model, site)
        assert bank.reinitialisations[0] == int(reinitialised)
        assert bank.rejected_updates[0] == int(not reinitialised)
        expected = rebuilt[0] if reinitialised else truth + 5.0
        np.testing.assert_allclose(bank.x, expected, atol=1e-9)


def mixed_network(**extra):
    radar = {"model": "range_az_el", "noise_std": [0.05, 3e-4, 3e-4, 1e-5], "range_rate": True}
    optical = {"model": "ra_dec", "noise_std": [2e-5, 2e-5]}
    overrides = {"targets.count": 30, "horizon_steps": 40, "sensors.sites[0].measurement": radar,
                 "sensors.sites[1].measurement": optical, **extra}  # fmt: skip
    return load_scenario("action_masking_study_corrected", overrides)


def test_a_mixed_radar_optical_full_state_network_tracks_and_fuses():
    scenario = mixed_network()
    rng = np.random.default_rng(3)
    state = initial_world(scenario, rng)
    models = [m.name for m in state.config.measurement_models]
    assert models == ["range_az_el", "ra_dec", "full_state"] and not state.config.full_state_only
    measured_by = {name: 0 for name in models}
    while not state.done:
        visible = state.est_visibility > 0
        # every sensor on the same visible target where possible: fusion of several models
        common = np.flatnonzero(visible.all(axis=1))
        pick = [int(common[0]) + 1 if common.size else
                (int(np.flatnonzero(visible[:, m])[0]) + 1 if visible[:, m].any() else 0)
                for m in range(3)]  # fmt: skip
        before = state.bank.P.copy()
        state, events = transition(state, np.array(pick), rng)
        for m, name in enumerate(models):
            measured_by[name] += int(events.active[m] and not events.failed[m])
        n = np.flatnonzero(events.measured)
        assert (np.trace(events.posterior_covariance[n, :3, :3], axis1=1, axis2=2)
                <= np.trace(before[n, :3, :3], axis1=1, axis2=2) + 1e-9).all()  # fmt: skip
    assert min(measured_by.values()) > 0
    errors = np.linalg.norm(state.bank.x[:, :3] - state.truth[:, :3], axis=1)
    assert np.median(errors) < 5.0  # km
    assert state.bank.rejected_updates.sum() == 0


def test_the_schema_offers_exactly_the_implemented_models():
    from ssa_marl.estimation.measurement import MODELS
    from ssa_marl.scenario.kinds import MEASURED_COMPONENTS

    assert tuple(MEASURED_COMPONENTS) == MODELS
    for name, size in MEASURED_COMPONENTS.items():
        assert measurement_model(name, (1.0,) * size).dim == size


def test_full_state_only_networks_keep_the_closed_form_path():
    scenario = load_scenario("action_masking_study_corrected", {"targets.count": 5})
    state = initial_world(scenario, np.random.default_rng(0))
    assert state.config.full_state_only
    np.testing.assert_allclose(state.config.measurement_models[0].R, state.config.R)
