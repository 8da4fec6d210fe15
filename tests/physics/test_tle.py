"""TLE catalogues: reading, SGP4 ephemerides against single-satellite sgp4, seeded subsets,
SGP4 truth in the world, and the bundled tle_catalogue_study in compare."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("sgp4")
from sgp4.api import Satrec, jday

from ssa_marl.experiments import compare
from ssa_marl.physics.tle import ephemeris, read_tle_file
from ssa_marl.scenario import ScenarioError, load_scenario, sample_initial_conditions
from ssa_marl.scenario.files import resolve_data_file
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
        catalogue(**{"targets.elements": {"sma_km": 7000, "inc_deg": 0, "raan_deg": 0,
                                           "arg_lat_deg": 0}})  # fmt: skip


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
    result = compare(scenario, ["greedy", "random"], ["decentralised"], 2, 0, tmp_path,
                     progress=False)  # fmt: skip
    assert result["ran"] == 4 and (tmp_path / "report.md").exists()
