"""Training sweeps (``ssa-marl sweep``): a grid, and optionally random draws, of ``ssa-marl train``
runs; the best trial per group validated in a paired ``compare`` (as the dissertation's
hyper-parameter search and validation of the trained policies, Sec. 5.7-5.8).

A sweep file (``ssa_marl/scenario/sweeps/*.yaml`` are bundled; ``docs/scaling.md`` has the format)::

    name: tiny
    train:                    # every trial's TrainConfig fields (as ssa-marl train's flags)
      scenario: environment_encoding_study_corrected
      scheme: centralised
      timesteps: 20000
      overrides: {terminate_when_all_lost: true}
    grid:                     # every combination; keys: a TrainConfig field, hyper.<key>
      hyper.learning_rate: [1.0e-5, 1.0e-6]          # (--hyper) or set.<dotted path> (--set)
      set.targets.count: [5, 10]
    random:                   # optional: `samples` draws per grid point, seeded
      samples: 2
      seed: 0
      hyper.ent_coef: {loguniform: [1.0e-4, 1.0e-2]}  # also uniform: [lo, hi], choice: [...]
    select:
      group_by: [set.targets.count]   # the best trial of each group is validated
      metric: return                  # the last mean episode return (higher wins); or custody
    validation:
      episodes: 100
      seed: 1000
      baselines: [greedy, random]
      overrides: {terminate_when_all_lost: false}     # on top of the trial's scenario
      only: {}                        # validate only the groups with these values

Each trial is one :func:`~ssa_marl.training.train.train` run in ``DIR/trials/<id>/`` (the same
function and outputs as ``ssa-marl train``); ``id`` is the trial's index and a hash of its
settings. ``--backend local`` runs ``--workers`` trials at a time in processes; ``--backend ray``
schedules them with Ray Tune (one CPU each, a trial whose worker dies is run again), on a local
Ray instance or the cluster at ``--address``. Re-running skips finished trials and resumes
interrupted ones from their checkpoints; validations resume like ``compare``. Outputs:
``DIR/sweep.yaml`` (the sweep as read), ``DIR/trials.csv`` (one row per trial: settings,
status, steps, return, return change, training custody), ``DIR/validation/<group>/`` (compare
runs) and ``DIR/report.md`` (the trials, the return by swept value and the validations, as
the dissertation's result tables, cf. Tables 6.3-6.6).

>>> spec = read_sweep("tiny")  # 2 learning rates x 2 catalogue sizes
>>> len(trials(spec)), trials(spec)[0].params
(4, {'hyper.learning_rate': 0.0001, 'set.targets.count': 5})
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml

from ssa_marl._compat import moved_names
from ssa_marl.errors import SweepError, exception_line
from ssa_marl.training.config import TrainConfig
from ssa_marl.training.sweep_report import write_sweep_report
from ssa_marl.training.sweep_runner import _finished, _run_tune, _trial_rows, run_trial
from ssa_marl.training.sweep_spec import (
    SWEEP_FILE,
    TRIALS_FILE,
    Trial,
    check_sweep,
    read_sweep,
    trials,
)

if not TYPE_CHECKING:  # the names of 0.5 that live elsewhere now (deprecated; not typed)
    __getattr__ = moved_names(__name__)

# -- the sweep ----------------------------------------------------------------------------------


def sweep(
    path_or_spec: str | Path | Mapping[str, Any],
    out: str | Path,
    *,
    backend: str = "local",
    workers: int = 1,
    address: str | None = None,
    validate: bool = True,
    progress: bool = True,
    command: Sequence[str] = (),
) -> dict[str, Any]:
    """Run (or resume) a sweep into ``out``: train every trial not finished yet (in
    ``out/trials/<id>/``), write ``out/trials.csv``, pick the best finished trial of each
    ``select.group_by`` group by ``select.metric``, validate it against the baselines in a
    paired ``compare`` (``out/validation/<group>/``) and write ``out/report.md``.

    Args:
        path_or_spec: a sweep file, a bundled sweep's name, or a sweep mapping.
        out: the sweep directory (made if missing; it must hold no other sweep).
        backend: ``"local"`` (processes) or ``"ray"`` (Ray Tune).
        workers: trials (and validation episodes) at a time.
        address: the Ray cluster (``ray`` backend only); ``None``: a local Ray instance.
        validate: run the validations.
        progress: show progress bars.
        command: the command line to record in the report.

    Returns:
        ``{"trials": n, "trained": n, "skipped_finished": n, "best": {group: trial id},
        "report": path of report.md}``.

    Raises:
        SweepError: a bad sweep, another sweep in ``out``, a backend that cannot run, or
            trials that failed on Ray.
        TrainingError: a trial's settings are bad (before any training).

    Example:
        >>> import shutil, tempfile
        >>> spec = {"name": "demo",
        ...         "train": {"scenario": "action_masking_study_corrected",
        ...                   "scheme": "centralised", "timesteps": 32, "checkpoint_every": 32,
        ...                   "overrides": {"targets.count": 4, "horizon_steps": 5},
        ...                   "hyper": {"rollout_steps": 32, "batch_size": 32, "n_epochs": 1,
        ...                             "net_arch": [8]}},
        ...         "grid": {"seed": [0]}}
        >>> out = tempfile.mkdtemp()
        >>> result = sweep(spec, out, validate=False, progress=False)
        >>> result["trials"], result["trained"], result["report"].name
        (1, 1, 'report.md')
        >>> sweep(spec, out, validate=False, progress=False)["skipped_finished"]  # re-run
        1
        >>> shutil.rmtree(out)
    """
    from ssa_marl.errors import BackendError
    from ssa_marl.experiments.backends import check_backend, run_jobs
    from ssa_marl.experiments.comparison import progress_bar

    spec = (
        check_sweep(dict(path_or_spec))
        if isinstance(path_or_spec, Mapping)
        else read_sweep(path_or_spec)
    )
    try:
        check_backend(backend, address)
    except BackendError as exc:
        raise SweepError(str(exc)) from None
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    _write_spec(out, spec)
    every = trials(spec)
    for trial in every:  # bad settings fail before any training
        TrainConfig(**trial.fields)
    folder = out / "trials"
    todo = [t for t in every if not _finished(folder / t.id)]
    jobs = [(t.fields, str((folder / t.id).resolve())) for t in todo]
    if backend == "ray" and jobs:
        _run_tune(jobs, out, workers, address, progress)
    else:
        bar = progress_bar(len(every), len(every) - len(todo), progress, desc="sweep", unit="trial")
        try:
            for _ in run_jobs(run_trial, jobs, workers=workers):
                bar.update(1)
        finally:
            bar.close()
    rows = _trial_rows(every, folder)
    from ssa_marl.experiments.training_runs import write_rows_csv

    write_rows_csv(rows, out / TRIALS_FILE)
    best = best_trials(every, rows, spec["select"])
    validations = {}
    if validate:
        for group, trial in best.items():
            if all(trial.params.get(k) == v for k, v in spec["validation"]["only"].items()):
                validations[group] = _validate(
                    spec, trial, folder / trial.id, out, backend, workers, address, progress
                )
    report = write_sweep_report(out, spec, rows, best, validations, command)
    return {
        "trials": len(every),
        "trained": len(todo),
        "skipped_finished": len(every) - len(todo),
        "best": {g: t.id for g, t in best.items()},
        "report": report,
    }


def _write_spec(out: Path, spec: dict[str, Any]) -> None:
    path = out / SWEEP_FILE
    text = yaml.safe_dump(spec, sort_keys=False)
    if path.exists() and _read_spec(path) != yaml.safe_load(text):
        raise SweepError(
            f"{out} holds another sweep ({SWEEP_FILE} differs); resume only with the same sweep "
            "file, or choose another --out"
        )
    path.write_text(text)


def _read_spec(path: Path) -> Any:
    """A sweep directory's ``sweep.yaml``; a damaged one is one line naming it."""
    try:
        return yaml.safe_load(path.read_bytes().decode("utf-8"))
    except (UnicodeDecodeError, yaml.YAMLError) as exc:
        raise SweepError(f"{path}: cannot be read ({exception_line(exc)}); the sweep directory "
                         "is damaged: choose another --out") from None  # fmt: skip


def best_trials(
    every: list[Trial], rows: list[dict[str, Any]], select: Mapping[str, Any]
) -> dict[str, Trial]:
    """The finished trial with the highest ``select.metric`` in each ``select.group_by`` group
    (the first of equals, in trial order).

    Args:
        every: the sweep's trials.
        rows: the trials' rows (``id``, ``status``, the metric's value), as in ``trials.csv``.
        select: the sweep's ``select`` section (``group_by``, ``metric``).

    Returns:
        ``{group label: trial}`` (:meth:`Trial.group`); groups without a finished trial with a
        value are left out.

    Example:
        >>> every = [Trial("0000_a", {"seed": 0}, {}), Trial("0001_b", {"seed": 1}, {})]
        >>> rows = [{"id": "0000_a", "status": "finished", "return": 1.0},
        ...         {"id": "0001_b", "status": "finished", "return": 2.0}]
        >>> best = best_trials(every, rows, {"group_by": [], "metric": "return"})
        >>> {group: trial.id for group, trial in best.items()}
        {'': '0001_b'}
        >>> sorted(best_trials(every, rows, {"group_by": ["seed"], "metric": "return"}))
        ['seed=0', 'seed=1']
    """
    score = {r["id"]: r[select["metric"]] for r in rows if r["status"] == "finished"}
    best: dict[str, Trial] = {}
    for trial in every:
        value = score.get(trial.id)
        if value is None:
            continue
        group = trial.group(select["group_by"])
        if group not in best or value > score[best[group].id]:
            best[group] = trial
    return best


def _validate(spec, trial: Trial, model: Path, out: Path, backend, workers, address, progress):
    from ssa_marl.experiments import compare
    from ssa_marl.scenario import load_scenario

    validation = spec["validation"]
    overrides = {**trial.fields.get("overrides", {}), **validation["overrides"]}
    scenario = load_scenario(trial.fields["scenario"], overrides or None)
    label = re.sub(r"[^A-Za-z0-9_.=-]+", "_", trial.group(spec["select"]["group_by"])) or "all"
    target = out / "validation" / label
    compare(
        scenario,
        [f"sb3:{model.resolve()}", *validation["baselines"]],
        [trial.fields["scheme"]],
        validation["episodes"],
        validation["seed"],
        target,
        workers=workers,
        backend=backend,
        address=address,
        progress=progress,
    )
    return target
