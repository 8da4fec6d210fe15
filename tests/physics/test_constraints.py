"""The sensors' constraints: the edges of a radar's range and field of regard, an optical site's
darkness, sunlit targets and solar exclusion, each against its definition computed here on its
own; and in the world, every measurement an optical site makes is made at night of a sunlit
target, by astropy's Sun."""

from __future__ import annotations

import numpy as np
import pytest

from ssa_marl.physics.constraints import (
    OpticalSites,
    RadarSites,
    SensorConstraints,
    azimuth_elevation_rad,
    east_north,
)
from ssa_marl.physics.earth import EarthModel
from ssa_marl.physics.sun import AU_KM


def earth(lat=(40.0,), lon=(-100.0,)):
    from datetime import datetime

    return EarthModel.build("wgs84", list(lat), list(lon), [0.0] * len(lat), greenwich_angle_deg=0,
                            epoch=datetime(2024, 1, 1), min_elevation_deg=0.0)  # fmt: skip


def looking(model, azimuth_deg, elevation_deg, range_km, site=0):
    """ECI points at the given azimuths, elevations and ranges from a site, at t = 0."""
    position, up = (v[site] for v in model.sites_eci(0.0))
    east, north = east_north(up)
    az, el = np.radians(azimuth_deg), np.radians(elevation_deg)
    direction = (np.cos(el)[:, None] * (np.sin(az)[:, None] * east + np.cos(az)[:, None] * north)
                 + np.sin(el)[:, None] * up)  # fmt: skip
    return position + np.asarray(range_km, float)[:, None] * direction


def test_azimuth_elevation_round_trip():
    model = earth()
    az = np.array([0.0, 45.0, 135.0, 270.0, 359.0])
    el = np.array([5.0, 30.0, 60.0, 89.0, 12.0])
    points = looking(model, az, el, [500.0, 1000.0, 2000.0, 800.0, 3000.0])
    site, up = model.sites_eci(0.0)
    r, azimuth, elevation = azimuth_elevation_rad(site, up, points)
    np.testing.assert_allclose(r[:, 0], [500.0, 1000.0, 2000.0, 800.0, 3000.0])
    wrapped = np.mod(np.degrees(azimuth[:, 0]) - az + 180.0, 360.0) - 180.0
    np.testing.assert_allclose(wrapped, 0.0, atol=1e-9)
    np.testing.assert_allclose(np.degrees(elevation[:, 0]), el, atol=1e-9)


def test_a_radar_s_range_and_field_of_regard_edges():
    model = earth()
    radar = RadarSites(sites=np.array([0]), min_range_km=np.array([300.0]),
                       max_range_km=np.array([3000.0]),
                       azimuth_rad=np.radians([[300.0, 60.0]]),  # wraps through north
                       elevation_rad=np.radians([[10.0, 80.0]]))  # fmt: skip
    constraints = SensorConstraints(radar=radar)
    eps = 1e-6
    cases = [  # (azimuth, elevation, range, allowed)
        (0.0, 45.0, 1000.0, True),
        (0.0, 45.0, 300.0 - 1e-3, False), (0.0, 45.0, 300.0 + 1e-3, True),
        (0.0, 45.0, 3000.0 + 1e-3, False), (0.0, 45.0, 3000.0 - 1e-3, True),
        (60.0 - eps, 45.0, 1000.0, True), (60.0 + 1e-4, 45.0, 1000.0, False),
        (300.0 + 1e-4, 45.0, 1000.0, True), (300.0 - 1e-4, 45.0, 1000.0, False),
        (180.0, 45.0, 1000.0, False),
        (0.0, 10.0 - 1e-4, 1000.0, False), (0.0, 10.0 + 1e-4, 1000.0, True),
        (0.0, 80.0 + 1e-4, 1000.0, False), (0.0, 80.0 - 1e-4, 1000.0, True),
    ]  # fmt: skip
    az, el, rng, expected = (np.array(c) for c in zip(*cases, strict=True))
    allowed = constraints.allowed(model, looking(model, az, el, rng), 0.0)[:, 0]
    assert allowed.tolist() == expected.tolist()


def test_a_phased_array_face_is_a_cone_about_its_boresight():
    model = earth()
    face = np.radians([[180.0, 30.0, 60.0]])  # facing south, 30 deg up, 60 deg half-angle
    radar = RadarSites(sites=np.array([0]), min_range_km=np.array([0.0]),
                       max_range_km=np.array([np.inf]), face_rad=face)  # fmt: skip
    constraints = SensorConstraints(radar=radar)
    az = np.array([180.0, 180.0, 180.0, 120.0 - 1e-3, 240.0 + 1e-3, 0.0])
    el = np.array([30.0, 89.0 + 1e-3, 89.0 - 1e-3, 30.0, 30.0, 60.0])
    allowed = constraints.allowed(model, looking(model, az, el, np.full(6, 1000.0)), 0.0)[:, 0]
    # 89 deg up is 59 deg from the boresight; 60 deg of azimuth at 30 deg elevation is less
    # than 60 deg of arc, so a point a little beyond it is still inside: check with the angle
    site, up = (v[0] for v in model.sites_eci(0.0))
    east, north = east_north(up)
    boresight = np.cos(face[0, 1]) * (np.sin(face[0, 0]) * east + np.cos(face[0, 0]) * north)
    boresight += np.sin(face[0, 1]) * up
    lines = looking(model, az, el, np.full(6, 1000.0)) - site
    cosine = lines @ boresight / np.linalg.norm(lines, axis=1)
    expected = np.degrees(np.arccos(np.clip(cosine, -1, 1))) <= 60.0
    assert allowed.tolist() == expected.tolist() and expected.any() and not expected.all()


def test_an_optical_site_needs_darkness_a_sunlit_target_and_the_sun_away():
    model = earth(lat=(0.0, 0.0), lon=(0.0, 180.0))  # two sites, half a world apart
    sites, up = model.sites_eci(0.0)
    sun = AU_KM * up[0]  # noon at site 0, midnight at site 1
    constraints = _with_sun(
        SensorConstraints(optical=OpticalSites.at(np.array([0, 1])), epoch_jd=2460310.5), sun
    )
    side = np.cross(up[1], [0.0, 0.0, 1.0])
    targets = np.stack([
        sites[1] + 1000.0 * up[1],  # straight up at midnight: in the Earth's shadow
        sites[1] + 8000.0 * side,  # beside the shadow, 90 deg from the Sun: observable
        sites[1] + 20000.0 * up[0] + 7000.0 * side,  # sunlit, but 19 deg from the Sun
    ])  # fmt: skip
    allowed = constraints.allowed(model, targets, 0.0)
    assert allowed[:, 0].tolist() == [False, False, False]  # daylight: nothing
    assert allowed[:, 1].tolist() == [False, True, False]
    # Each rule alone: the same targets with darkness, the shadow or the exclusion relaxed.
    o = OpticalSites.at(np.array([1]))
    relaxed = {
        "exclusion": OpticalSites(o.sites, o.max_sun_elevation_rad, np.zeros(1),
                                  o.min_illumination, o.shadow),
        "shadow": OpticalSites(o.sites, o.max_sun_elevation_rad, o.solar_exclusion_rad,
                               np.zeros(1), o.shadow),
        "darkness": OpticalSites(o.sites, np.radians([90.0]), o.solar_exclusion_rad,
                                 o.min_illumination, o.shadow),
    }  # fmt: skip
    expected = {"exclusion": [False, True, True], "shadow": [True, True, False],
                "darkness": [False, True, False]}  # fmt: skip
    for name, sites_ in relaxed.items():
        only = _with_sun(SensorConstraints(optical=sites_, epoch_jd=2460310.5), sun)
        assert only.allowed(model, targets, 0.0)[:, 1].tolist() == expected[name], name
    daylight = _with_sun(SensorConstraints(optical=relaxed["darkness"], epoch_jd=0.0), -sun)
    assert daylight.allowed(model, targets[1:2], 0.0)[0, 1]  # any Sun elevation allowed


def _with_sun(constraints: SensorConstraints, sun: np.ndarray) -> SensorConstraints:
    """The constraints with the Sun fixed at ``sun`` in the inertial frame (for geometry)."""

    class Fixed(SensorConstraints):
        def sun_km(self, earth, time_s):
            return sun

    return Fixed(constraints.optical, constraints.radar, constraints.epoch_jd)


def test_constraints_are_off_in_every_bundled_scenario_but_the_public_catalogue():
    from ssa_marl.scenario import bundled_scenarios, load_scenario
    from ssa_marl.sim.config import WorldConfig

    for name in bundled_scenarios():
        constraints = WorldConfig.from_scenario(load_scenario(name)).constraints
        if name == "public_catalogue_study":
            assert len(constraints.optical.sites) == 5 and len(constraints.radar.sites) == 12
        else:
            assert constraints is None, name  # the results of earlier versions stand


OPTICAL = {"kind": "optical", "shadow": "cylindrical"}
CONSTRAINED = {
    "epoch": "2006-06-26T04:00:00Z",  # night falls at Socorro and Maui, day breaks at Diego Garcia
    "horizon_steps": 72,
    "sensors.sites[0].constraints": {"kind": "radar", "max_range_km": 5000.0},
    "sensors.sites[1].constraints": {"kind": "radar", "max_range_km": 40000.0,
                                     "elevation_deg": [10.0, 85.0]},
    **{f"sensors.sites[{i}].constraints": OPTICAL for i in (2, 3, 4)},
}  # fmt: skip


def test_every_measurement_in_the_world_obeys_the_constraints_by_astropy_s_sun():
    """What the issue measured: 134 of 151 optical measurements in daylight or of a target in
    the umbra, unconstrained. Constrained: what the world calls visible from an optical site,
    and so every measurement it makes, is at night of a sunlit target by an independent Sun
    and geometry; and the night and the shadow did hide targets the horizon alone would show."""
    pytest.importorskip("astropy")
    import astropy.units as u
    from astropy.coordinates import AltAz, EarthLocation, get_sun
    from astropy.time import Time
    from astropy.utils import iers

    import ssa_marl

    iers.conf.auto_download = False
    scenario = ssa_marl.load_scenario("tle_catalogue_study", CONSTRAINED)
    env = ssa_marl.parallel_env(scenario)
    observations, _ = env.reset(seed=3)
    cfg = env.world.config
    rng = np.random.default_rng(0)
    epoch = Time("2006-06-26T04:00:00", scale="utc")
    places = [EarthLocation(lat=s.lat_deg * u.deg, lon=s.lon_deg * u.deg, height=s.alt_km * u.km)
              for s in scenario.sensors.sites]  # fmt: skip
    measured = {"optical": 0, "radar": 0}
    hidden = 0  # optical pairs above the elevation mask that the night or the shadow hid
    while env.agents:
        world = env.world
        truth, time_s = world.truth[:, :3], world.time_s
        horizon = cfg.earth.visibility(truth, time_s) > 0  # the elevation mask alone
        visible = world.true_visibility > 0
        when = epoch + time_s * u.s
        sun = get_sun(when)
        s = sun.cartesian.xyz.to_value("km")  # GCRS: 0.09 deg from the world's frame in 2006
        along = truth @ s / np.linalg.norm(s)
        across = np.linalg.norm(truth - along[:, None] * s / np.linalg.norm(s), axis=1)
        shadowed = (along < 0) & (across < 6378.1363 - 15.0)  # sure to be dark
        for m in (2, 3, 4):
            frame = AltAz(obstime=when, location=places[m], pressure=0)
            altitude = sun.transform_to(frame).alt.deg
            assert not (visible[:, m] & ~horizon[:, m]).any()
            if altitude > -12.0 + 0.05:  # daylight or twilight: nothing visible
                assert not visible[:, m].any()
                hidden += int(horizon[:, m].sum()) if altitude > -11.9 else 0
            else:
                assert not (visible[:, m] & shadowed).any()  # never a target in the shadow
                hidden += int((horizon[:, m] & shadowed).sum())
        actions = {
            a: int(rng.choice(np.flatnonzero(o["action_mask"]))) for a, o in observations.items()
        }
        observations, *_ = env.step(actions)
        events = env.last_events
        for m in np.flatnonzero(events.active & ~events.failed):
            target = truth[events.assignment[m] - 1]
            measured["optical" if m >= 2 else "radar"] += 1
            assert visible[events.assignment[m] - 1, m]
            if m == 0:
                assert np.linalg.norm(target - cfg.site_eci_km(time_s)[m]) <= 5000.0
    assert measured["optical"] >= 10 and measured["radar"] >= 10
    assert hidden >= 20  # the constraints were binding, not idle


def test_an_episode_with_every_constraint_on_is_the_same_alone_batched_and_on_two_workers(
    tmp_path,
):
    """The public catalogue study (17 sites, every constraint on) at a small subset: the same
    rows from compare with one worker one episode at a time, and with two workers in batches."""
    import json

    from ssa_marl.experiments import compare
    from ssa_marl.scenario import load_scenario

    scenario = load_scenario("public_catalogue_study", {"targets.count": 25, "horizon_steps": 16})
    rows = {}
    for workers, batch in ((1, 1), (2, 2)):
        out = tmp_path / f"w{workers}b{batch}"
        compare(scenario, ["random", "greedy"], ["decentralised", "centralised"], 2, 4, out,
                workers=workers, batch=batch, progress=False)  # fmt: skip
        table = {}
        for line in (out / "episodes.jsonl").read_text().splitlines():
            row = json.loads(line)
            row.pop("wall_time_s")
            table[(row["policy"], row["scheme"], row["episode"])] = row
        rows[(workers, batch)] = table
    assert len(rows[(1, 1)]) == 8 and rows[(1, 1)] == rows[(2, 2)]
    assert all(r["measurements"] > 0 for r in rows[(1, 1)].values())  # tasking happened
