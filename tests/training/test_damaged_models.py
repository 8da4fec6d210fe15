"""Damaged files of an ``ssa-marl train`` directory (``sb3:`` policies and ``--resume``): every
file a policy spec reads, flipped or cut anywhere, is one line naming it and exit status 2,
never a traceback; checked against ``SHA256SUMS``, and without it (a run of 0.5) never a
traceback."""

from __future__ import annotations

import dataclasses
import hashlib
import shutil
import subprocess
import sys

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ssa_marl.cli import main
from ssa_marl.errors import TrainingError
from ssa_marl.experiments.training_runs import MANIFEST_FILE
from ssa_marl.training.config import TrainConfig
from ssa_marl.training.train import train
from tests.helpers.damage import assert_one_line, damaged_copy, offsets, run_spec

SCENARIO = ["action_masking_study_corrected", "--set", "targets.count=5", "--set",
            "horizon_steps=4"]  # fmt: skip
CONFIG = TrainConfig("action_masking_study_corrected", "decentralised", timesteps=64,
                     overrides={"targets.count": 5, "horizon_steps": 4}, checkpoint_every=64,
                     hyper={"rollout_steps": 64, "batch_size": 64, "n_epochs": 1,
                            "net_arch": [8]})  # fmt: skip
READ = {  # what each spec reads: (spec suffix, --trust-models, files)
    "weights": ("", False, ["train.yaml", "policy.safetensors"]),
    "checkpoint": ("/checkpoints/step_000000064.safetensors", False,
                   ["train.yaml", "checkpoints/step_000000064.safetensors"]),
    "pickle": ("/model.zip", True, ["train.yaml", "model.zip"]),
}  # fmt: skip


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("damaged") / "run"
    train(CONFIG, out, progress=False)
    return out


def _spec(folder, form: str) -> tuple[str, tuple[str, ...]]:
    suffix, trust, _ = READ[form]
    if form == "pickle":  # a pickled model with no weights beside it: only with --trust-models
        (folder / "policy.safetensors").unlink()
    return f"sb3:{folder}{suffix}", ("--trust-models",) if trust else ()


def test_the_run_records_the_sha256_of_every_model_file(run):
    lines = (run / MANIFEST_FILE).read_text().splitlines()
    recorded = dict(reversed(line.split("  ")) for line in lines)
    assert set(recorded) == {"train.yaml", "policy.safetensors", "model.zip",
                             "checkpoints/step_000000064.zip",
                             "checkpoints/step_000000064.safetensors"}  # fmt: skip
    for name, digest in recorded.items():
        assert hashlib.sha256((run / name).read_bytes()).hexdigest() == digest, name
    check = subprocess.run(
        ["sha256sum", "--check", "--quiet", MANIFEST_FILE], cwd=run, capture_output=True, text=True
    )
    assert check.returncode == 0, check.stdout + check.stderr


@pytest.mark.parametrize("form", list(READ))
def test_the_undamaged_run_loads_in_every_form(run, form, tmp_path, capsys):
    folder = tmp_path / "copy"
    shutil.copytree(run, folder)
    spec, flags = _spec(folder, form)
    code, out, err = run_spec(capsys, SCENARIO, spec, *flags)
    assert code == 0, err
    assert "steps                            4" in out


@pytest.mark.parametrize("form", list(READ))
@pytest.mark.parametrize("kind", ["flip", "cut"])
def test_every_damaged_file_a_spec_reads_is_one_line_and_exit_2(run, form, kind, tmp_path, capsys):
    for file in READ[form][2]:
        for offset in offsets((run / file).stat().st_size):
            folder = damaged_copy(run, tmp_path, file, kind, offset)
            spec, flags = _spec(folder, form)
            code, out, err = run_spec(capsys, SCENARIO, spec, *flags)
            assert_one_line(code, out, err, file.split("/")[-1])
            assert "damaged" in err


@pytest.mark.parametrize("form", list(READ))
@pytest.mark.parametrize("kind", ["flip", "cut"])
def test_a_damaged_run_of_0_5_without_checksums_is_never_a_traceback(
    run, form, kind, tmp_path, capsys
):
    """Without ``SHA256SUMS`` a flipped weight may load (nothing can tell); everything else is
    one line naming the spec (at a file's start and middle: the property test goes anywhere)."""
    for file in READ[form][2]:
        for offset in offsets((run / file).stat().st_size)[1:3]:
            folder = damaged_copy(run, tmp_path, file, kind, offset, manifest=False)
            spec, flags = _spec(folder, form)
            code, out, err = run_spec(capsys, SCENARIO, spec, *flags)
            if code != 0:
                assert_one_line(code, out, err, str(folder))


@settings(max_examples=30, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])  # fmt: skip
@given(form=st.sampled_from(list(READ)), pick=st.integers(0, 1), kind=st.sampled_from(["flip",
       "cut"]), where=st.floats(0.0, 1.0), mask=st.integers(1, 255))  # fmt: skip
def test_any_flipped_or_cut_byte_is_one_line_and_exit_2(
    run, form, pick, kind, where, mask, tmp_path_factory, capsys
):
    """The property: whichever file a spec reads, wherever a byte is flipped (by any mask) or
    the file cut, ``ssa-marl run`` says so in one line naming it and exits with 2."""
    file = READ[form][2][pick]
    size = (run / file).stat().st_size
    folder = damaged_copy(run, tmp_path_factory.mktemp("p"), file, kind, int(where * size), mask)
    spec, flags = _spec(folder, form)
    assert_one_line(*run_spec(capsys, SCENARIO, spec, *flags), file.split("/")[-1])


def test_a_damaged_checksums_file_is_one_line_naming_it(run, tmp_path, capsys):
    size = (run / MANIFEST_FILE).stat().st_size
    for kind in ("flip", "cut"):
        for offset in offsets(size):
            folder = damaged_copy(run, tmp_path, MANIFEST_FILE, kind, offset)
            spec, flags = _spec(folder, "weights")
            assert_one_line(*run_spec(capsys, SCENARIO, spec, *flags), MANIFEST_FILE)


def test_compare_names_a_damaged_model_in_one_line(run, tmp_path, capsys):
    folder = damaged_copy(run, tmp_path, "policy.safetensors", "cut", 100)
    code = main(["compare", *SCENARIO, "--policies", f"greedy,sb3:{folder}", "--episodes", "1",
                 "--workers", "1", "--quiet", "--out", str(tmp_path / "cmp")])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "policy.safetensors" in err, err


def test_resume_from_a_damaged_checkpoint_is_one_error_naming_it(run, tmp_path):
    folder = tmp_path / "resume"
    shutil.copytree(run, folder)
    path = folder / "checkpoints" / "step_000000064.zip"
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF
    path.write_bytes(bytes(data))
    longer = dataclasses.replace(CONFIG, timesteps=128)
    with pytest.raises(TrainingError, match=r"step_000000064\.zip: damaged or changed"):
        train(longer, folder, resume=True, progress=False)
    (folder / "train.yaml").write_text("status: [finished\n")
    (folder / MANIFEST_FILE).unlink()
    with pytest.raises(TrainingError, match=r"train\.yaml: cannot be read \(ParserError"):
        train(longer, folder, resume=True, progress=False)


def test_the_command_line_of_a_damaged_model_in_a_fresh_process(run, tmp_path):
    """What a user runs: the console's exit status and its one line."""
    folder = damaged_copy(run, tmp_path, "train.yaml", "cut", 40)
    argv = [sys.executable, "-m", "ssa_marl.cli", "run", *SCENARIO, "--policy", f"sb3:{folder}"]
    done = subprocess.run(argv, capture_output=True, text=True, timeout=300)
    assert done.returncode == 2 and done.stdout == "", done.stderr
    assert done.stderr.count("\n") == 1 and "train.yaml: damaged" in done.stderr
