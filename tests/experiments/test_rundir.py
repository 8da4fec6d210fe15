"""The run directory: one writer and one reader of config.yaml, episodes.jsonl, timeseries/."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest

from ssa_marl.experiments import rundir

SERIES = {"step": np.arange(3), "mean_trace_pos_km2": np.array([1.0, 2.0, 3.0])}


def write_two(out: Path) -> None:
    with rundir.EpisodeWriter(out) as writer:
        writer.write("sb3:runs/a?deterministic=false", "centralised", 0, 100, {"m": 1.5}, SERIES)
        writer.write("greedy", "decentralised", 1, 101, {"m": None}, SERIES)


def test_written_episodes_read_back_with_their_series(tmp_path: Path):
    write_two(tmp_path)
    records, skipped = rundir.read_episodes(tmp_path)
    assert skipped == 0
    assert records == [
        {"policy": "sb3:runs/a?deterministic=false", "scheme": "centralised", "episode": 0,
         "seed": 100, "m": 1.5},
        {"policy": "greedy", "scheme": "decentralised", "episode": 1, "seed": 101, "m": None},
    ]  # fmt: skip
    series = rundir.load_timeseries(tmp_path, "sb3:runs/a?deterministic=false", "centralised")
    np.testing.assert_array_equal(series["mean_trace_pos_km2"], [[1.0, 2.0, 3.0]])
    assert set(rundir.finished_episodes(tmp_path)) == {
        ("sb3:runs/a?deterministic=false", "centralised", 0),
        ("greedy", "decentralised", 1),
    }
    paired = rundir.records_by_policy(tmp_path, scheme="decentralised")
    assert list(paired) == ["greedy"] and list(paired["greedy"]) == [("decentralised", 1)]


@pytest.mark.parametrize(
    "bad",
    ['{"policy": "greedy", "scheme": "decentralised", "episo',  # killed mid-line
     '[1, 2]\n', '{"policy": "greedy", "scheme": "centralised"}\n',
     '{"policy": "greedy", "scheme": "centralised", "episode": true}\n'],
)  # fmt: skip
def test_a_bad_line_is_skipped_with_a_warning_or_repaired_away(tmp_path: Path, bad: str):
    write_two(tmp_path)
    path = tmp_path / rundir.EPISODES_FILE
    good = path.read_text()
    path.write_text(good.replace("\n", "\n" + bad, 1) if bad.endswith("\n") else good + bad)
    with pytest.warns(RuntimeWarning, match="skipped"):
        records, skipped = rundir.read_episodes(tmp_path)
    assert (len(records), skipped) == (2, 1) and path.read_text() != good
    with pytest.warns(UserWarning, match="dropped 1 corrupt line"):
        assert len(rundir.finished_episodes(tmp_path)) == 2
    assert path.read_text() == good  # repaired: the episode is run again
    assert [json.loads(line)["episode"] for line in good.splitlines()] == [0, 1]


def test_a_directory_of_another_run_is_refused_and_policies_accumulate(tmp_path: Path):
    config = {"scenario": {"name": "x"}, "seed": 0, "policies": ["greedy"]}
    rundir.write_config(tmp_path, config)
    merged = rundir.write_config(tmp_path, {**config, "policies": ["random", "greedy"]})
    assert merged["policies"] == ["greedy", "random"]
    assert rundir.read_run_config(tmp_path)["policies"] == ["greedy", "random"]
    for key, value in (("seed", 1), ("scenario", {"name": "y"})):
        with pytest.raises(rundir.RunDirError, match=f"different {key}"):
            rundir.write_config(tmp_path, {**config, key: value})


def test_a_scenario_spelled_by_version_0_2_is_the_same_run(tmp_path: Path):
    from ssa_marl.scenario import load_scenario

    scenario = load_scenario("mixed_sensor_network").to_dict()
    legacy = copy.deepcopy(scenario)  # 0.2 wrote every parameter on every component, as null
    for comp in legacy["reward"]["components"]:
        comp.update({k: None for k in ("x0", "k", "scale", "epsilon") if k not in comp})
    for site in legacy["sensors"]["sites"]:
        site["measurement"].setdefault("range_rate", False)
    assert legacy != scenario
    rundir.write_config(tmp_path, {"scenario": legacy, "seed": 0, "policies": ["greedy"]})
    rundir.write_config(tmp_path, {"scenario": scenario, "seed": 0, "policies": ["greedy"]})
    changed = copy.deepcopy(scenario)
    changed["reward"]["components"][0]["x0"] = 1.0
    with pytest.raises(rundir.RunDirError, match="different scenario"):
        rundir.write_config(tmp_path, {"scenario": changed, "seed": 0, "policies": ["greedy"]})


@pytest.mark.parametrize(
    "damage", [b"\xff\xfe", b"scenario: [unclosed\n", b"- a list\n", b"just text"]
)
def test_a_damaged_config_is_one_error_naming_it(tmp_path: Path, damage: bytes):
    """Resuming into a directory whose config.yaml is damaged: one line naming the file."""
    from ssa_marl.cli import main
    from ssa_marl.errors import RunDirError

    run = {"scenario": {"name": "x"}, "seed": 0, "policies": ["random"]}
    rundir.write_config(tmp_path, run)
    (tmp_path / "config.yaml").write_bytes(damage)
    with pytest.raises(RunDirError, match=r"config\.yaml: cannot be read \(.*\); the run"):
        rundir.write_config(tmp_path, run)
    args = ["compare", "action_masking_study_corrected", "--set", "targets.count=3", "--set",
            "horizon_steps=2", "--policies", "random", "--episodes", "1", "--workers", "1",
            "--quiet", "--out", str(tmp_path)]  # fmt: skip
    assert main(args) == 2
