"""The benchmark: the task registry, the leaderboard's numbers against an independent
computation from episodes.jsonl, a tiny `ssa-marl benchmark` with resume, and the coordination
task's finding at a small size."""

from __future__ import annotations

import csv
import dataclasses
import json
import re

import numpy as np
import pytest

from ssa_marl.cli import main
from ssa_marl.experiments import run_episode
from ssa_marl.experiments.benchmark import benchmark, entry_dir, leaderboard_rows, write_leaderboard
from ssa_marl.experiments.metrics import METRICS
from ssa_marl.experiments.report.statistics import paired_bootstrap
from ssa_marl.experiments.tasks import TASKS, BenchmarkTask, Split


def test_every_task_and_split_loads_and_names_its_version_and_metric():
    assert set(TASKS) == {"masking-v1", "custody-v1", "coordination-v1", "catalogue-v1"}
    for name, task in TASKS.items():
        assert re.fullmatch(r"[a-z]+-v\d+", name) and task.metric in METRICS
        assert task.seed != 0  # away from the training default
        base = task.load()
        assert base.name == task.scenario and task.splits
        for split in task.splits:
            held_out = task.load(split.name)
            assert held_out.to_dict() != base.to_dict(), split.name  # it does change something
    assert TASKS["custody-v1"].load().custody_threshold_km2 is not None  # the metric exists
    with pytest.raises(ValueError, match="masking-v1 has no split 'n7'; allowed: other_network"):
        TASKS["masking-v1"].load("n7")


def test_the_paired_bootstrap_interval_matches_scipy():
    from scipy.stats import bootstrap

    rng = np.random.default_rng(4)
    a, b = rng.normal(1.0, 2.0, 300), rng.normal(0.0, 2.0, 300)
    mean, low, high = paired_bootstrap(a, b)
    ref = bootstrap((a - b,), np.mean, method="percentile", n_resamples=4000,
                    random_state=np.random.default_rng(0)).confidence_interval  # fmt: skip
    assert mean == pytest.approx(np.mean(a - b))
    assert low == pytest.approx(ref.low, abs=0.04) and high == pytest.approx(ref.high, abs=0.04)
    assert paired_bootstrap(a, b) == (mean, low, high)  # seeded: the same numbers every run


TINY = BenchmarkTask("tiny-v1", "environment_encoding_study_corrected",
                     {"targets.count": 4, "horizon_steps": 6}, "mean_trace_pos_final_km2",
                     False, 500, "a tiny task of the tests",
                     (Split("n5", {"targets.count": 5}, "five targets"),))  # fmt: skip


def test_a_tiny_benchmark_runs_resumes_and_ranks_against_an_independent_count(
    tmp_path, monkeypatch, capsys
):
    monkeypatch.setitem(TASKS, "tiny-v1", TINY)
    argv = [
        "benchmark",
        "--tasks",
        "tiny-v1",
        "--policies",
        "random,greedy,coordinated_greedy",
        "--episodes",
        "3",
        "--workers",
        "1",
        "--splits",
        "--quiet",
        "--out",
        str(tmp_path),
    ]
    assert main(argv) == 0
    assert "ran 30 episodes (0 already finished)" in capsys.readouterr().out  # 5 groups x 3 x 2
    assert main(argv) == 0
    assert "ran 0 episodes (30 already finished)" in capsys.readouterr().out
    for entry in (tmp_path / "tiny-v1", tmp_path / "tiny-v1" / "n5"):
        assert (entry / "report.md").exists()
    rows = list(csv.DictReader((tmp_path / "leaderboard.csv").open()))
    assert {r["split"] for r in rows} == {"", "n5"}
    base = [r for r in rows if r["split"] == ""]
    records = [json.loads(line) for line in (tmp_path / "tiny-v1" / "episodes.jsonl").open()]
    values = {}
    for r in records:
        values.setdefault((r["policy"], r["scheme"]), {})[r["episode"]] = r[TINY.metric]
    medians = {g: np.median(list(v.values())) for g, v in values.items()}
    floor = np.mean([m for (p, _), m in medians.items() if p == "random"])
    best = min((g for g in medians if g[0] != "random"), key=medians.get)
    for r in base:
        group = (r["policy"], r["scheme"])
        assert float(r["median"]) == pytest.approx(medians[group])
        expected = (medians[group] - floor) / (medians[best] - floor)
        assert float(r["score"]) == pytest.approx(expected)
        diffs = [values[best][k] - values[group][k] for k in values[group]]  # lower is better
        assert float(r["vs_best_planner"]) == pytest.approx(np.mean(diffs))
        assert float(r["vs_best_low"]) <= float(r["vs_best_planner"]) <= float(r["vs_best_high"])
        wins = sum(d > 0 for d in diffs)
        assert r["wins_vs_best_planner"] == f"{wins}/3"
    assert [float(r["score"]) for r in base] == sorted(
        (float(r["score"]) for r in base), reverse=True
    )
    board = (tmp_path / "leaderboard.md").read_text()
    assert "## tiny-v1 / n5" in board
    assert "a negative score is worse than random" in board
    task_section, split_section = board.split("## tiny-v1\n")[1].split("## tiny-v1 / n5")
    # the metric spelt out, with its symbol, unit and column; the split says what it changes
    assert (
        "Metric: the mean over targets of tr(P_pos) at the final step (P̄(T) mean, km², "
        "`mean_trace_pos_final_km2`); lower is better."
    ) in task_section
    assert split_section.lstrip().startswith("Held out, zero-shot: tiny-v1 with five targets,")
    assert TINY.description not in split_section  # not the task's N beside the split's
    assert "Centralised only, so no decentralised row: coordinated_greedy" in task_section
    assert "n/a (centralised only)" in (tmp_path / "tiny-v1" / "report.md").read_text()


def test_an_unknown_task_is_refused_with_the_names(tmp_path):
    with pytest.raises(ValueError, match=r"unknown task\(s\) 'masking-v9'; allowed: masking-v1"):
        benchmark(["masking-v9"], ["random"], 1, tmp_path, progress=False)


def test_on_the_coordination_task_the_assignment_shares_the_sensors_out():
    scenario = TASKS["coordination-v1"].load()
    scenario = type(scenario).model_validate({**scenario.to_dict(), "horizon_steps": 24})
    for seed in (1, 2):
        greedy, _ = run_episode(scenario, "greedy", "decentralised", seed)
        shared, _ = run_episode(scenario, "assignment", "centralised", seed)
        assert (
            greedy["duplicate_tasking_fraction"] > 0.5 and shared["duplicate_tasking_fraction"] == 0
        )
        assert shared["mean_trace_pos_avg_km2"] < 0.7 * greedy["mean_trace_pos_avg_km2"]


FOUR_ONLY = """
import numpy as np
from ssa_marl.policies import Policy, PolicyError


class FourOnly(Policy):
    \"\"\"A policy that serves catalogues of four targets only (as a fixed-size model does).\"\"\"

    def check(self, scenario, scheme):
        if scenario.num_targets != 4:
            raise PolicyError(f"four_only: needs N = 4, got N = {scenario.num_targets}")

    def act(self, observation, mask, info):
        return int(np.flatnonzero(mask)[-1])
"""


def test_a_policy_that_cannot_serve_a_split_is_left_out_of_it_and_named(tmp_path, monkeypatch):
    monkeypatch.setitem(TASKS, "tiny-v1", TINY)
    (tmp_path / "four_only.py").write_text(FOUR_ONLY)
    monkeypatch.syspath_prepend(str(tmp_path))
    spec = "four_only:FourOnly"
    out = tmp_path / "bench"
    result = benchmark(["tiny-v1"], ["random", spec], 2, out, splits=True, progress=False)
    assert list(result["left_out"]) == ["tiny-v1/n5"]
    assert "needs N = 4, got N = 5" in result["left_out"]["tiny-v1/n5"][spec]
    groups = {(r["split"], r["policy"]) for r in result["rows"]}
    assert ("", spec) in groups and ("n5", spec) not in groups and ("n5", "random") in groups
    board = (out / "leaderboard.md").read_text()
    assert f"Left out of this split: `{spec}`, which cannot serve it" in board
    five = BenchmarkTask("five-v1", TINY.scenario, {"targets.count": 5, "horizon_steps": 6},
                         TINY.metric, False, 500, "five targets")  # fmt: skip
    monkeypatch.setitem(TASKS, "five-v1", five)
    with pytest.raises(ValueError, match="needs N = 4"):  # the task itself stays strict
        benchmark(["five-v1"], [spec], 1, tmp_path / "strict", progress=False)


def test_a_custody_task_shows_the_upper_bound_and_who_reaches_it(tmp_path, monkeypatch):
    # six co-located targets, four steps in view, lost unmeasured within 30 steps
    # (tests/experiments/test_bounds.py): the bound is 4 of 6, which greedy reaches
    task = BenchmarkTask("keep-v1", "environment_encoding_study_corrected",
                         {"targets.count": 6, "horizon_steps": 30, "custody_threshold_km2": 100},
                         "custody_fraction_final", True, 0, "six targets, one pass")  # fmt: skip
    monkeypatch.setitem(TASKS, "keep-v1", task)
    benchmark(["keep-v1"], ["random", "greedy"], 2, tmp_path, progress=False)
    board = (tmp_path / "leaderboard.md").read_text()
    assert "Upper bound on C(T) for any policy" in board
    line = next(x for x in board.splitlines() if x.startswith("Upper bound"))
    assert "median 0.667" in line and "greedy (decentralised) in 2/2" in line
    random_at_bound = re.search(r"random \(decentralised\) in (\d)/2", line)
    assert random_at_bound and int(random_at_bound.group(1)) < 2
    trace = dataclasses.replace(task, metric="mean_trace_pos_final_km2", higher_is_better=False)
    monkeypatch.setitem(TASKS, "keep-v1", trace)
    benchmark(["keep-v1"], ["random"], 1, tmp_path / "trace", progress=False)
    assert "Upper bound" not in (tmp_path / "trace" / "leaderboard.md").read_text()


def _board(out, runs: dict[tuple[str, str], list[float]]) -> str:
    task = TASKS["masking-v1"]
    entry_dir(out, task.name).mkdir(parents=True)
    with open(entry_dir(out, task.name) / "episodes.jsonl", "w") as f:
        for (policy, scheme), values in runs.items():
            for k, v in enumerate(values):
                print(json.dumps({"policy": policy, "scheme": scheme, "episode": k,
                                  task.metric: v}), file=f)  # fmt: skip
    entries = [(task, None)]
    return write_leaderboard(out, leaderboard_rows(out, entries), entries).read_text()


def test_the_leaderboard_never_compares_a_policy_with_itself(tmp_path):
    """Where one policy is best in both schemes (greedy decides the same either way), there is
    no "best centralised against best decentralised" line; where they differ, there is."""
    runs = {
        ("greedy", "decentralised"): [10.0, 11.0],
        ("greedy", "centralised"): [10.0, 11.0],
        ("random", "decentralised"): [50.0, 60.0],
        ("random", "centralised"): [55.0, 58.0],
    }
    board = _board(tmp_path / "same", runs)
    assert "Best centralised" not in board
    assert "greedy is the best policy in both schemes" in board
    assert "Centralised only" not in board  # every policy has both rows
    runs[("assignment", "centralised")] = [5.0, 6.0]
    board = _board(tmp_path / "other", runs)
    assert (
        "Best centralised (assignment) against best decentralised (greedy): 5 [5, 5], "
        "centralised better in 2/2 paired episodes: centralised is better."
    ) in board
    assert "Centralised only, so no decentralised row: assignment" in board
