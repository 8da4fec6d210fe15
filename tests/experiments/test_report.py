"""Comparison-run reports (ssa_marl.experiments.report) on a synthetic run directory with known
values."""

from __future__ import annotations

import csv
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
import yaml

from ssa_marl.experiments import report

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
HORIZON = 20

# P̄(T) per (policy, scheme), episodes 0..4. Paired with greedy (decentralised), the best by
# median (300): greedy (centralised) loses in 4 of 5 episodes, random (decentralised) in 3 of 5
# (episodes 0, 2, 3), random (centralised) in all 5.
FINAL_TRACE = {
    ("greedy", "decentralised"): [100.0, 200.0, 300.0, 400.0, 1000.0],
    ("greedy", "centralised"): [150.0, 250.0, 350.0, 450.0, 550.0],
    ("random", "decentralised"): [120.0, 150.0, 500.0, 600.0, 700.0],
    ("random", "centralised"): [1000.0, 2000.0, 3000.0, 4000.0, 5000.0],
}
# t_0.9: greedy (decentralised) never fell to 0.9 in episodes 1 and 4.
T_09 = {
    ("greedy", "decentralised"): [10, None, 30, 40, None],
    ("greedy", "centralised"): [5, 6, 7, 8, 9],
    ("random", "decentralised"): [1, 2, 3, 4, 5],
    ("random", "centralised"): [2, 2, 2, 2, 2],
}
# F_na: the last episode of greedy (decentralised) has it undefined (n = 4).
F_NA = [0.1, 0.2, 0.3, 0.4, None]


def _record(policy: str, scheme: str, k: int) -> dict:
    group = (policy, scheme)
    return {
        "policy": policy,
        "scheme": scheme,
        "episode": k,
        "seed": 1000 + k,
        "mean_trace_pos_final_km2": FINAL_TRACE[group][k],
        "median_trace_pos_final_km2": FINAL_TRACE[group][k] / 2,
        "mean_trace_pos_avg_km2": FINAL_TRACE[group][k] / 3,
        "null_action_fraction": F_NA[k] if group == ("greedy", "decentralised") else 0.0,
        "invalid_action_fraction": 0.0,
        "nontrivial_opportunities": 40 - k,
        "nontrivial_opportunity_fraction": 1.0 - 0.1 * k,
        "wasted_opportunity_fraction": 0.05 * k,
        "failed_observation_fraction": None if k == 0 else 0.1,
        "custody_fraction_final": 0.5,
        "t_custody_0_9": T_09[group][k],
        "t_custody_0_7": None,
        "return": -1.5 * k,
        "duplicate_tasking_fraction": 0.0,
        "unique_targets_measured": 3,
        "sqrt_fallbacks": 0,
        "psd_repairs": 0,
        "measurements": 10 + k,
        "steps": HORIZON - k,
        "wall_time_s": 0.25,
        "my_extra": 2.0 * k,  # unknown numeric key: an extra metric
        "note": "text",  # non-numeric: skipped
        "truncated": False,  # booleans are not metrics
    }


def _write_run(
    out_dir: Path,
    records: list[dict],
    *,
    custody: bool = True,
    corrupt_tail: bool = False,
    timeseries: bool = True,
) -> Path:
    out_dir.mkdir(parents=True, exist_ok=True)
    scenario = {
        "name": "synthetic_study",
        "time_step_s": 100,
        "horizon_steps": HORIZON,
        "sensors": {"sites": [{"name": "s0"}, {"name": "s1"}]},
        "targets": {"count": 4},
        "filter": {"square_root": "cholesky"},
        "custody_threshold_km2": 4000 if custody else None,
    }
    config = {
        "command": ["ssa-marl", "compare", "synthetic_study", "--episodes", "5"],
        "scenario": scenario,
        "policies": list(dict.fromkeys(r["policy"] for r in records)),
        "scheme": "both",
        "episodes": 5,
        "seed": 1000,
    }
    (out_dir / "config.yaml").write_text(yaml.safe_dump(config), encoding="utf-8")
    lines = [json.dumps(r) for r in records]
    text = "\n".join(lines) + "\n"
    if corrupt_tail:
        text += '{"policy": "greedy", "scheme": "decentr'  # a killed writer
    (out_dir / "episodes.jsonl").write_text(text, encoding="utf-8")
    if timeseries:
        for r in records:
            folder = out_dir / "timeseries" / f"{r['policy']}__{r['scheme']}"
            folder.mkdir(parents=True, exist_ok=True)
            steps = HORIZON - r["episode"]  # episodes end early: different lengths
            trace = np.linspace(1.0, r["mean_trace_pos_final_km2"] or 1.0, steps + 1)
            trace[0] = 0.0  # a zero on the log axis
            np.savez(
                folder / f"episode_{r['episode']:05d}.npz",
                step=np.arange(steps + 1),
                mean_trace_pos_km2=trace,
                median_trace_pos_km2=trace / 2,
                custody_fraction=np.linspace(1.0, 0.5, steps + 1),
                reward=np.full(steps, -1.0),
            )
    return out_dir


def _records() -> list[dict]:
    # Written centralised-first and interleaved, to check the ordering of summaries.
    return [
        _record(policy, scheme, k)
        for k in range(5)
        for policy in ("greedy", "random")
        for scheme in ("centralised", "decentralised")
    ]


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    return _write_run(tmp_path_factory.mktemp("run"), _records(), corrupt_tail=True)


@pytest.fixture(scope="module")
def written(run_dir: Path) -> tuple[Path, str]:
    with pytest.warns(RuntimeWarning, match="skipped"):
        path = report.write_report(run_dir)
    return path, path.read_text(encoding="utf-8")


def test_load_episodes_skips_corrupt_line(run_dir: Path) -> None:
    with pytest.warns(RuntimeWarning, match=r"episodes.jsonl:21: skipped"):
        episodes = report.load_episodes(run_dir)
    assert len(episodes) == 20
    assert episodes[0]["policy"] == "greedy" and episodes[0]["scheme"] == "centralised"


def test_load_timeseries_pads_with_last_value(run_dir: Path) -> None:
    series = report.load_timeseries(run_dir, "greedy", "decentralised")
    trace = series["mean_trace_pos_km2"]
    assert trace.shape == (5, HORIZON + 1)
    assert series["reward"].shape == (5, HORIZON)
    # episode 4 has T = 16 steps: steps 17..20 repeat its final value
    np.testing.assert_array_equal(trace[4, 16:], np.full(5, 1000.0))
    assert report.load_timeseries(run_dir, "nobody", "centralised") == {}


def test_load_timeseries_files(tmp_path: Path) -> None:
    folder = tmp_path / "timeseries" / "sb3.model__centralised"  # ':' is written as '.'
    folder.mkdir(parents=True)
    for k, length in ((0, 4), (1, 2), (2, 3)):
        np.savez(folder / f"episode_{k:05d}.npz", custody_fraction=np.linspace(1, 0.5, length))
    np.savez(folder / "episode_00003.tmp.npz", custody_fraction=np.zeros(9))  # writer's temp
    (folder / "episode_00004.npz").write_bytes(b"PK\x03\x04 truncated")
    with pytest.warns(RuntimeWarning, match="episode_00004.npz: skipped"):
        series = report.load_timeseries(tmp_path, "sb3:model", "centralised")
    np.testing.assert_allclose(
        series["custody_fraction"],
        [[1, 5 / 6, 2 / 3, 0.5], [1, 0.5, 0.5, 0.5], [1, 0.75, 0.5, 0.5]],
    )
    only = report.load_timeseries(tmp_path, "sb3:model", "centralised", episodes=[1])
    np.testing.assert_allclose(only["custody_fraction"], [[1, 0.5]])


def _row(rows: list[dict], policy: str, scheme: str, metric: str) -> dict:
    (row,) = [
        r for r in rows if (r["policy"], r["scheme"], r["metric"]) == (policy, scheme, metric)
    ]
    return row


def test_summarise_hand_computed() -> None:
    rows = report.summarise(_records())
    assert set(rows[0]) == set(report.SUMMARY_COLUMNS)

    # [100, 200, 300, 400, 1000]: deviations from the mean 400 are -300, -200, -100, 0, 600
    row = _row(rows, "greedy", "decentralised", "mean_trace_pos_final_km2")
    assert (row["n"], row["median"], row["q25"], row["q75"]) == (5, 300.0, 200.0, 400.0)
    assert row["iqr"] == 200.0 and row["mean"] == 400.0
    assert row["std"] == pytest.approx(math.sqrt(500_000 / 5))  # population std

    # [0.1, 0.2, 0.3, 0.4] (one null): linear interpolation at rank 0.75, 1.5, 2.25
    row = _row(rows, "greedy", "decentralised", "null_action_fraction")
    assert row["n"] == 4
    assert row["q25"] == pytest.approx(0.175)
    assert row["median"] == pytest.approx(0.25)
    assert row["q75"] == pytest.approx(0.325)
    assert row["mean"] == pytest.approx(0.25)
    assert row["std"] == pytest.approx(math.sqrt(0.05 / 4))

    # t_0.9 = [10, 30, 40] (two nulls)
    row = _row(rows, "greedy", "decentralised", "t_custody_0_9")
    assert (row["n"], row["median"], row["q25"], row["q75"]) == (3, 30.0, 20.0, 35.0)
    assert row["mean"] == pytest.approx(80 / 3)
    assert row["std"] == pytest.approx(np.std([10.0, 30.0, 40.0]))

    # all null: n = 0 and every statistic None
    row = _row(rows, "random", "centralised", "t_custody_0_7")
    assert row["n"] == 0
    assert all(row[c] is None for c in ("median", "q25", "q75", "iqr", "mean", "std"))

    # all equal
    row = _row(rows, "random", "centralised", "t_custody_0_9")
    assert (row["median"], row["iqr"], row["std"]) == (2.0, 0.0, 0.0)

    metrics = {r["metric"] for r in rows}
    assert "my_extra" in metrics
    assert not metrics & {"note", "truncated", "episode", "seed", "policy", "scheme"}


def test_summarise_ordering() -> None:
    rows = report.summarise(_records())
    groups = list(dict.fromkeys((r["policy"], r["scheme"]) for r in rows))
    assert groups == [
        ("greedy", "decentralised"),
        ("greedy", "centralised"),
        ("random", "decentralised"),
        ("random", "centralised"),
    ]
    metrics = list(dict.fromkeys(r["metric"] for r in rows))
    assert metrics[0] == "mean_trace_pos_final_km2" and metrics[-1] == "my_extra"


def test_summary_csv(written: tuple[Path, str], run_dir: Path) -> None:
    path = run_dir / "summary.csv"
    header = path.read_text(encoding="utf-8").splitlines()[0]
    assert header == "policy,scheme,metric,n,median,q25,q75,iqr,mean,std"
    with path.open(newline="", encoding="utf-8") as f:
        table = list(csv.reader(f))
    cells = {tuple(r[:3]): r for r in table[1:]}
    assert cells[("random", "centralised", "t_custody_0_7")][3:] == ["0"] + [""] * 6
    assert float(cells[("greedy", "decentralised", "mean_trace_pos_final_km2")][4]) == 300.0


def test_figures_are_pngs(written: tuple[Path, str], run_dir: Path) -> None:
    names = [
        "final_mean_trace_box.png",
        "action_fractions_box.png",
        "trace_timeseries.png",
        "custody_timeseries.png",
        "custody_time_box.png",
    ]
    for name in names:
        path = run_dir / "figures" / name
        assert path.read_bytes()[:8] == PNG_MAGIC, name
        assert path.stat().st_size > 5_000, name


def test_report_contents(written: tuple[Path, str]) -> None:
    path, text = written
    assert path.name == "report.md"
    assert text.startswith("# Comparison report: synthetic_study")
    assert "ssa-marl compare synthetic_study --episodes 5" in text
    assert "N = 4 targets, M = 2 sensors, T = 20 steps, dt = 100 s" in text
    assert "filter.square_root = cholesky" in text
    assert "Skipped 1 unreadable line" in text
    for policy in ("greedy", "random"):
        for scheme in ("decentralised", "centralised"):
            assert f"| {policy} ({scheme}) |" in text
            assert f"| {policy} | {scheme} | 5 of 5 |" in text
    for name in ("final_mean_trace_box", "action_fractions_box", "trace_timeseries"):
        assert f"(figures/{name}.png)" in text
    assert "(figures/custody_timeseries.png)" in text
    assert "(figures/custody_time_box.png)" in text
    # every metric named in the results links to its definition, which is in the report
    links = re.findall(r"\]\(#(metric-[a-z0-9_]+)\)", text)
    assert "metric-mean_trace_pos_final_km2" in links
    assert all(f'<a id="{anchor}"></a>' in text for anchor in links)
    # results cell: median [q25, q75] with 3 significant figures
    assert "| greedy (decentralised) | 300 [200, 400] |" in text
    assert "30 [20, 35]; never in 2" in text

    reading = text.split("## Reading", 1)[1]
    assert "greedy (decentralised) has the lowest median P̄(T), 300 km²" in reading
    assert "next lowest, greedy (centralised), has 1.17 times as much (350 km²)" in reading
    assert "highest, random (centralised), has 10.0 times as much (3e+03 km²)" in reading
    assert "For greedy, the centralised median P̄(T) is 1.17 times the decentralised" in reading
    assert "For random, the centralised median P̄(T) is 6.00 times the decentralised" in reading
    # censored median of [10, 30, 40, never, never] is 40, not the 30 of the reached ones
    assert "Custody is kept longest by greedy (decentralised): median t_0.9 = 40 steps" in reading
    assert "against 7 steps for the next, greedy (centralised)" in reading
    # each group's paired record against the best, and against greedy in its own scheme
    assert (
        "greedy (centralised) beat greedy (decentralised) in 1 of 5 paired episodes and lost 4"
        in reading
    )
    assert (
        "random (decentralised) beat greedy (decentralised) in 2 of 5 paired episodes and lost 3"
        in reading
    )
    assert (
        "random (centralised) beat greedy (decentralised) in 0 of 5 paired episodes and lost 5; "
        "it beat greedy (centralised) in 0 of 5 paired episodes and lost 5."
    ) in reading
    assert "despite the higher median" not in reading  # nobody wins most episodes off the best


def test_no_custody_scenario(tmp_path: Path) -> None:
    out = _write_run(tmp_path, _records(), custody=False)
    text = report.write_report(out).read_text(encoding="utf-8")
    assert not (out / "figures" / "custody_timeseries.png").exists()
    assert not (out / "figures" / "custody_time_box.png").exists()
    assert "custody_time" not in text
    assert "Custody is kept longest" not in text and "t_0.9" not in text
    assert "custody not tracked" in text
    _assert_figures(out, custody=False)


def test_paired_counts_ignore_unshared_and_mismatched_episodes(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(report, "make_figures", lambda *args, **kwargs: [])  # text only
    records = [r for r in _records() if r["scheme"] == "decentralised"]
    records = [r for r in records if not (r["policy"] == "random" and r["episode"] == 0)]
    for r in records:
        if r["policy"] == "random" and r["episode"] == 2:
            r["seed"] = 7  # different initial conditions: not a pair
    out = _write_run(tmp_path, records, timeseries=False)
    text = report.write_report(out).read_text(encoding="utf-8")
    # shared and same seed: episodes 1, 3, 4 -> greedy wins only in 3
    assert (
        "random (decentralised) beat greedy (decentralised) in 2 of 3 paired episodes and lost 1"
        in text
    )
    assert (
        "it wins most paired episodes against greedy (decentralised) despite the higher median"
    ) in text
    assert "1 episode(s) with different seeds were not paired" in text
    assert "| random | centralised | 0 of 5 |" in text


def _set_all(records: list[dict], value: float | None) -> list[dict]:
    for r in records:
        r.update(dict.fromkeys(report.METRICS, value))
    return records


def _assert_figures(out: Path, custody: bool = True) -> None:
    names = [n for n in report.markdown._FIGURE_CAPTIONS if custody or "custody" not in n]
    for name in names:
        assert (out / "figures" / name).read_bytes()[:8] == PNG_MAGIC, name


def test_degenerate_groups_do_not_crash(tmp_path: Path) -> None:
    by_group: dict[tuple[str, str], list[dict]] = {}
    for r in _records():
        by_group.setdefault((r["policy"], r["scheme"]), []).append(r)
    records = [
        *_set_all(by_group[("greedy", "decentralised")], 1.0),  # all equal
        *_set_all(by_group[("greedy", "centralised")], None),  # all null
        *_set_all(by_group[("random", "decentralised")], 0.0),  # zeros on log axes
        by_group[("random", "centralised")][0],  # a single episode
    ]
    out = _write_run(tmp_path, records)
    text = report.write_report(out).read_text(encoding="utf-8")
    _assert_figures(out)
    assert "random (decentralised) has the lowest median P̄(T), 0 km²" in text
    assert "Ratios are undefined because the lowest median is 0" in text
    assert "No P̄(T) values for greedy (centralised)." in text
    assert (
        "random (centralised) beat random (decentralised) in 0 of 1 paired episodes and lost 1"
        in text
    )
    assert "greedy (centralised) and random (decentralised) have no paired episodes" in text


def test_single_episode_reading(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # figures of a one-episode group are drawn in test_degenerate_groups_do_not_crash
    monkeypatch.setattr(report, "make_figures", lambda *args, **kwargs: [])  # text only
    out = _write_run(tmp_path, [_record("greedy", "decentralised", 0)], timeseries=False)
    text = report.write_report(out).read_text(encoding="utf-8")
    assert "Only greedy (decentralised) has final mean trace values: median P̄(T) = 100" in text
    assert "greedy (decentralised) has a median t_0.9 of 10 steps." in text
    assert "paired episodes" not in text


def test_all_null(tmp_path: Path) -> None:
    out = _write_run(tmp_path, _set_all(_records(), None), timeseries=False)
    text = report.write_report(out).read_text(encoding="utf-8")
    _assert_figures(out)
    assert "nothing to rank" in text


def test_all_equal_reading(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(report, "make_figures", lambda *args, **kwargs: [])  # text only
    out = _write_run(tmp_path, _set_all(_records(), 1.0), timeseries=False)
    text = report.write_report(out).read_text(encoding="utf-8")
    assert "All 4 policy x scheme combinations have the same median P̄(T), 1 km²" in text
    assert (
        "random (centralised) beat greedy (decentralised) in 0 of 5 paired episodes and lost 0 "
        "(tied in 5)" in text
    )
    assert "All policy x scheme combinations have the same median t_0.9, 1 steps" in text


def test_divergence_warning(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(report, "make_figures", lambda *args, **kwargs: [])  # text only
    calm = report.write_report(_write_run(tmp_path / "calm", _records(), timeseries=False))
    assert "diverged" not in calm.read_text(encoding="utf-8")
    records = _records()
    for r in records:
        if r["policy"] == "random":
            r["mean_trace_pos_final_km2"] = 3e15
    text = report.write_report(_write_run(tmp_path / "wild", records, timeseries=False))
    text = text.read_text(encoding="utf-8")
    assert (
        "**Warning: the catalogue diverged** for random (decentralised), random (centralised)"
        in text
    )
    assert "greedy (decentralised), " not in text.split("diverged** for")[1].split(":")[0]


def test_the_report_describes_every_episode_metric() -> None:
    """No drift between what an episode records and what the report can name."""
    from ssa_marl.experiments.metrics import METRICS as RECORDED

    assert set(report.METRICS) - set(RECORDED) == {"wall_time_s"}  # added by compare
    assert set(RECORDED) <= set(report.METRICS)


def test_ties_read_as_ties_and_a_policy_s_wins_over_greedy_are_named(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A tie is never "1.00 times ... higher"; a policy behind on the median that beats greedy
    in most paired episodes is reported so (its wins against the best and against greedy)."""
    monkeypatch.setattr(report, "make_figures", lambda *args, **kwargs: [])  # text only
    values = {
        ("greedy", "decentralised"): [61.20, 61.20, 61.20, 50.0, 70.0],  # median 61.2
        ("greedy", "centralised"): [61.21, 61.21, 61.21, 50.0, 70.0],  # 61.21: the same to 3 s.f.
        ("ppo", "decentralised"): [61.0, 61.0, 61.0, 90.0, 90.0],  # median 61, wins 3 of 5
        ("ppo", "centralised"): [61.0, 61.0, 61.0, 90.0, 90.0],  # exactly decentralised's
        ("slow", "decentralised"): [40.0, 40.0, 80.0, 80.0, 80.0],  # median 80, wins 2 of 5
    }
    records = []
    for (policy, scheme), finals in values.items():
        for k, final in enumerate(finals):
            record = _record("greedy", scheme, k)
            record.update(policy=policy, mean_trace_pos_final_km2=final)
            records.append(record)
    text = report.write_report(_write_run(tmp_path, records, timeseries=False)).read_text()
    reading = " ".join(text.split("## Reading", 1)[1].split("## Paired wins")[0].split())
    assert (
        "For greedy, the two schemes tie to three significant figures: median P̄(T) 61.2 km² "
        "in both."
    ) in reading
    assert "For ppo, the two schemes tie: median P̄(T) 61 km² in both." in reading
    assert "1.00 times" not in reading
    # the ppo rows tie exactly, and are the best
    assert "ppo (decentralised) and ppo (centralised) share the lowest median P̄(T), 61" in reading
    # 61.2 is not 61, nor "1.00 times" it
    assert "the next lowest, greedy (decentralised), has 1.003 times as much (61.2 km²)" in reading
    # slow loses on the median but wins most episodes against the best: named as such
    assert (
        "slow (decentralised) beat ppo (decentralised) in 4 of 5 paired episodes and lost 1; "
        "it wins most paired episodes against ppo (decentralised) despite the higher median; "
        "it beat greedy (decentralised) in 2 of 5 paired episodes and lost 3."
    ) in reading
    # the best's own wins against greedy are there too
    assert (
        "ppo (decentralised) beat greedy (decentralised) in 3 of 5 paired episodes and lost 2"
    ) in reading
    assert (
        "greedy (decentralised) beat ppo (decentralised) in 2 of 5 paired episodes and lost 3"
        in reading
    )
