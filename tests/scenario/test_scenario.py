"""Scenario layer: bundled files, validation messages, overrides, immutability, sampling."""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from ssa_marl.physics.constants import EARTH_MU_KM3_S2, EARTH_RADIUS_KM
from ssa_marl.scenario import (
    Scenario,
    ScenarioError,
    bundled_scenarios,
    load_scenario,
    parse_override,
    sample_initial_conditions,
)
from ssa_marl.scenario.specs import Uniform

CORPUS = Path(__file__).parent / "scenario_corpus"
REPO = Path(__file__).parents[2]


@pytest.fixture(scope="module")
def masking() -> Scenario:
    return load_scenario("action_masking_study")


@pytest.fixture(scope="module")
def encoding() -> Scenario:
    return load_scenario("environment_encoding_study")


# --------------------------------------------------------------------------------------------
# Bundled scenarios carry the dissertation's values


def test_bundled_names():
    assert set(bundled_scenarios()) >= {"action_masking_study", "environment_encoding_study"}


def test_action_masking_study_is_table_3_1(masking: Scenario):
    s = masking
    assert s.name == "action_masking_study"
    assert (s.time_step_s, s.horizon_steps, s.greenwich_angle_deg) == (100.0, 288, 0.0)
    assert s.num_sensors == 3 and s.site_names == ("s0", "s1", "s2")
    assert [(x.lat_deg, x.lon_deg, x.alt_km) for x in s.sensors.sites] == [
        (0, 0, 0),
        (0, 45, 0),
        (45, 0, 0),
    ]
    assert s.sensors.min_elevation_deg == 0
    assert s.num_targets == 100
    el = s.targets.elements
    assert el.sma_km == Uniform(EARTH_RADIUS_KM + 400, EARTH_RADIUS_KM + 800)
    assert el.ecc == 0 and el.argp_deg == 0
    assert el.inc_deg == Uniform(0, 90)
    assert el.raan_deg == Uniform(0, 360) and el.arg_lat_deg == Uniform(0, 360)
    f = s.filter
    np.testing.assert_allclose(f.process_noise_diag, 1e-3 * np.array([1, 1, 1, 1e-2, 1e-2, 1e-2]))
    assert f.measurement_noise_diag == (0.0,) * 6
    np.testing.assert_allclose(
        f.initial_covariance_diag, 10 * np.array([1, 1, 1, 1e-2, 1e-2, 1e-2])
    )
    assert f.initial_covariance_scale == 1
    assert f.initial_estimate_error == "sampled" and f.square_root == "cholesky"
    assert (f.sigma_points.alpha, f.sigma_points.beta, f.sigma_points.kappa) == (1e-3, 2, -3)
    assert s.custody_threshold_km2 is None and s.forecast == "open_loop"


def test_environment_encoding_study_is_tables_5_4_5_5_5_8(encoding: Scenario):
    s = encoding
    assert (s.time_step_s, s.horizon_steps) == (100.0, 200)
    assert s.num_sensors == 1
    assert (s.sensors.sites[0].lat_deg, s.sensors.sites[0].lon_deg) == (0, 0)
    assert s.num_targets == 10
    el = s.targets.elements
    assert el.sma_km == pytest.approx(EARTH_RADIUS_KM + 400)
    assert (el.ecc, el.inc_deg, el.raan_deg, el.argp_deg, el.arg_lat_deg) == (0, 0, 0, 0, 0)
    assert s.custody_threshold_km2 == 4000
    f = s.filter
    np.testing.assert_allclose(f.process_noise_diag, 1e-3 * np.array([1, 1, 1, 0.01, 0.01, 0.01]))
    np.testing.assert_allclose(f.measurement_noise_diag, 0.1 * np.array([1, 1, 1, 0.1, 0.1, 0.1]))
    np.testing.assert_allclose(f.initial_covariance_diag, [1, 1, 1, 0.01, 0.01, 0.01])
    assert f.initial_covariance_scale == Uniform(1, 10)
    assert (f.sigma_points.alpha, f.sigma_points.beta, f.sigma_points.kappa) == (1e-3, 2, -3)


def test_defaults_fill_optional_keys():
    s = load_scenario(
        {
            "name": "minimal",
            "time_step_s": 60,
            "horizon_steps": 5,
            "sensors": {"sites": [{"name": "a", "lat_deg": 10, "lon_deg": 20}]},
            "targets": {
                "count": 2,
                "elements": {"sma_km": 7000, "inc_deg": 0, "raan_deg": 0, "arg_lat_deg": 0},
            },
            "filter": {"process_noise_diag": [1] * 6, "initial_covariance_diag": [1] * 6},
        }
    )
    assert s.greenwich_angle_deg == 0 and s.sensors.min_elevation_deg == 0
    assert s.sensors.sites[0].alt_km == 0
    assert s.targets.elements.ecc == 0 and s.targets.elements.argp_deg == 0
    f = s.filter
    assert f.measurement_noise_diag == (0.0,) * 6 and f.initial_covariance_scale == 1
    assert f.initial_estimate_error == "sampled" and f.square_root == "cholesky"
    assert (f.sigma_points.alpha, f.sigma_points.beta, f.sigma_points.kappa) == (1e-3, 2, -3)
    assert s.custody_threshold_km2 is None and s.forecast == "open_loop"
    assert s.source == "<dict>"


def test_loads_by_path_str_and_path(masking: Scenario):
    path = REPO / "scenarios" / "action_masking_study.yaml"
    assert load_scenario(path) == masking
    assert load_scenario(str(path)) == masking
    assert load_scenario(path).source == str(path)


def test_bundled_scenarios_are_package_data_found_in_any_install(tmp_path: Path):
    """``pip install --target`` (no repository beside the package) still finds every bundled
    scenario, and the build states the licence as an SPDX expression (no deprecation)."""
    setuptools = pytest.importorskip("setuptools")
    if int(setuptools.__version__.split(".")[0]) < 77:  # the build backend pyproject.toml asks
        pytest.skip(f"setuptools {setuptools.__version__} < 77 (the dev extra installs it)")
    source, target = tmp_path / "source", tmp_path / "site"  # a copy: the build stays out of
    for name in ("ssa_marl", "policies"):  # the repository
        shutil.copytree(REPO / name, source / name, ignore=shutil.ignore_patterns("__pycache__"))
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        shutil.copy(REPO / name, source / name)
    build = subprocess.run(
        [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-build-isolation",
         "--target", str(target), str(source)],
        capture_output=True, text=True, check=True, cwd=tmp_path,
    )  # fmt: skip
    assert "license" not in (build.stdout + build.stderr).lower()
    code = "from ssa_marl.scenario import bundled_scenarios as b, load_scenario as l; "
    code += "import ssa_marl; print(ssa_marl.__file__, sorted(b())); l('action_masking_study')"
    env = {**os.environ, "PYTHONPATH": str(target)}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=tmp_path, env=env).stdout  # fmt: skip
    assert out.startswith(str(target)) and str(sorted(bundled_scenarios())) in out


def test_yaml_1_2_exponent_floats_are_numbers(tmp_path: Path, masking: Scenario):
    text = (REPO / "scenarios" / "action_masking_study.yaml").read_text()
    text = text.replace("alpha: 1.0e-3", "alpha: 1e-3")
    (tmp_path / "s.yaml").write_text(text)
    assert load_scenario(tmp_path / "s.yaml").filter.sigma_points.alpha == 1e-3


# --------------------------------------------------------------------------------------------
# Malformed inputs: one clear ScenarioError naming the YAML path

# file stem -> (YAML path in the message, key phrase); path "" = a whole-file problem
FILE_CASES = {
    "unknown_top_key": ("colour", "allowed keys: name, time_step_s"),
    "unknown_nested_key": ("filter.sqrt_root", "did you mean 'square_root'"),
    "unknown_site_key": ("sensors.sites[1].elevation", "allowed keys: name, lat_deg, lon_deg"),
    "string_number": ("time_step_s", "'100' (a string)"),
    "float_count": ("targets.count", "an integer >= 1"),
    "bool_number": ("sensors.sites[0].lat_deg", "(a boolean)"),
    "short_diagonal": ("filter.process_noise_diag", "exactly 6 numbers"),
    "element_list_length": ("targets.elements.arg_lat_deg", "targets.count = 4"),
    "sma_below_earth": ("targets.elements.sma_km", "sma_km >= 6378.1363 km"),
    "sma_below_site": ("targets.elements.sma_km", "sma_km >= 6878.1363 km"),
    "perigee_inside_earth": ("targets.elements.ecc", "sma_km*(1-ecc) >= 6378.1363"),
    "ecc_out_of_range": ("targets.elements.ecc", "[0, 1)"),
    "negative_variance": ("filter.initial_covariance_diag[2]", ">= 0"),
    "scale_not_positive": ("filter.initial_covariance_scale", "> 0"),
    "uniform_reversed": ("targets.elements.raan_deg.uniform", "lo <= hi"),
    "uniform_three_numbers": ("targets.elements.inc_deg.uniform", "exactly 2 numbers"),
    "uniform_unknown_key": ("targets.elements.inc_deg.normal", "{uniform: [lo, hi]}"),
    "element_wrong_type": ("targets.elements.sma_km", "'7000 km' (a string)"),
    "lat_out_of_range": ("sensors.sites[2].lat_deg", "[-90, 90]"),
    "lon_out_of_range": ("sensors.sites[0].lon_deg", "[-180, 360]"),
    "min_elevation_90": ("sensors.min_elevation_deg", "[0, 90)"),
    "time_step_zero": ("time_step_s", "> 0"),
    "horizon_zero": ("horizon_steps", ">= 1"),
    "count_zero": ("targets.count", ">= 1"),
    "no_sites": ("sensors.sites", "at least one site"),
    "sites_not_list": ("sensors.sites", "allowed: a list"),
    "duplicate_site_name": ("sensors.sites[1].name", "unique site names"),
    "alpha_zero": ("filter.sigma_points.alpha", "> 0"),
    "kappa_too_low": ("filter.sigma_points.kappa", "alpha^2*(6+kappa) > 0"),
    "custody_negative": ("custody_threshold_km2", "> 0"),
    "custody_bool": ("custody_threshold_km2", "(a boolean)"),
    "bad_square_root": ("filter.square_root", "'cholesky' | 'dissertation'"),
    "bad_forecast": ("forecast", "'open_loop' | 'closed_loop'"),
    "bad_estimate_error": ("filter.initial_estimate_error", "'sampled' | 'none'"),
    "nan_value": ("greenwich_angle_deg", "got nan"),
    "inf_value": ("filter.process_noise_diag[0]", "got inf"),
    "missing_required_key": ("targets.elements.sma_km", "missing required key"),
    "missing_section": ("filter", "missing required key"),
    "section_not_mapping": (
        "sensors",
        "a mapping with keys min_elevation_deg, measurement_requires_visibility, sites",
    ),
    "empty_name": ("name", "non-empty string"),
    "non_string_key": ("", "is not a string"),
    "empty_file": ("", "is empty"),
    "not_a_mapping": ("", "expected a mapping"),
    "syntax_error": ("", "line 9"),
    "duplicate_key": ("", "line 14"),
}


def test_corpus_files_are_all_covered():
    assert {p.stem for p in CORPUS.glob("*.yaml")} == set(FILE_CASES)
    assert len(FILE_CASES) >= 25


@pytest.mark.parametrize(("stem", "path", "phrase"), [(k, *v) for k, v in FILE_CASES.items()])
def test_malformed_file(stem: str, path: str, phrase: str):
    file = CORPUS / f"{stem}.yaml"
    with pytest.raises(ScenarioError) as info:
        load_scenario(file)
    first = str(info.value).splitlines()[0]
    assert first.startswith(f"scenario {str(file)!r}: ")
    if path:
        assert info.value.path == path
        assert f": {path}: " in first
    assert phrase in first
    assert "pydantic" not in str(info.value) and "Traceback" not in str(info.value)


def test_syntax_error_names_the_line_and_column():
    with pytest.raises(ScenarioError, match=r"invalid YAML at line 9, column \d+"):
        load_scenario(CORPUS / "syntax_error.yaml")


def test_several_problems_one_per_line():
    with pytest.raises(ScenarioError) as info:
        load_scenario(
            "action_masking_study",
            {"time_step_s": -1, "filter.process_noise_diag": [1, 1, 1, -1, "x", 1]},
        )
    lines = str(info.value).splitlines()
    assert [p.path for p in info.value.problems] == [
        "time_step_s",
        "filter.process_noise_diag[3]",
        "filter.process_noise_diag[4]",
    ]
    assert len(lines) == 3 and all(line.startswith("overrides: ") for line in lines)


# override dict on action_masking_study -> (YAML path, key phrase)
OVERRIDE_CASES = [
    ({"targets.cnt": 3}, "targets.cnt", "allowed keys: count, elements"),
    ({"filter.sigma_points.gamma": 3}, "filter.sigma_points.gamma", "allowed keys: alpha"),
    ({"sensors.sites.7.lat_deg": 3}, "sensors.sites[7]", "allowed indices: 0..2"),
    ({"sensors.sites.x": 3}, "sensors.sites.x", "allowed indices: 0..2"),
    ({"name.first": "a"}, "name.first", "has no key 'first'"),
    ({"targets..count": 3}, "targets..count", "malformed path"),
    ({"targets.count": 2.5}, "targets.count", "an integer"),
    ({"filter.square_root": "chol"}, "filter.square_root", "'cholesky' | 'dissertation'"),
    ({"filter.measurement_noise_diag": [0] * 5}, "filter.measurement_noise_diag", "exactly 6"),
    ({"sensors.sites.1.lat_deg": -91}, "sensors.sites[1].lat_deg", "[-90, 90]"),
    ({"targets.elements.sma_km": [7000.0] * 3}, "targets.elements.sma_km", "targets.count = 100"),
    ({"custody_threshold_km2": 0}, "custody_threshold_km2", "> 0"),
    ({"time_step_s": float("inf")}, "time_step_s", "got inf"),
    ({"targets.count": True}, "targets.count", "(a boolean)"),
    ({"targets.count": 10.0}, "targets.count", "got 10.0; allowed: an integer >= 1"),
    ({"masks.enforce": 1}, "masks.enforce", "got 1; allowed: true | false"),
    ({"custody_sticky": "yes"}, "custody_sticky", "'yes' (a string); allowed: true | false"),
    ({"name": "  "}, "name", "a non-empty string"),
    ({"forecast": 3}, "forecast", "got 3; allowed: 'open_loop' | 'closed_loop'"),
    # per-component models: each member takes its own keys only
    (
        {"reward.components": [{"name": "information_gain", "x0": 3}]},
        "reward.components[0].x0",
        "unknown key 'x0' for information_gain; allowed keys: name, mean, std",
    ),
    (
        {"reward.components": ["mean_trace_sigmoid", {"name": "sigmoid"}]},
        "reward.components[1].name",
        "got 'sigmoid'; allowed: 'mean_trace_sigmoid' | 'median_trace_sigmoid'",
    ),
    (
        {"reward.components": [{"x0": 3.0}]},
        "reward.components[0].name",
        "missing required key 'name'",
    ),
    ({"reward.components.0.epsilon": 1}, "reward.components[0].epsilon", "allowed keys: name"),
    (
        {"sensors.sites.0.measurement": {"model": "radar"}},
        "sensors.sites[0].measurement.model",
        "got 'radar'; allowed: 'full_state' | 'range_az_el' | 'ra_dec'",
    ),
    (
        {"sensors.sites.0.measurement": {"model": "ra_dec", "range_rate": True}},
        "sensors.sites[0].measurement.range_rate",
        "unknown key 'range_rate' for ra_dec; allowed keys: model, noise_std",
    ),
    (
        {"sensors.sites.0.measurement": {"model": "range_az_el", "noise_std": [1, 1, 1, 1]}},
        "sensors.sites[0].measurement.noise_std",
        "got 4 values; allowed: 3 (range km, azimuth rad, elevation rad)",
    ),
    (
        {"sensors.sites.0.measurement.nois_std": [1] * 6},
        "sensors.sites[0].measurement.nois_std",
        "(did you mean 'noise_std'?); allowed keys: model, noise_std",
    ),
]


@pytest.mark.parametrize(("overrides", "path", "phrase"), OVERRIDE_CASES)
def test_malformed_override(masking: Scenario, overrides: dict, path: str, phrase: str):
    with pytest.raises(ScenarioError) as info:
        load_scenario(masking, overrides)
    first = str(info.value).splitlines()[0]
    assert first.startswith(f"overrides: {path}: ")
    assert phrase in first


@pytest.mark.parametrize(
    ("source", "phrase"),
    [
        ("no_such_scenario", "bundled: action_masking_study, action_masking_study_corrected"),
        ("missing.yaml", "file not found"),
        (CORPUS, "is a directory"),
        (42, "allowed: a bundled name"),
    ],
)
def test_bad_sources(source, phrase: str):
    with pytest.raises(ScenarioError, match=phrase):
        load_scenario(source)


def test_scenario_error_is_a_value_error():
    assert issubclass(ScenarioError, ValueError)


# --------------------------------------------------------------------------------------------
# Overrides


def test_overrides_dotted_path_and_list_index(masking: Scenario):
    s = load_scenario(
        "action_masking_study",
        {
            "targets.count": 40,
            "filter.measurement_noise_diag": [1, 1, 1, 0.1, 0.1, 0.1],
            "sensors.sites.0.lat_deg": 10,
            "sensors.sites[2].name": "north",
            "filter.sigma_points.kappa": 0,
        },
    )
    assert s.num_targets == 40
    assert s.filter.measurement_noise_diag == (1, 1, 1, 0.1, 0.1, 0.1)
    assert s.sensors.sites[0].lat_deg == 10 and s.site_names == ("s0", "s1", "north")
    assert s.filter.sigma_points.kappa == 0
    assert s.time_step_s == masking.time_step_s


def test_override_creates_defaulted_section():
    data = load_scenario("action_masking_study").to_dict()
    del data["filter"]["sigma_points"]
    s = load_scenario(data, {"filter.sigma_points.alpha": 0.5})
    assert (s.filter.sigma_points.alpha, s.filter.sigma_points.kappa) == (0.5, -3)


def test_override_of_count_revalidates_element_lists():
    data = load_scenario("environment_encoding_study").to_dict()
    data["targets"]["elements"]["arg_lat_deg"] = [0.0] * 10
    assert load_scenario(data).targets.elements.arg_lat_deg == (0.0,) * 10
    with pytest.raises(ScenarioError) as info:
        load_scenario(data, {"targets.count": 12})
    assert info.value.path == "targets.elements.arg_lat_deg"
    assert "targets.count = 12" in str(info.value)
    assert "(with overrides of targets.count)" in str(info.value)
    ok = load_scenario(data, {"targets.count": 12, "targets.elements.arg_lat_deg": 0})
    assert ok.num_targets == 12


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("targets.count=40", ("targets.count", 40)),
        (
            "filter.measurement_noise_diag=[1, 1, 1, 0.1, 0.1, 0.1]",
            (
                "filter.measurement_noise_diag",
                [1, 1, 1, 0.1, 0.1, 0.1],
            ),
        ),
        ("custody_threshold_km2=null", ("custody_threshold_km2", None)),
        ("filter.square_root=cholesky", ("filter.square_root", "cholesky")),
        ("filter.sigma_points.alpha=1e-3", ("filter.sigma_points.alpha", 1e-3)),
        (" name = a=b ", ("name", "a=b")),
        (
            "targets.elements.sma_km={uniform: [7000, 7100]}",
            (
                "targets.elements.sma_km",
                {"uniform": [7000, 7100]},
            ),
        ),
    ],
)
def test_parse_override(text: str, expected: tuple):
    assert parse_override(text) == expected


@pytest.mark.parametrize("text", ["targets.count", "=40", "a=[1, 2", "a..b=1"])
def test_parse_override_rejects_malformed_text(text: str):
    with pytest.raises(ScenarioError, match=r"^overrides: "):
        parse_override(text)


def test_parse_override_feeds_load_scenario():
    s = load_scenario("action_masking_study", dict([parse_override("targets.count=7")]))
    assert s.num_targets == 7


# --------------------------------------------------------------------------------------------
# Immutability, equality, round trip


def test_scenario_is_immutable(masking: Scenario):
    with pytest.raises((TypeError, ValueError, AttributeError)):
        masking.name = "x"
    with pytest.raises((TypeError, ValueError, AttributeError)):
        masking.sensors.sites[0].lat_deg = 3
    with pytest.raises(TypeError):
        masking.sensors.sites[0] = None
    with pytest.raises((TypeError, ValueError, AttributeError)):
        masking.source = "x"
    assert isinstance(masking.filter.process_noise_diag, tuple)
    assert isinstance(hash(masking), int)


def test_to_dict_round_trip(masking: Scenario, encoding: Scenario, tmp_path: Path):
    for s in (masking, encoding):
        d = s.to_dict()
        assert load_scenario(d) == s
        assert hash(load_scenario(d)) == hash(s)
        (tmp_path / "s.yaml").write_text(yaml.safe_dump(d))
        assert load_scenario(tmp_path / "s.yaml") == s
    assert masking.to_dict()["targets"]["elements"]["sma_km"] == {
        "uniform": [EARTH_RADIUS_KM + 400, EARTH_RADIUS_KM + 800]
    }


def test_source_is_not_part_of_equality(masking: Scenario):
    other = load_scenario(masking.to_dict())
    assert other.source != masking.source and other == masking


def test_with_overrides_returns_new_scenario(masking: Scenario):
    before = masking.to_dict()
    changed = masking.with_overrides({"targets.count": 5, "sensors.sites.1.lon_deg": 90})
    assert changed.num_targets == 5 and changed.sensors.sites[1].lon_deg == 90
    assert masking.num_targets == 100 and masking.sensors.sites[1].lon_deg == 45
    assert masking.to_dict() == before and changed != masking
    assert changed.source == masking.source
    assert load_scenario(masking) is masking


def test_overrides_do_not_alias_caller_values(masking: Scenario):
    diag = [1.0, 1.0, 1.0, 0.1, 0.1, 0.1]
    data = masking.to_dict()
    s = load_scenario(data, {"filter.measurement_noise_diag": diag})
    diag[0] = 99.0
    assert s.filter.measurement_noise_diag[0] == 1.0
    assert data == masking.to_dict()


@settings(max_examples=40, deadline=None)
@given(
    lo=st.floats(EARTH_RADIUS_KM + 100, 40000),
    width=st.floats(0, 1000),
    count=st.integers(1, 50),
    scale=st.floats(1e-3, 1e3),
)
def test_round_trip_property(lo: float, width: float, count: int, scale: float):
    s = load_scenario(
        "action_masking_study",
        {
            "targets.count": count,
            "targets.elements.sma_km": {"uniform": [lo, lo + width]},
            "filter.initial_covariance_scale": scale,
        },
    )
    assert load_scenario(s.to_dict()) == s


# --------------------------------------------------------------------------------------------
# Sampling


def test_sampling_is_reproducible(masking: Scenario):
    a = sample_initial_conditions(masking, np.random.default_rng(123))
    b = sample_initial_conditions(masking, np.random.default_rng(123))
    for x, y in [
        (a.true_states, b.true_states),
        (a.estimates, b.estimates),
        (a.covariances, b.covariances),
    ]:
        assert x.tobytes() == y.tobytes()
    assert a.elements.keys() == b.elements.keys()
    for key in a.elements:
        assert a.elements[key].tobytes() == b.elements[key].tobytes()
    c = sample_initial_conditions(masking, np.random.default_rng(124))
    assert not np.array_equal(a.true_states, c.true_states)
    assert not np.array_equal(a.estimates, c.estimates)


def test_sampling_shapes_and_bounds(masking: Scenario):
    ic = sample_initial_conditions(masking, np.random.default_rng(0))
    n = masking.num_targets
    assert ic.true_states.shape == ic.estimates.shape == (n, 6)
    assert ic.covariances.shape == (n, 6, 6)
    assert set(ic.elements) == {"sma_km", "ecc", "inc_rad", "raan_rad", "argp_rad", "arg_lat_rad"}
    el = ic.elements
    assert np.all((el["sma_km"] >= EARTH_RADIUS_KM + 400) & (el["sma_km"] <= EARTH_RADIUS_KM + 800))
    assert np.all((el["inc_rad"] >= 0) & (el["inc_rad"] <= math.pi / 2))
    assert np.all((el["raan_rad"] >= 0) & (el["raan_rad"] <= 2 * math.pi))
    assert np.all((el["arg_lat_rad"] >= 0) & (el["arg_lat_rad"] <= 2 * math.pi))
    assert np.all(el["ecc"] == 0) and np.all(el["argp_rad"] == 0)
    assert np.unique(el["sma_km"]).size == n  # really drawn per target


def test_circular_orbits_radius_and_speed(masking: Scenario):
    ic = sample_initial_conditions(masking, np.random.default_rng(1))
    sma = ic.elements["sma_km"]
    r = np.linalg.norm(ic.true_states[:, :3], axis=1)
    v = np.linalg.norm(ic.true_states[:, 3:], axis=1)
    np.testing.assert_allclose(r, sma, rtol=0, atol=1e-9)
    np.testing.assert_allclose(v, np.sqrt(EARTH_MU_KM3_S2 / sma), rtol=0, atol=1e-12)


def test_draw_order_is_documented_order(masking: Scenario):
    rng = np.random.default_rng(7)
    n = masking.num_targets
    sma = rng.uniform(EARTH_RADIUS_KM + 400, EARTH_RADIUS_KM + 800, n)
    inc = rng.uniform(0, 90, n)
    raan = rng.uniform(0, 360, n)
    arg_lat = rng.uniform(0, 360, n)
    err = np.sqrt(np.array(masking.filter.initial_covariance_diag)) * rng.standard_normal((n, 6))
    ic = sample_initial_conditions(masking, np.random.default_rng(7))
    assert ic.elements["sma_km"].tobytes() == sma.tobytes()
    np.testing.assert_array_equal(ic.elements["inc_rad"], np.deg2rad(inc))
    np.testing.assert_array_equal(ic.elements["raan_rad"], np.deg2rad(raan))
    np.testing.assert_array_equal(ic.elements["arg_lat_rad"], np.deg2rad(arg_lat))
    np.testing.assert_array_equal(ic.estimates, ic.true_states + err)


def test_no_estimate_error_gives_truth(masking: Scenario):
    s = masking.with_overrides({"filter.initial_estimate_error": "none"})
    ic = sample_initial_conditions(s, np.random.default_rng(0))
    np.testing.assert_array_equal(ic.estimates, ic.true_states)


def test_covariance_scale_multiplies_diagonal(encoding: Scenario):
    ic = sample_initial_conditions(encoding, np.random.default_rng(5))
    diag = np.array(encoding.filter.initial_covariance_diag)
    assert np.all((ic.covariance_scale >= 1) & (ic.covariance_scale <= 10))
    assert np.unique(ic.covariance_scale).size == encoding.num_targets
    for n in range(encoding.num_targets):
        np.testing.assert_allclose(ic.covariances[n], np.diag(ic.covariance_scale[n] * diag))
    # co-located targets (Table 5.5): identical truth, different estimates
    assert np.all(ic.true_states == ic.true_states[0])
    assert not np.array_equal(ic.estimates[0], ic.estimates[1])
    fixed = encoding.with_overrides({"filter.initial_covariance_scale": 3})
    ic = sample_initial_conditions(fixed, np.random.default_rng(5))
    np.testing.assert_allclose(ic.covariances, np.broadcast_to(np.diag(3 * diag), (10, 6, 6)))


def test_sampling_leaves_global_rng_alone(masking: Scenario):
    np.random.seed(99)  # noqa: NPY002 (the legacy global state is what is checked)
    before = np.random.get_state()  # noqa: NPY002
    sample_initial_conditions(masking, np.random.default_rng(0))
    after = np.random.get_state()  # noqa: NPY002
    assert before[0] == after[0] and np.array_equal(before[1], after[1])
    assert before[2:] == after[2:]


def test_sampling_requires_a_generator(masking: Scenario):
    with pytest.raises(TypeError, match="Generator"):
        sample_initial_conditions(masking, np.random.RandomState(0))
