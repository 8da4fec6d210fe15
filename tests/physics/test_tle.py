"""TLE catalogues: reading, SGP4 ephemerides against single-satellite sgp4, seeded subsets,
SGP4 truth in the world, and the bundled tle_catalogue_study in compare."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
import yaml

pytest.importorskip("sgp4")
from sgp4.api import Satrec, jday

from ssa_marl.experiments import compare
from ssa_marl.physics.tle import REGIMES, ephemeris, read_tle_file, tle_checksum
from ssa_marl.scenario import ScenarioError, load_scenario, sample_initial_conditions
from ssa_marl.scenario.files import resolve_data_file
from ssa_marl.scenario.names import ORBIT_REGIMES
from ssa_marl.scenario.sampling import catalogue_pool, draw_catalogue
from ssa_marl.sim.world import initial_world, transition

BUNDLED = "data/sgp4_verification_2006.tle"
ISS = """ISS (ZARYA)
1 25544U 98067A   08264.51782528 -.00002182  00000-0 -11606-4 0  2927
2 25544  51.6416 247.4627 0006703 130.5360 325.0288 15.72125391563537
"""


def test_reading_two_and_three_line_files(tmp_path: Path):
    tles = read_tle_file(resolve_data_file(BUNDLED))
    assert len(tles) == 13 and tles[0].catalogue_number == "06251"
    (tmp_path / "iss.tle").write_text("# a comment\n" + ISS)
    (iss,) = read_tle_file(tmp_path / "iss.tle")
    assert iss.name == "ISS (ZARYA)" and iss.catalogue_number == "25544"
    (tmp_path / "bad.tle").write_text(ISS.splitlines()[1] + "\n")
    with pytest.raises(ValueError, match="without its line 2"):
        read_tle_file(tmp_path / "bad.tle")


def test_vectorised_ephemeris_equals_single_satellite_sgp4():
    tles = read_tle_file(resolve_data_file(BUNDLED))
    jd0, fr0 = jday(2006, 6, 26, 0, 0, 0)
    times = np.arange(0, 3000, 100.0)
    states, errors = ephemeris(tles, jd0 + fr0, times)
    assert states.shape == (13, 30, 6) and (errors == 0).all()
    for n, t in enumerate(tles):
        sat = Satrec.twoline2rv(t.line1, t.line2)
        for k in (0, 17):
            e, r, v = sat.sgp4(jd0, fr0 + times[k] / 86400)
            assert e == 0
            np.testing.assert_allclose(states[n, k], [*r, *v], atol=1e-6)  # mm, mm/s


def catalogue(**extra):
    return load_scenario("tle_catalogue_study", {"horizon_steps": 12, **extra})


def test_a_seeded_subset_and_the_truth_from_sgp4():
    scenario = catalogue(**{"targets.count": 5})
    a = sample_initial_conditions(scenario, np.random.default_rng(3)).catalogue
    b = sample_initial_conditions(scenario, np.random.default_rng(3)).catalogue
    c = sample_initial_conditions(scenario, np.random.default_rng(4)).catalogue
    assert a == b and len(set(a)) == 5 and a != c
    state = initial_world(scenario, np.random.default_rng(3))
    jd0, fr0 = jday(2006, 6, 26, 0, 0, 0)
    expected, _ = ephemeris(list(a), jd0 + fr0, np.arange(13) * 100.0)
    np.testing.assert_allclose(state.truth, expected[:, 0], atol=1e-9)
    rng = np.random.default_rng(5)
    for k in range(1, 4):
        state, _ = transition(state, np.zeros(5, dtype=int), rng)
        np.testing.assert_allclose(state.truth, expected[:, k], atol=1e-9)


def test_catalogue_errors_are_clear(tmp_path: Path):
    with pytest.raises(ScenarioError, match="at most the 13 element sets"):
        catalogue(**{"targets.count": 14})
    with pytest.raises(ScenarioError, match=r"sgp4 needs targets\.tle_file"):
        load_scenario("action_masking_study_corrected", {"truth.propagator": "sgp4"})
    with pytest.raises(ScenarioError, match="tle_file"):
        catalogue(**{"targets.tle_file": str(tmp_path / "missing.tle")})
    with pytest.raises(ScenarioError, match="either elements"):
        catalogue(
            **{"targets.elements": {"sma_km": 7000, "inc_deg": 0, "raan_deg": 0, "arg_lat_deg": 0}}
        )


def test_a_scenario_file_beside_its_tle_file_finds_it_from_anywhere(tmp_path: Path, monkeypatch):
    (tmp_path / "iss.tle").write_text(ISS)
    text = resolve_data_file("tle_catalogue_study.yaml").read_text()
    text = text.replace("count: 13", "count: 1").replace(BUNDLED, "iss.tle")
    text = text.replace("2006-06-26T00:00:00Z", "2008-09-20T12:00:00Z")
    (tmp_path / "iss.yaml").write_text(text)
    monkeypatch.chdir(Path(__file__).parent)
    scenario = load_scenario(tmp_path / "iss.yaml")
    assert Path(scenario.targets.tle_file) == (tmp_path / "iss.tle").resolve()
    again = load_scenario(scenario.to_dict(), {"horizon_steps": 3})
    assert initial_world(again, np.random.default_rng(0)).truth.shape == (1, 6)


def test_the_tle_catalogue_study_runs_in_compare(tmp_path: Path):
    scenario = catalogue()
    result = compare(
        scenario, ["greedy", "random"], ["decentralised"], 2, 0, tmp_path, progress=False
    )
    assert result["ran"] == 4 and (tmp_path / "report.md").exists()
    config = yaml.safe_load((tmp_path / "config.yaml").read_text())
    assert config["left_out_element_sets"] == []
    assert "Left out" not in (tmp_path / "report.md").read_text()


PUBLIC = "public_catalogue_study"
SHARED = Path(__file__).resolve().parents[3] / "shared" / "data" / "catalogues"


def test_the_public_catalogue_is_bundled_unedited_with_its_regimes():
    bundled = resolve_data_file("data/celestrak_active_20220808.tle.gz")
    shared = SHARED / bundled.name
    if shared.exists():  # the project's copy of the provided data, byte for byte
        assert bundled.read_bytes() == shared.read_bytes()
    tles = read_tle_file(bundled)
    assert len(tles) == 6173 and tles[0].name == "CALSPHERE 1"
    regimes = [t.regime for t in tles]
    assert {r: regimes.count(r) for r in REGIMES} == {"leo": 5428, "meo": 152, "geo": 556,
                                                      "heo": 37}  # fmt: skip
    assert REGIMES == ORBIT_REGIMES  # the schema's names are the physics'


def test_subsets_keep_the_catalogue_s_regime_mix_and_are_seeded(caplog):
    scenario = load_scenario(PUBLIC, {"horizon_steps": 3})
    with caplog.at_level("WARNING", logger="ssa_marl.scenario"):
        pool, left_out = catalogue_pool(load_scenario(PUBLIC, {"horizon_steps": 2}))
    assert re.search(r"left out 1 of 6173 .*AEROCUBE 7B \(OCSD B\) \(43042\)", caplog.text)
    assert [t.name for t in left_out] == ["AEROCUBE 7B (OCSD B)"] and len(pool) == 6172
    share = {r: sum(t.regime == r for t in pool) / len(pool) for r in REGIMES}
    for n in (7, 100, 1000):
        a = draw_catalogue(pool, n, np.random.default_rng(1))
        assert len(set(a)) == n and a == draw_catalogue(pool, n, np.random.default_rng(1))
        assert a != draw_catalogue(pool, n, np.random.default_rng(2))
        for regime in REGIMES:  # each regime's share of n, rounded one way or the other
            assert abs(sum(t.regime == regime for t in a) - n * share[regime]) < 1
    assert draw_catalogue(pool, len(pool), np.random.default_rng(0)) == pool
    geo = load_scenario(
        PUBLIC, {"horizon_steps": 3, "targets.regimes": ["geo"], "targets.count": 12}
    )
    drawn = sample_initial_conditions(geo, np.random.default_rng(0)).catalogue
    assert {t.regime for t in drawn} == {"geo"} and len(drawn) == 12
    radius = np.linalg.norm(initial_world(geo, np.random.default_rng(0)).truth[:, :3], axis=1)
    assert (np.abs(radius - 42164.0) < 1500.0).all()  # near-geosynchronous truth
    assert scenario.targets.unpropagatable == "skip"


def test_unpropagatable_element_sets_refuse_the_run_when_asked():
    refuse = load_scenario(
        PUBLIC, {"horizon_steps": 4, "targets.count": 5, "targets.unpropagatable": "refuse"}
    )
    with pytest.raises(ValueError, match=r"AEROCUBE 7B \(OCSD B\) \(43042\)"):
        sample_initial_conditions(refuse, np.random.default_rng(0))
    with pytest.raises(ScenarioError, match=r"at most the 556 element sets \(geo\)"):
        load_scenario(PUBLIC, {"targets.regimes": ["geo"], "targets.count": 600})
    with pytest.raises(ScenarioError, match=r"allowed: a list of leo \| meo \| geo \| heo"):
        load_scenario(PUBLIC, {"targets.regimes": ["gso"]})


def test_the_public_catalogue_study_runs_at_a_small_subset_in_compare(tmp_path: Path):
    scenario = load_scenario(PUBLIC, {"horizon_steps": 12, "targets.count": 40})
    assert scenario.num_sensors == 17
    result = compare(scenario, ["greedy", "random"], ["decentralised", "centralised"], 1, 0,
                     tmp_path, progress=False)  # fmt: skip
    assert result["ran"] == 4 and (tmp_path / "report.md").exists()
    config = yaml.safe_load((tmp_path / "config.yaml").read_text())
    (left_out,) = config["left_out_element_sets"]  # named where the run is recorded
    assert re.fullmatch(r"AEROCUBE 7B \(OCSD B\) \(43042\), line \d+", left_out)
    assert (
        f"Left out of the catalogue (1: SGP4 cannot propagate them over the horizon): "
        f"{left_out}" in (tmp_path / "report.md").read_text()
    )
    config = yaml.safe_load((tmp_path / "config.yaml").read_text())
    (left_out,) = config["left_out_element_sets"]  # named where the run is recorded
    assert re.fullmatch(r"AEROCUBE 7B \(OCSD B\) \(43042\), line \d+", left_out)
    assert (
        f"Left out of the catalogue (1: SGP4 cannot propagate them over the horizon): "
        f"{left_out}" in (tmp_path / "report.md").read_text()
    )


def signed(line: str) -> str:
    """A TLE line with its checksum made right (the last character)."""
    return line[:68] + str(tle_checksum(line))


def test_bad_element_sets_are_refused_naming_the_file_the_line_and_the_field(tmp_path: Path):
    lines = ISS.splitlines()
    text = resolve_data_file("tle_catalogue_study.yaml").read_text()
    text = text.replace("count: 13", "count: 1").replace(BUNDLED, "cat.tle")
    text = text.replace("2006-06-26T00:00:00Z", "2008-09-20T12:00:00Z")
    (tmp_path / "cat.yaml").write_text(text)
    cases = {
        "checksum": [lines[0], lines[1][:-1] + "0", lines[2]],
        "has 60 characters": [lines[0], lines[1], lines[2][:60]],
        "line 1 is of object 25544, line 2 of object 25545": [
            lines[0], lines[1], signed(lines[2][:2] + "25545" + lines[2][7:])],
        "the inclination '51.6x16' is not a number": [
            lines[0], lines[1], signed(lines[2][:8] + " 51.6x16" + lines[2][16:])],
    }  # fmt: skip
    for message, bad in cases.items():
        (tmp_path / "cat.tle").write_text("# two satellites\n" + ISS + "\n".join(bad) + "\n")
        with pytest.raises(ScenarioError) as info:
            load_scenario(tmp_path / "cat.yaml")
        assert "cat.tle:6: ISS (ZARYA): " in str(info.value) and message in str(info.value)
    (tmp_path / "cat.tle").write_text(ISS)
    load_scenario(tmp_path / "cat.yaml")  # the good file loads
    with pytest.raises(ScenarioError, match=r"cat\.tle:2: ISS \(ZARYA\): its epoch is 40\.5 days"):
        load_scenario(tmp_path / "cat.yaml", {"epoch": "2008-10-31T00:00:00Z",
                                              "targets.max_epoch_age_days": 30})  # fmt: skip
    assert load_scenario(
        tmp_path / "cat.yaml", {"epoch": "2008-10-31T00:00:00Z", "targets.max_epoch_age_days": None}
    )
