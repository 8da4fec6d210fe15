"""Damaged files of a BenchMARL run directory (``benchmarl:`` policies and ``--resume``): every
file a policy spec reads, flipped or cut anywhere, is one line naming it and exit status 2."""

from __future__ import annotations

import dataclasses
import shutil

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ssa_marl.errors import TrainingError
from ssa_marl.experiments.training_runs import MANIFEST_FILE, checkpoints
from ssa_marl.torchrl.train import BenchmarlConfig, train
from tests.helpers.damage import assert_one_line, damaged_copy, offsets, run_spec

SCENARIO = ["action_masking_study_corrected", "--set", "targets.count=4", "--set",
            "horizon_steps=5"]  # fmt: skip
CONFIG = BenchmarlConfig("action_masking_study_corrected", "mappo", timesteps=20, num_envs=2,
                         overrides={"targets.count": 4, "horizon_steps": 5},
                         hyper={"on_policy_collected_frames_per_batch": 20,
                                "on_policy_minibatch_size": 10, "on_policy_n_minibatch_iters": 1,
                                "model.num_cells": [8], "critic_model.num_cells": [8]})  # fmt: skip


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("damaged") / "mappo"
    train(CONFIG, out)
    return out


def _read(run) -> dict[str, tuple[str, list[str]]]:
    """What each spec reads: ``{form: (spec suffix, files)}``."""
    checkpoint = checkpoints(run, ".pt")[-1][1].relative_to(run).as_posix()
    return {"weights": ("", ["train.yaml", "policy.safetensors"]),
            "checkpoint": (f"/{checkpoint}", ["train.yaml", checkpoint])}  # fmt: skip


def test_the_run_records_the_sha256_of_every_model_file(run):
    names = {line.split("  ")[1] for line in (run / MANIFEST_FILE).read_text().splitlines()}
    assert names == {"train.yaml", "policy.safetensors", *_read(run)["checkpoint"][1][1:]}


@pytest.mark.parametrize("form", ["weights", "checkpoint"])
def test_every_damaged_file_a_spec_reads_is_one_line_and_exit_2(run, form, tmp_path, capsys):
    suffix, files = _read(run)[form]
    code, out, err = run_spec(capsys, SCENARIO, f"benchmarl:{run}{suffix}")
    assert code == 0, err  # undamaged
    for file in files:
        for kind in ("flip", "cut"):
            for offset in offsets((run / file).stat().st_size):
                folder = damaged_copy(run, tmp_path, file, kind, offset)
                code, out, err = run_spec(capsys, SCENARIO, f"benchmarl:{folder}{suffix}")
                assert_one_line(code, out, err, file.split("/")[-1])
                folder = damaged_copy(run, tmp_path, file, kind, offset, manifest=False)
                code, out, err = run_spec(capsys, SCENARIO, f"benchmarl:{folder}{suffix}")
                if code != 0:  # without SHA256SUMS (0.5), a flipped weight may load
                    assert_one_line(code, out, err, str(folder))


@settings(max_examples=20, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])  # fmt: skip
@given(form=st.sampled_from(["weights", "checkpoint"]), pick=st.integers(0, 1),
       kind=st.sampled_from(["flip", "cut"]), where=st.floats(0.0, 1.0),
       mask=st.integers(1, 255))  # fmt: skip
def test_any_flipped_or_cut_byte_is_one_line_and_exit_2(
    run, form, pick, kind, where, mask, tmp_path_factory, capsys
):
    suffix, files = _read(run)[form]
    size = (run / files[pick]).stat().st_size
    folder = damaged_copy(
        run, tmp_path_factory.mktemp("p"), files[pick], kind, int(where * size), mask
    )
    assert_one_line(
        *run_spec(capsys, SCENARIO, f"benchmarl:{folder}{suffix}"), files[pick].split("/")[-1]
    )


def test_resume_from_a_damaged_checkpoint_is_one_error_naming_it(run, tmp_path):
    folder = tmp_path / "resume"
    shutil.copytree(run, folder)
    path = checkpoints(folder, ".pt")[-1][1]
    path.write_bytes(path.read_bytes()[:100])
    longer = dataclasses.replace(CONFIG, timesteps=40)
    with pytest.raises(TrainingError, match=rf"{path.name}: damaged or changed"):
        train(longer, folder, resume=True)
