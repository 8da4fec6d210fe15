"""ssa-marl sweep: the trial list, a tiny sweep with validation, resume, the Ray Tune backend.

Needs the train extra (skipped without it); the Ray test also the ray extra.
"""

from __future__ import annotations

import csv
import json
import math
import shutil
from pathlib import Path

import pytest

pytest.importorskip("stable_baselines3")

from ssa_marl.cli import main
from ssa_marl.errors import SweepError
from ssa_marl.training.sweep import sweep
from ssa_marl.training.sweep_spec import check_sweep, read_sweep, trials

TINY = {
    "name": "test",
    "train": {
        "scenario": "environment_encoding_study_corrected",
        "scheme": "centralised",
        "timesteps": 300,
        "hyper": {"rollout_steps": 100, "batch_size": 50, "n_epochs": 1, "net_arch": [16]},
        "overrides": {"horizon_steps": 20},
    },
    "grid": {"hyper.learning_rate": [1.0e-4, 1.0e-3], "set.targets.count": [3, 4]},
    "select": {"group_by": ["set.targets.count"]},
    "validation": {"episodes": 2, "seed": 50},
}


def table(path: Path) -> list[dict]:
    with open(path, newline="") as handle:
        return list(csv.DictReader(handle))


def test_the_trial_list_is_the_grid_times_the_draws_and_is_reproducible():
    spec = check_sweep({
        **TINY,
        "random": {"samples": 3, "seed": 7, "hyper.ent_coef": {"loguniform": [1e-4, 1e-2]},
                   "hyper.activation": {"choice": ["tanh", "relu"]}},
    })  # fmt: skip
    listed = trials(spec)
    assert len(listed) == 4 * 3 and len({t.id for t in listed}) == 12
    assert [t.id for t in listed] == [t.id for t in trials(spec)]  # same seed, same draws
    coefs = [t.fields["hyper"]["ent_coef"] for t in listed]
    assert all(1e-4 <= c <= 1e-2 for c in coefs) and len(set(coefs)) == 12
    assert {t.fields["hyper"]["activation"] for t in listed} == {"tanh", "relu"}
    first = listed[0]
    assert first.fields["overrides"] == {"horizon_steps": 20, "targets.count": 3}
    assert first.fields["hyper"]["learning_rate"] == 1e-4 and first.fields["hyper"]["n_epochs"] == 1
    spread = math.log10(max(coefs)) - math.log10(min(coefs))
    assert spread > 1.0  # log-uniform over two decades


def test_the_bundled_chapter_6_grid_is_table_5_9():
    spec = read_sweep("dissertation_ch6")
    listed = trials(spec)
    assert len(listed) == 48 * 15 * 2
    groups = {t.group(spec["select"]["group_by"]) for t in listed}
    assert len(groups) == 30
    assert sorted({t.params["set.targets.count"] for t in listed}) == [
        *range(2, 11), 15, 20, 25, 30, 35, 40
    ]  # fmt: skip
    assert {t.fields["timesteps"] for t in listed} == {80_000}


@pytest.mark.parametrize(
    ("change", "phrase"),
    [
        ({"grid": {"hyper.learning_rate": []}}, "non-empty list"),
        ({"grid": {"learning_rate": [1e-4]}}, "TrainConfig field, hyper.<key> or set."),
        ({"select": {"group_by": ["set.horizon_steps"]}}, "is not a grid or random key"),
        ({"select": {"metric": "loss"}}, "return | custody"),
        ({"random": {"hyper.ent_coef": {"normal": [0, 1]}}}, "loguniform"),
        ({"validation": {"episodez": 3}}, "unknown keys ['episodez']"),
        ({"trian": {}}, "unknown keys ['trian']"),  # codespell:ignore trian
    ],
)
def test_bad_sweeps_are_refused(change, phrase):
    with pytest.raises(SweepError) as info:
        check_sweep({**TINY, **change})
    assert phrase in str(info.value)


def test_a_tiny_sweep_trains_selects_validates_and_resumes(tmp_path):
    out = tmp_path / "sweep"
    result = sweep(TINY, out, workers=2, progress=False)
    assert (result["trials"], result["trained"]) == (4, 4)
    rows = table(out / "trials.csv")
    assert [r["status"] for r in rows] == ["finished"] * 4
    assert {int(r["env_steps"]) for r in rows} == {300}
    for count in ("3", "4"):  # the best of each size by its final return
        group = [r for r in rows if r["set.targets.count"] == count]
        best = max(group, key=lambda r: float(r["return"]))
        assert result["best"][f"set.targets.count={count}"] == best["id"]
        episodes = out / "validation" / f"set.targets.count={count}" / "episodes.jsonl"
        records = [json.loads(line) for line in episodes.read_text().splitlines()]
        policies = {r["policy"] for r in records}
        assert policies == {f"sb3:{(out / 'trials' / best['id']).resolve()}", "greedy", "random"}
        assert all(r["seed"] in (50, 51) and r["steps"] == 20 for r in records)
    report = (out / "report.md").read_text()
    assert "## Trials" in report and "## Validation" in report and report.count(" ★ |") == 2
    # resume: nothing is trained again; a lost trial is trained again alone
    mtimes = {p: p.stat().st_mtime for p in out.glob("trials/*/model.zip")}
    assert sweep(TINY, out, progress=False)["trained"] == 0
    assert {p: p.stat().st_mtime for p in out.glob("trials/*/model.zip")} == mtimes
    shutil.rmtree(out / "trials" / rows[0]["id"])
    assert sweep(TINY, out, progress=False, validate=False)["trained"] == 1
    assert table(out / "trials.csv") == rows  # the same seeds give the same training
    with pytest.raises(SweepError, match="holds another sweep"):
        sweep({**TINY, "grid": {"set.targets.count": [3]}}, out, progress=False)


def test_the_cli_runs_a_sweep_file(tmp_path, capsys):
    path = tmp_path / "s.yaml"
    path.write_text(json.dumps({**TINY, "grid": {"set.targets.count": [3]}}))
    assert (
        main(["sweep", str(path), "--out", str(tmp_path / "o"), "--quiet", "--no-validation"]) == 0
    )
    assert "trained 1 trials (0 already finished, 1 in all)" in capsys.readouterr().out
    assert main(["sweep", "no_such_sweep", "--out", str(tmp_path / "p")]) == 2
    # every file a sweep reads, damaged: one line naming it, exit 2
    args = ["sweep", str(path), "--out", str(tmp_path / "o"), "--quiet", "--no-validation"]
    record = next((tmp_path / "o" / "trials").glob("*/train.yaml"))
    for damaged, name in ((path, "s.yaml"), (tmp_path / "o" / "sweep.yaml", "sweep.yaml"),
                          (record, "train.yaml")):  # fmt: skip
        original = damaged.read_bytes()
        damaged.write_bytes(b"\xff" + original[1:])
        capsys.readouterr()
        assert main(args) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and name in err and "Traceback" not in err, err
        damaged.write_bytes(original)
    assert main(args) == 0


@pytest.mark.xdist_group("ray")
def test_ray_tune_trains_the_same_trials(tmp_path):
    pytest.importorskip("ray")
    spec = {**TINY, "grid": {"set.targets.count": [3, 4]}}
    sweep(spec, tmp_path / "local", progress=False, validate=False)
    result = sweep(spec, tmp_path / "ray", backend="ray", workers=2, progress=False, validate=False)
    assert result["trained"] == 2
    assert table(tmp_path / "ray" / "trials.csv") == table(tmp_path / "local" / "trials.csv")
    assert (tmp_path / "ray" / "tune" / "trials").is_dir()
