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

import csv
import dataclasses
import itertools
import json
import math
import re
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ssa_marl.errors import SweepError
from ssa_marl.scenario.files import bundled_sweeps_folder
from ssa_marl.training.config import RENAMED_KEYS, TrainConfig, upgrade_keys

SECTIONS = ("name", "train", "grid", "random", "select", "validation")
"""The sections of a sweep file."""
METRICS = {"return": "rollout/ep_rew_mean", "custody": "rollout/ep_final_custody_fraction"}
"""``select.metric`` names and the ``progress.csv`` columns they read (the last row's)."""
TRAIN_FIELDS = tuple(f.name for f in dataclasses.fields(TrainConfig))
"""The keys of a sweep's ``train`` section: the fields of
:class:`~ssa_marl.training.config.TrainConfig`."""
DISTRIBUTIONS = ("uniform", "loguniform", "choice")
"""The distributions of the ``random`` section."""
SWEEP_FILE, TRIALS_FILE, REPORT_FILE = "sweep.yaml", "trials.csv", "report.md"
VALIDATION_DEFAULTS = {"episodes": 100, "seed": 1000, "baselines": ["greedy", "random"],
                       "overrides": {}, "only": {}}  # fmt: skip
"""The ``validation`` section's keys and defaults."""


@dataclass(frozen=True)
class Trial:
    """One training run of a sweep.

    Attributes:
        id: ``<index>_<hash>``: the trial's index and a CRC-32 of its settings (its folder
            ``DIR/trials/<id>/``).
        params: the swept keys and their values (grid, then random).
        fields: the :class:`~ssa_marl.training.config.TrainConfig` keyword arguments.
    """

    id: str
    params: dict[str, Any]  # the swept keys and their values (grid, then random)
    fields: dict[str, Any]  # TrainConfig keyword arguments

    def group(self, keys: Sequence[str]) -> str:
        """A label of the trial's values of ``keys``: ``key=value`` joined by commas (``""``
        when not grouped); trials with the same label are one group of ``select``.

        Example:
            >>> Trial("0000_0", {"seed": 1, "hyper.net_arch": [8, 8]}, {}).group(["seed"])
            'seed=1'
        """
        return ",".join(f"{k}={_text(self.params.get(k))}" for k in keys)


def _text(value: Any) -> str:
    return json.dumps(value, separators=(",", ":")) if isinstance(value, list) else str(value)


# -- reading a sweep ----------------------------------------------------------------------------


def bundled_sweeps() -> dict[str, Path]:
    """The sweep files bundled with the package.

    Returns:
        ``{name: path}`` of every ``ssa_marl/scenario/sweeps/*.yaml``, by name.

    Example:
        >>> sorted(bundled_sweeps())
        ['dissertation_ch6', 'tiny']
    """
    folder = bundled_sweeps_folder()
    return {p.stem: p for p in sorted(folder.glob("*.yaml"))}


def read_sweep(path_or_name: str | Path) -> dict[str, Any]:
    """Read and check a sweep file.

    Args:
        path_or_name: a bundled sweep's name (:func:`bundled_sweeps`) or a YAML path.

    Returns:
        The sweep as :func:`check_sweep` returns it (defaults filled).

    Raises:
        SweepError: no such file, invalid YAML, or a bad sweep.

    Example:
        >>> spec = read_sweep("tiny")
        >>> spec["name"], spec["select"]["group_by"], spec["validation"]["episodes"]
        ('tiny', ['set.targets.count'], 10)
    """
    bundled = bundled_sweeps()
    path = bundled.get(str(path_or_name), Path(path_or_name))
    if not path.is_file():
        raise SweepError(
            f"sweep {str(path_or_name)!r}: no such file; bundled: {', '.join(bundled)}"
        )
    try:
        spec = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise SweepError(f"sweep {str(path)!r}: invalid YAML: {exc}") from None
    return check_sweep(spec, str(path))


def check_sweep(spec: Any, source: str = "sweep") -> dict[str, Any]:
    """Check a sweep mapping and fill its defaults (the name from ``source``, empty ``grid``,
    ``random`` and ``select``, :data:`VALIDATION_DEFAULTS`).

    Args:
        spec: the sweep as read (a mapping with a ``train`` section).
        source: the sweep's file (its stem is the default name), or how messages name it.

    Returns:
        The checked sweep: every section present, ``select`` with ``group_by`` (default
        ``[]``) and ``metric`` (default ``"return"``).

    Raises:
        SweepError: an unknown section or key, or a value that is not allowed; names the key
            and what is allowed.

    Example:
        >>> spec = check_sweep({"train": {"scenario": "action_masking_study_corrected",
        ...                               "scheme": "centralised"}, "grid": {"seed": [0, 1]}})
        >>> spec["name"], spec["select"], spec["validation"]["baselines"]
        ('sweep', {'group_by': [], 'metric': 'return'}, ['greedy', 'random'])
        >>> check_sweep({"train": {}, "grid": {"seeds": [0, 1]}})
        Traceback (most recent call last):
        ...
        ssa_marl.errors.SweepError: sweep: grid.seeds: allowed keys: a TrainConfig field, ...
    """
    if not isinstance(spec, dict) or not isinstance(spec.get("train"), dict):
        raise SweepError(f"{source}: expected a mapping with a train section")
    unknown = set(spec) - set(SECTIONS)
    if unknown:
        raise SweepError(
            f"{source}: unknown keys {sorted(unknown)}; allowed: {', '.join(SECTIONS)}"
        )
    spec = {"name": Path(source).stem, "grid": {}, "random": {}, "select": {}, **spec}
    for key in spec["train"]:
        if key not in TRAIN_FIELDS:
            raise SweepError(f"{source}: train.{key}: unknown; allowed: {', '.join(TRAIN_FIELDS)}")
    for key, values in spec["grid"].items():
        _check_key(key, source, "grid")
        if not isinstance(values, list) or not values:
            raise SweepError(f"{source}: grid.{key}: allowed: a non-empty list of values")
    samples, _, random = _random_section(spec)
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 0:
        raise SweepError(f"{source}: random.samples: allowed: an integer >= 0")
    for key, dist in random.items():
        _check_key(key, source, "random")
        _check_distribution(key, dist, source)
    select = {"group_by": [], "metric": "return", **spec["select"]}
    if select["metric"] not in METRICS:
        raise SweepError(f"{source}: select.metric: allowed: {' | '.join(METRICS)}")
    swept = set(spec["grid"]) | set(random)
    for key in select["group_by"]:
        if key not in swept:
            raise SweepError(f"{source}: select.group_by: {key!r} is not a grid or random key")
    validation = {**VALIDATION_DEFAULTS, **(spec.get("validation") or {})}
    if set(validation) != set(VALIDATION_DEFAULTS):
        extra = sorted(set(validation) - set(VALIDATION_DEFAULTS))
        raise SweepError(
            f"{source}: validation: unknown keys {extra}; allowed: {', '.join(VALIDATION_DEFAULTS)}"
        )
    return {**spec, "select": select, "validation": validation}


def _random_section(spec: Mapping[str, Any]) -> tuple[Any, Any, dict[str, Any]]:
    """``(samples, seed, {key: distribution})`` of the sweep's ``random`` section."""
    random = dict(spec["random"])
    samples = random.pop("samples", 1 if random else 0)
    return samples, random.pop("seed", 0), random


def _check_key(key: str, source: str, section: str) -> None:
    kind, _, rest = key.partition(".")
    if kind in ("hyper", "set") and rest:
        return
    if RENAMED_KEYS.get(key, key) in TRAIN_FIELDS and key not in ("hyper", "overrides"):
        return
    raise SweepError(
        f"{source}: {section}.{key}: allowed keys: a TrainConfig field, hyper.<key> or "
        "set.<dotted scenario path>"
    )


def _check_distribution(key: str, dist: Any, source: str) -> None:
    ok = isinstance(dist, dict) and len(dist) == 1 and next(iter(dist)) in DISTRIBUTIONS
    if ok:
        kind, args = next(iter(dist.items()))
        ok = isinstance(args, list) and (len(args) == 2 or (kind == "choice" and bool(args)))
        if ok and kind == "loguniform":
            ok = all(isinstance(a, (int, float)) and a > 0 for a in args)
    if not ok:
        raise SweepError(
            f"{source}: random.{key}: allowed: {{uniform: [lo, hi]}}, {{loguniform: [lo, hi]}} "
            "(lo, hi > 0) or {choice: [values]}"
        )


def _draw(dist: dict[str, list], rng: np.random.Generator) -> Any:
    kind, args = next(iter(dist.items()))
    if kind == "choice":
        return args[int(rng.integers(len(args)))]
    lo, hi = (math.log(args[0]), math.log(args[1])) if kind == "loguniform" else args
    value = float(rng.uniform(lo, hi))
    return math.exp(value) if kind == "loguniform" else value


def trials(spec: Mapping[str, Any]) -> list[Trial]:
    """Every trial of a checked sweep, in a fixed order: the grid's points in file order (the
    last key varying fastest), each with ``random.samples`` draws of the ``random`` keys from
    one generator seeded with ``random.seed``.

    Args:
        spec: a sweep checked by :func:`check_sweep`.

    Returns:
        The :class:`Trial` s; the same for the same sweep.

    Example:
        >>> spec = check_sweep({"train": {"scenario": "action_masking_study_corrected",
        ...                               "scheme": "centralised"},
        ...                     "grid": {"seed": [0, 1], "set.targets.count": [4, 8]}})
        >>> [trial.params for trial in trials(spec)][:2]
        [{'seed': 0, 'set.targets.count': 4}, {'seed': 0, 'set.targets.count': 8}]
        >>> trials(spec)[1].fields["overrides"]
        {'targets.count': 8}
    """
    grid = spec["grid"]
    samples, seed, random = _random_section(spec)
    rng = np.random.default_rng(seed)
    out: list[Trial] = []
    for point in itertools.product(*grid.values()) if grid else [()]:
        for _ in range(max(samples, 1) if random else 1):
            params = dict(zip(grid, point, strict=True))
            params.update({key: _draw(dist, rng) for key, dist in random.items()})
            fields = _fields(spec["train"], params)
            digest = zlib.crc32(json.dumps(_spelt_as_in_0_4(fields), sort_keys=True,
                                           default=str).encode())  # fmt: skip
            out.append(Trial(f"{len(out):04d}_{digest:08x}", params, fields))
    return out


def _spelt_as_in_0_4(fields: Mapping[str, Any]) -> dict[str, Any]:
    """``fields`` with the keys of 0.4 (:data:`RENAMED_KEYS`): trial ids stay those of 0.4,
    so a sweep directory of 0.4 resumes."""
    old = {new: old for old, new in RENAMED_KEYS.items()}
    return {old.get(key, key): value for key, value in fields.items()}


def _fields(base: Mapping[str, Any], params: Mapping[str, Any]) -> dict[str, Any]:
    fields = {**upgrade_keys(base), "hyper": dict(base.get("hyper") or {}),
              "overrides": dict(base.get("overrides") or {})}  # fmt: skip
    for key, value in upgrade_keys(params).items():
        kind, _, rest = key.partition(".")
        if kind == "hyper":
            fields["hyper"][rest] = value
        elif kind == "set":
            fields["overrides"][rest] = value
        else:
            fields[key] = value
    scenario = Path(str(fields.get("scenario", "")))
    if scenario.suffix in (".yaml", ".yml") and scenario.exists():  # workers may run elsewhere
        fields["scenario"] = str(scenario.resolve())
    return fields


# -- running trials -----------------------------------------------------------------------------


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
    from ssa_marl.training.policy import CONFIG_FILE

    path = out / CONFIG_FILE
    return yaml.safe_load(path.read_text()) if path.exists() else None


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
    from ssa_marl.training.train import PROGRESS_FILE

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
    from ssa_marl.experiments.backends import BackendError, check_backend, run_jobs
    from ssa_marl.experiments.compare import progress_bar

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
    from ssa_marl.training.train import write_rows_csv

    write_rows_csv(rows, out / TRIALS_FILE)
    best = best_trials(every, rows, spec["select"])
    validations = {}
    if validate:
        for group, trial in best.items():
            if all(trial.params.get(k) == v for k, v in spec["validation"]["only"].items()):
                validations[group] = _validate(spec, trial, folder / trial.id, out, backend,
                                               workers, address, progress)  # fmt: skip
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
    if path.exists() and yaml.safe_load(path.read_text()) != yaml.safe_load(text):
        raise SweepError(
            f"{out} holds another sweep ({SWEEP_FILE} differs); resume only with the same sweep "
            "file, or choose another --out"
        )
    path.write_text(text)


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


def write_sweep_report(
    out: Path,
    spec: Mapping[str, Any],
    rows: list[dict[str, Any]],
    best: Mapping[str, Trial],
    validations: Mapping[str, Path],
    command: Sequence[str],
) -> Path:
    """Write ``out/report.md``: the trials (cf. the dissertation's trial table, Table 6.4), the
    mean return by swept value (cf. Table 6.3) and each group's validation against the
    baselines: median and quartiles of the return, final custody, final mean trace and time to
    custody 0.7 (cf. Tables 6.5-6.6).

    Args:
        out: the sweep directory.
        spec: the checked sweep.
        rows: the trials' rows, as in ``trials.csv``.
        best: the best trial of each group (:func:`best_trials`).
        validations: each validated group's ``compare`` run directory.
        command: the command line to record (``()``: none).

    Returns:
        The report's path.

    Example:
        >>> import tempfile
        >>> spec = check_sweep({"name": "demo", "train": {"scenario": "x", "scheme": "centralised"},
        ...                     "grid": {"seed": [0]}})
        >>> rows = [{"id": "0000_a", "seed": "0", "status": "finished", "env_steps": 32,
        ...          "return": 1.0, "return_change": 0.0, "custody": None}]
        >>> path = write_sweep_report(Path(tempfile.mkdtemp()), spec, rows, {}, {}, ())
        >>> path.read_text().splitlines()[0]
        '# Sweep `demo`'
    """
    from ssa_marl.experiments.report import load_episodes
    from ssa_marl.experiments.report.statistics import format_number

    keys = list(dict.fromkeys(k for r in rows for k in r if k not in _STAT_COLUMNS))[1:]
    best_ids = {t.id for t in best.values()}
    finished = [r for r in rows if r["status"] == "finished"]
    lines = [f"# Sweep `{spec['name']}`", ""]
    if command:
        lines += [f"Command: `{' '.join(command)}`", ""]
    lines += [
        f"{len(finished)} of {len(rows)} trials finished; base settings: "
        f"`{json.dumps(spec['train'], default=str)}`. R̄: the last mean episode return in "
        "training; ΔR̄: its change since the first update; ★: the best of its group by "
        f"{spec['select']['metric']} (grouped by {', '.join(spec['select']['group_by']) or '—'}).",
        "",
        "## Trials",
        "",
        "| trial | " + " | ".join(keys) + " | status | env steps | R̄ | ΔR̄ | C̄ (training) |",
        "|---|" + "---|" * len(keys) + "---|---:|---:|---:|---:|",
    ]
    for r in rows:
        mark = " ★" if r["id"] in best_ids else ""
        lines.append(
            f"| {r['id']}{mark} | " + " | ".join(str(r.get(k, "")) for k in keys)
            + f" | {r['status']} | {r['env_steps']} | {format_number(r['return'])} | "
            f"{format_number(r['return_change'])} | {format_number(r['custody'])} |"
        )  # fmt: skip
    lines += ["", "## Return by swept value", "", "| key | value | trials | mean R̄ | std R̄ |",
              "|---|---|---:|---:|---:|"]  # fmt: skip
    for key in keys:
        for value in dict.fromkeys(r.get(key) for r in finished):
            returns = [r["return"] for r in finished if r.get(key) == value and r["return"]]
            if returns:
                lines.append(f"| {key} | {value} | {len(returns)} | "
                             f"{format_number(float(np.mean(returns)))} | "
                             f"{format_number(float(np.std(returns)))} |")  # fmt: skip
    lines += ["", "## Validation", ""]
    if not validations:
        lines.append("No validation was run.")
    metrics = ("return", "custody_fraction_final", "mean_trace_pos_final_km2", "t_custody_0_7")
    for group, folder in validations.items():
        episodes = load_episodes(folder)
        lines += [f"### {group or 'all trials'}: trial {best[group].id}", "",
                  f"Paired Monte Carlo in [`{folder.relative_to(out)}`]"
                  f"({folder.relative_to(out)}/report.md): median [q25, q75].", "",
                  "| policy | episodes | " + " | ".join(metrics) + " |",
                  "|---|---:|" + "---:|" * len(metrics)]  # fmt: skip
        for policy in dict.fromkeys(e["policy"] for e in episodes):
            mine = [e for e in episodes if e["policy"] == policy]
            cells = [_quartiles([e.get(m) for e in mine], format_number) for m in metrics]
            name = "trained" if policy.startswith("sb3:") else policy
            lines.append(f"| {name} | {len(mine)} | " + " | ".join(cells) + " |")
        lines.append("")
    path = out / REPORT_FILE
    path.write_text("\n".join(lines) + "\n")
    return path


_STAT_COLUMNS = ("status", "env_steps", "return", "return_change", "custody")


def _quartiles(values: list[Any], fmt) -> str:
    data = [float(v) for v in values if v is not None]
    if not data:
        return "—"
    q25, q50, q75 = np.percentile(data, [25, 50, 75])
    return f"{fmt(float(q50))} [{fmt(float(q25))}, {fmt(float(q75))}]"
