"""The comparison tool: pairing, workers, resume after interruption, CLI smoke runs."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml

from ssa_marl.cli import main
from ssa_marl.experiments import ExperimentError, compare, run_episode
from ssa_marl.experiments.rundir import finished_episodes
from ssa_marl.scenario import load_scenario

TINY = {"targets.count": 8, "horizon_steps": 12}


def tiny(name="action_masking_study", **extra):
    return load_scenario(name, {**TINY, **extra})


def records(out):
    return [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]


def strip_time(rows):
    return sorted(
        ({k: v for k, v in r.items() if k != "wall_time_s"} for r in rows),
        key=lambda r: (r["policy"], r["scheme"], r["episode"]),
    )


def test_compare_writes_every_output(tmp_path):
    out = tmp_path / "run"
    result = compare(
        tiny("environment_encoding_study"),
        ["random", "greedy", "coordinated_greedy"],
        ["decentralised", "centralised"],
        episodes=3,
        seed=10,
        out_dir=out,
        progress=False,
    )
    assert result["unsupported"] == [("coordinated_greedy", "decentralised")]
    rows = records(out)
    assert len(rows) == 15 == result["ran"]
    contract = {
        "policy",
        "scheme",
        "episode",
        "seed",
        "mean_trace_pos_final_km2",
        "median_trace_pos_final_km2",
        "null_action_fraction",
        "invalid_action_fraction",
        "nontrivial_opportunities",
        "nontrivial_opportunity_fraction",
        "wasted_opportunity_fraction",
        "failed_observation_fraction",
        "custody_fraction_final",
        "t_custody_0_9",
        "t_custody_0_7",
        "return",
        "duplicate_tasking_fraction",
        "unique_targets_measured",
        "sqrt_fallbacks",
    }
    assert all(contract <= set(r) for r in rows)
    assert {r["seed"] for r in rows} == {10, 11, 12}  # episode k uses seed + k, for every policy
    for r in rows:
        series = np.load(
            out / "timeseries" / f"{r['policy']}__{r['scheme']}" / f"episode_{r['episode']:05d}.npz"
        )
        assert series["mean_trace_pos_km2"][-1] == pytest.approx(r["mean_trace_pos_final_km2"])
    config = yaml.safe_load((out / "config.yaml").read_text())
    assert config["scenario"]["targets"]["count"] == 8 and config["seed"] == 10
    assert (out / "summary.csv").exists() and result["report"] == out / "report.md"


def test_paired_episodes_share_initial_conditions():
    scenario = tiny()
    a, sa = run_episode(scenario, "greedy", "decentralised", 5)
    _, sb = run_episode(scenario, "random", "centralised", 5)
    assert sa["mean_trace_pos_km2"][0] == sb["mean_trace_pos_km2"][0]  # same catalogue at t = 0
    c, _ = run_episode(scenario, "greedy", "decentralised", 5)
    assert a == c  # deterministic


def test_workers_do_not_change_results(tmp_path):
    kwargs = dict(
        policies=["random", "forecast_greedy"],
        schemes=["decentralised"],
        episodes=3,
        seed=0,
        progress=False,
    )
    compare(tiny(), out_dir=tmp_path / "one", workers=1, **kwargs)
    compare(tiny(), out_dir=tmp_path / "two", workers=2, **kwargs)
    assert strip_time(records(tmp_path / "one")) == strip_time(records(tmp_path / "two"))


def test_resume_skips_finished_and_redoes_a_corrupt_line(tmp_path):
    out = tmp_path / "run"
    kwargs = dict(
        policies=["greedy"], schemes=["decentralised"], seed=3, out_dir=out, progress=False
    )
    first = compare(tiny(), episodes=2, **kwargs)
    assert first["ran"] == 2
    with open(out / "episodes.jsonl", "a") as f:
        f.write('{"policy": "greedy", "scheme": "decentralised", "epis')  # a killed write
    with pytest.warns(UserWarning, match="corrupt"):
        second = compare(tiny(), episodes=4, **kwargs)
    assert (second["ran"], second["skipped_finished"]) == (2, 2)
    rows = records(out)
    assert sorted(r["episode"] for r in rows) == [0, 1, 2, 3]
    reference = tmp_path / "reference"
    compare(tiny(), episodes=4, **{**kwargs, "out_dir": reference})
    assert strip_time(rows) == strip_time(records(reference))


def test_resume_refuses_a_different_run(tmp_path):
    compare(tiny(), ["null"], ["centralised"], 1, 0, tmp_path, progress=False)
    with pytest.raises(ExperimentError, match="different seed"):
        compare(tiny(), ["null"], ["centralised"], 1, 1, tmp_path, progress=False)
    with pytest.raises(ExperimentError, match="different scenario"):
        compare(
            tiny(**{"targets.count": 9}), ["null"], ["centralised"], 1, 0, tmp_path, progress=False
        )


def test_killed_run_resumes_without_loss_or_duplicates(tmp_path):
    out = tmp_path / "killed"
    cmd = [
        sys.executable,
        "-m",
        "ssa_marl.cli",
        "compare",
        "action_masking_study",
        "--set",
        "targets.count=30",
        "--set",
        "horizon_steps=60",
        "--policies",
        "greedy,random",
        "--scheme",
        "decentralised",
        "--episodes",
        "12",
        "--workers",
        "1",
        "--quiet",
        "--out",
        str(out),
    ]
    proc = subprocess.Popen(
        cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )
    deadline = time.time() + 120
    while time.time() < deadline:
        path = out / "episodes.jsonl"
        if path.exists() and path.read_text().count("\n") >= 3:
            break
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    done_before = len(finished_episodes(out))
    assert 3 <= done_before < 24
    result = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    rows = records(out)
    keys = [(r["policy"], r["episode"]) for r in rows]
    assert len(keys) == len(set(keys)) == 24
    assert f"{done_before} already finished" in result.stdout


def test_cli_compare_run_and_calibrate(tmp_path, capsys):
    out = tmp_path / "cli"
    args = ["--set", "targets.count=6", "--set", "horizon_steps=8"]
    assert (
        main(
            [
                "compare",
                "environment_encoding_study",
                *args,
                "--policies",
                "greedy,null",
                "--scheme",
                "centralised",
                "--episodes",
                "2",
                "--workers",
                "1",
                "--quiet",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    assert f"report: {out / 'report.md'}" in capsys.readouterr().out

    gif = tmp_path / "episode.gif"
    assert (
        main(
            [
                "run",
                "action_masking_study",
                *args,
                "--policy",
                "forecast_greedy",
                "--seed",
                "3",
                "--render",
                str(gif),
            ]
        )
        == 0
    )
    text = capsys.readouterr().out
    assert text.count("step ") == 8 and "mean_trace_pos_final_km2" in text
    assert gif.exists() and gif.read_bytes()[:3] == b"GIF"
    frames = tmp_path / "frames"
    assert (
        main(["run", "action_masking_study", *args, "--every", "0", "--render", str(frames)]) == 0
    )
    assert len(list(frames.glob("frame_*.png"))) == 8
    capsys.readouterr()

    written = tmp_path / "calibrated.yaml"
    assert (
        main(["calibrate-reward", "environment_encoding_study", *args, "--write", str(written)])
        == 0
    )
    text = capsys.readouterr().out
    for name in ("median_trace_sigmoid", "custody_fraction", "information_gain"):
        assert name in text
    calibrated = load_scenario(str(written))
    assert calibrated.reward.combine == "zscore"
    assert all(c.std is not None and c.std > 0 for c in calibrated.reward.components)


@pytest.mark.parametrize(
    ("argv", "phrase"),
    [
        (["compare", "action_masking_study", "--policies", "greedyy", "--out", "x"], "greedyy"),
        (["compare", "action_masking_study", "--scheme", "both2", "--out", "x"], "--scheme"),
        (["run", "action_masking_study", "--policy", "coordinated_greedy"], "centralised only"),
        (["run", "action_masking_study", "--policy", "nosuch.module:Thing"], "cannot load"),
    ],
)
def test_cli_usage_errors(argv, phrase, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    assert phrase in capsys.readouterr().err


FAILING = """
from ssa_marl.policies import GreedyPolicy


class FailsLate(GreedyPolicy):
    name = "fails_late"

    def act(self, observation, mask, info):
        if info["step"] == 5 and info["sensor"] == 0:
            raise RuntimeError("boom")
        return super().act(observation, mask, info)
"""


@pytest.mark.parametrize("workers", [1, 2])
def test_a_failing_policy_stops_compare_naming_its_episode(tmp_path, monkeypatch, capsys, workers):
    (tmp_path / "failing_policies.py").write_text(FAILING)
    monkeypatch.syspath_prepend(str(tmp_path))
    out = tmp_path / "run"
    argv = ["compare", "action_masking_study", "--set", "targets.count=8", "--set",
            "horizon_steps=12", "--policies", "greedy,failing_policies:FailsLate", "--scheme",
            "decentralised", "--episodes", "3", "--seed", "4", "--workers", str(workers),
            "--quiet", "--out", str(out)]  # fmt: skip
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert re.search(
        r"policy 'failing_policies:FailsLate' \(decentralised\) failed in episode ([0-2]) "
        r"\(environment seed [4-6]\): RuntimeError: boom",
        err,
    )
    assert "finished episodes are kept" in err
    kept = {r["policy"] for r in records(out)}
    assert "greedy" in kept and "failing_policies:FailsLate" not in kept
    assert len([r for r in records(out) if r["policy"] == "greedy"]) == 3


def test_nothing_to_run_is_a_usage_error(capsys, tmp_path):
    argv = ["compare", "action_masking_study", "--policies", "coordinated_greedy", "--scheme",
            "decentralised", "--out", str(tmp_path / "x")]  # fmt: skip
    assert main(argv) == 2
    assert "centralised only" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()
