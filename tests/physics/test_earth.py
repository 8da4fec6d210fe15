"""Earth models: WGS84 sites and elevations against pymap3d, sidereal time against sgp4 and
Vallado's worked example, the epoch key, and the dissertation model kept as it was."""

from __future__ import annotations

import datetime

import numpy as np
import pytest

from ssa_marl.physics.earth import EarthModel, gmst_rad, julian_date, wgs84_to_ecef
from ssa_marl.physics.frames import rotate_z
from ssa_marl.scenario import ScenarioError, load_scenario
from ssa_marl.sim.world import initial_world

pymap3d = pytest.importorskip("pymap3d")


def test_wgs84_sites_agree_with_pymap3d():
    rng = np.random.default_rng(0)
    lat, lon, alt = rng.uniform(-90, 90, 200), rng.uniform(-180, 180, 200), rng.uniform(0, 5, 200)
    ours = wgs84_to_ecef(np.radians(lat), np.radians(lon), alt)
    theirs = np.stack(pymap3d.geodetic2ecef(lat, lon, alt * 1e3), axis=-1) / 1e3
    np.testing.assert_allclose(ours, theirs, atol=1e-9)  # km: a micrometre


def test_sidereal_angle_matches_vallado_example_3_5_and_sgp4():
    """Vallado Example 3-5: 1992 August 20, 12:14 UT1 -> GMST 152.578787886 deg."""
    jd = julian_date(datetime.datetime(1992, 8, 20, 12, 14))
    assert np.degrees(gmst_rad(jd)) == pytest.approx(152.578787886, abs=1e-6)
    from sgp4.propagation import gstime  # an independent implementation of IAU 1982

    for jd in np.linspace(2433282.5, 2470000.5, 37):
        assert gmst_rad(jd) == pytest.approx(gstime(jd), abs=1e-9)


@pytest.mark.parametrize(("alt_km", "min_el"), [(0.0, 0.0), (2.0, 10.0), (0.5, 5.0)])
def test_wgs84_visibility_is_the_true_elevation_for_any_site(alt_km, min_el):
    epoch = datetime.datetime(2024, 6, 1, tzinfo=datetime.timezone.utc)
    lat, lon = 51.2, -0.6
    earth = EarthModel.build("wgs84", [lat], [lon], [alt_km], greenwich_angle_deg=0.0,
                             epoch=epoch, min_elevation_deg=min_el)  # fmt: skip
    rng = np.random.default_rng(1)
    d = rng.normal(size=(3000, 3))
    targets = d / np.linalg.norm(d, axis=1, keepdims=True) * rng.uniform(6700, 9000, (3000, 1))
    t = 1234.0
    v = earth.visibility(targets, t)[:, 0]
    ecef = rotate_z(targets, -earth.rotation_angle_rad(t))
    _, el, _ = pymap3d.ecef2aer(*(ecef.T * 1e3), lat, lon, alt_km * 1e3, deg=True)
    np.testing.assert_allclose(np.degrees(v) + min_el, el, atol=1e-7)
    clear = np.abs(el - min_el) > 1e-6
    np.testing.assert_array_equal((v > 0)[clear], (el > min_el)[clear])
    assert (v > 0).any() and (v <= 0).any()


def test_epoch_key_and_the_wgs84_scenario():
    with pytest.raises(ScenarioError, match="wgs84 needs the top-level epoch"):
        load_scenario("action_masking_study_corrected", {"earth.model": "wgs84"})
    with pytest.raises(ScenarioError, match="ISO 8601"):
        load_scenario("action_masking_study_corrected", {"epoch": "June 1st"})
    s = load_scenario("action_masking_study_corrected", {"earth.model": "wgs84",
                      "epoch": "2024-06-01T06:00:00+06:00", "targets.count": 5})  # fmt: skip
    assert s.epoch == "2024-06-01T00:00:00Z"
    assert load_scenario(s.to_dict()) == s
    config = initial_world(s, np.random.default_rng(0)).config
    jd = julian_date(datetime.datetime(2024, 6, 1))
    assert config.earth.angle_at_zero_rad == pytest.approx(gmst_rad(jd))
    assert config.earth.rotation_rate_rad_s == 7.292115e-5


def test_the_dissertation_earth_is_the_turning_sphere_of_eq_5_3():
    s = load_scenario("action_masking_study", {"greenwich_angle_deg": 30.0, "targets.count": 3})
    earth = initial_world(s, np.random.default_rng(0)).config.earth
    assert earth.name == "dissertation" and earth.rotation_rate_rad_s == 7.27e-5
    assert earth.angle_at_zero_rad == pytest.approx(np.radians(30.0))
    np.testing.assert_allclose(np.linalg.norm(earth.site_ecef_km, axis=1), 6378.1363)


@pytest.mark.parametrize("kernel", ["numpy", "numba"])
def test_on_the_sphere_a_site_above_the_ground_masks_by_its_topocentric_elevation(kernel):
    """The issue's case: a site 2 km up, a 10 deg mask, a target at 9.7 deg is not seen (Eq. 5.3
    applied the mask from the geometric horizon and saw it); ground sites keep Eq. 5.3 exactly."""
    if kernel == "numba":
        pytest.importorskip("numba")
    from ssa_marl.physics.kernels import physics_kernels
    from ssa_marl.physics.visibility import visibility_map

    earth = EarthModel.build("dissertation", [0.0, 20.0], [0.0, 30.0], [2.0, 0.0],
                             greenwich_angle_deg=15.0, epoch=None, min_elevation_deg=10.0,
                             kernels=physics_kernels(kernel))  # fmt: skip
    sites, up = earth.sites_eci(500.0)
    east = np.cross([0.0, 0.0, 1.0], up[0])
    east /= np.linalg.norm(east)
    elevations = np.radians([9.7, 9.99, 10.01, 10.3, 45.0])
    targets = sites[0] + 1500.0 * (
        np.cos(elevations)[:, None] * east + np.sin(elevations)[:, None] * up[0]
    )
    values = earth.visibility(targets, 500.0)
    np.testing.assert_allclose(values[:, 0], elevations - np.radians(10.0), atol=1e-12)
    assert (values[:, 0] > 0).tolist() == [False, False, True, True, True]
    eq_5_3 = visibility_map(targets, sites[0][None], np.radians(10.0))[:, 0]
    assert eq_5_3[0] > 0  # the dissertation's formula saw the 9.7 deg target
    ground = visibility_map(targets, sites[1][None], np.radians(10.0))[:, 0]
    np.testing.assert_allclose(values[:, 1], ground, rtol=1e-12, atol=1e-15)  # unchanged
