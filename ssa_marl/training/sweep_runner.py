"""Running the trials of a sweep: one trial trained with one torch thread (as ``ssa-marl
train``, resuming an interrupted one), the trials scheduled on Ray Tune, and what a trial's
directory tells of it: its record (finished or not) and its training statistics, the rows of
``trials.csv``. The sweep that runs them (in local processes or on Ray) is
:func:`ssa_marl.training.sweep.sweep`.
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

from ssa_marl.errors import SweepError
from ssa_marl.training.config import TrainConfig
from ssa_marl.training.sweep_spec import METRICS, Trial, _text


def run_trial(fields: dict[str, Any], out: str) -> dict[str, Any]:
    """Train one trial into ``out`` with one torch thread (resuming it if it was interrupted;
    a finished trial is left alone).

    Args:
        fields: the :class:`~ssa_marl.training.config.TrainConfig` keyword arguments.
        out: the trial's run directory.

    Returns:
        ``{"env_steps", "wall_time_s"}`` of the run (the seconds of this call).

    Raises:
        TrainingError: bad settings, or ``out`` holds another run.

    Example:
        >>> import shutil, tempfile
        >>> fields = {"scenario": "action_masking_study_corrected", "scheme": "centralised",
        ...           "timesteps": 32, "checkpoint_every": 32,
        ...           "overrides": {"targets.count": 4, "horizon_steps": 5},
        ...           "hyper": {"rollout_steps": 32, "batch_size": 32, "n_epochs": 1,
        ...                     "net_arch": [8]}}
        >>> out = tempfile.mkdtemp()
        >>> run_trial(fields, out)["env_steps"]
        32
        >>> shutil.rmtree(out)
    """
    import torch

    from ssa_marl.training.train import train

    torch.set_num_threads(1)
    config = TrainConfig(**fields)
    record = _read_record(Path(out))
    resume = record is not None and record.get("status") != "finished"
    result = train(config, out, resume=resume, progress=False)
    return {"env_steps": result.env_steps, "wall_time_s": result.wall_time_s}


def _read_record(out: Path) -> dict[str, Any] | None:
    from ssa_marl.experiments.training_runs import TRAIN_RECORD_FILE, read_train_record

    path = out / TRAIN_RECORD_FILE  # a damaged one is one line naming it (read_train_record)
    return read_train_record(path, f"sweep trial {out}") if path.exists() else None


def _finished(out: Path) -> bool:
    record = _read_record(out)
    return record is not None and record.get("status") == "finished"


def _run_tune(
    todo: list[tuple[dict, str]], out: Path, workers: int, address: str | None, progress: bool
) -> None:
    from ray import tune

    from ssa_marl.experiments.backends import RAY_RETRIES, ray_session

    def trainable(config: dict[str, Any]) -> None:
        trial = config["trial"]
        tune.report(run_trial(trial["fields"], trial["out"]))

    with ray_session(address, workers):
        tuner = tune.Tuner(
            tune.with_resources(trainable, {"cpu": 1}),
            param_space={"trial": tune.grid_search([{"fields": f, "out": o} for f, o in todo])},
            tune_config=tune.TuneConfig(max_concurrent_trials=workers),
            run_config=tune.RunConfig(
                storage_path=str((out / "tune").resolve()),
                name="trials",
                verbose=1 if progress else 0,  # Tune's own status table: its progress report
                failure_config=tune.FailureConfig(max_failures=RAY_RETRIES),
            ),
        )
        results = tuner.fit()
        errors = results.errors
        if errors:
            raise SweepError(f"{len(errors)} trial(s) failed on Ray; first: {errors[0]}")


def training_stats(out: Path) -> dict[str, float | None]:
    """A trial's training statistics from its ``progress.csv`` (the rows with a return).

    Args:
        out: the trial's run directory.

    Returns:
        ``{"return", "return_change", "custody"}``: the last mean episode return, its change
        since the first row and the last final custody fraction; ``None`` for what is missing.

    Example:
        >>> import tempfile
        >>> from ssa_marl.training.train import write_rows_csv
        >>> out = Path(tempfile.mkdtemp())
        >>> training_stats(out)
        {'return': None, 'return_change': None, 'custody': None}
        >>> _ = write_rows_csv([{"rollout/ep_rew_mean": 1.0},
        ...                     {"rollout/ep_rew_mean": 3.5,
        ...                      "rollout/ep_final_custody_fraction": 0.8}], out / "progress.csv")
        >>> training_stats(out)
        {'return': 3.5, 'return_change': 2.5, 'custody': 0.8}
    """
    from ssa_marl.experiments.training_runs import PROGRESS_FILE

    path = out / PROGRESS_FILE
    rows = []
    if path.exists():
        with open(path, newline="") as handle:
            rows = [r for r in csv.DictReader(handle) if r.get(METRICS["return"])]
    if not rows:
        return {"return": None, "return_change": None, "custody": None}
    last, first = rows[-1], rows[0]
    custody = last.get(METRICS["custody"])
    return {
        "return": float(last[METRICS["return"]]),
        "return_change": float(last[METRICS["return"]]) - float(first[METRICS["return"]]),
        "custody": float(custody) if custody not in (None, "") else None,
    }


def _trial_rows(every: list[Trial], folder: Path) -> list[dict[str, Any]]:
    rows = []
    for trial in every:
        record = _read_record(folder / trial.id) or {}
        rows.append(
            {
                "id": trial.id,
                **{k: _text(v) for k, v in trial.params.items()},
                "status": record.get("status", "not started"),
                "env_steps": record.get("env_steps", 0),
                **training_stats(folder / trial.id),
            }
        )
    return rows
