"""A training run directory (``ssa-marl train --out DIR``, both frameworks): its files and the
code that reads or writes them, shared by the clients (:mod:`ssa_marl.training` for
Stable-Baselines3, :mod:`ssa_marl.torchrl` for BenchMARL).

* ``train.yaml``: the configuration, the command, package versions, ``status`` (``running`` |
  ``interrupted`` | ``finished``) and ``env_steps`` done;
* ``checkpoints/step_<env steps>.<suffix>``;
* ``progress.csv`` (one row per policy update; ``time/env_steps`` is the x axis) and
  ``tensorboard/``;
* ``learning_curve.png`` (network return, final mean trace and custody against environment
  steps);
* ``SHA256SUMS``: the SHA-256 of every model file (``train.yaml``, the weights, the models and
  the checkpoints), rewritten with ``train.yaml``. The policy specs check each file they read
  against it (:func:`read_model_file`), so a damaged file is one message naming it, never a
  traceback or a model silently different from the one trained; ``sha256sum -c SHA256SUMS``
  checks the same by hand. A run without it (before 0.6) loads unchecked.
"""

from __future__ import annotations

import copy
import csv
import hashlib
import os
import platform
import re
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml

from ssa_marl._compat import moved_names
from ssa_marl.errors import PolicyError, SSAMarlError, TrainingError, exception_line
from ssa_marl.experiments.rundir import same_scenario

if not TYPE_CHECKING:  # the names of 0.5 that live elsewhere now (deprecated; not typed)
    __getattr__ = moved_names(__name__)

TRAIN_RECORD_FILE = "train.yaml"
"""The run's record, in the run directory."""
CHECKPOINT_DIR = "checkpoints"
"""The checkpoints' folder, in the run directory."""
PROGRESS_FILE = "progress.csv"
"""One row per policy update (``time/env_steps`` the x axis), in the run directory."""
CURVE_FILE = "learning_curve.png"
"""The learning curve of the run (with matplotlib)."""
TENSORBOARD_DIR = "tensorboard"
"""The TensorBoard logs of the run."""
MANIFEST_FILE = "SHA256SUMS"
"""The SHA-256 of each model file of the run, in ``sha256sum``'s format, in the run directory."""
MODEL_SUFFIXES = (".safetensors", ".zip", ".pt")
"""The suffixes of the model files (weights, models, checkpoints) that ``SHA256SUMS`` covers,
beside ``train.yaml``."""


class TrainingInterrupted(KeyboardInterrupt):
    """Ctrl-C during training; the model was saved as a checkpoint first and the run marked
    ``interrupted`` (``resume=True`` continues it).

    Args:
        checkpoint: the checkpoint saved at the interruption.
        env_steps: environment steps done when it was saved.

    Attributes:
        checkpoint: as given.
        env_steps: as given.
    """

    def __init__(self, checkpoint: Path, env_steps: int):
        super().__init__(f"interrupted at {env_steps} environment steps; saved {checkpoint}")
        self.checkpoint = checkpoint
        self.env_steps = env_steps


@dataclass(frozen=True)
class TrainResult:
    """What one call of :func:`train` did.

    Attributes:
        out: the run directory.
        model: the final model (``out/model.zip`` for SB3, ``out/policy.safetensors`` for
            BenchMARL).
        env_steps: environment steps done in total (over every call of the run).
        wall_time_s: seconds this call trained.
        resumed_from: the checkpoint this call continued, or ``None``.
        already_finished: nothing was done: the same run had finished.
    """

    out: Path
    model: Path
    env_steps: int  # done in total
    wall_time_s: float  # of this call
    resumed_from: Path | None  # the checkpoint this call continued
    already_finished: bool = False  # nothing to do: the same run had finished


# -- the run directory ------------------------------------------------------------------------


@dataclass
class RunRecord:
    """A run's ``train.yaml`` while it trains: its identity and budget, rewritten (atomically)
    with the environment steps done and the status at every :meth:`save`.

    Attributes:
        path: ``DIR/train.yaml``.
        data: what it holds (add entries, e.g. ``pretrain_result``, before a save).

    Example:
        >>> import tempfile
        >>> record = RunRecord.start(Path(tempfile.mkdtemp()), {"seed": 0}, timesteps=64,
        ...                          source="s", overrides={}, command=[], packages=[])
        >>> record.save(32, "interrupted")
        >>> saved = yaml.safe_load(record.path.read_text())
        >>> saved["seed"], saved["status"], saved["env_steps"]
        (0, 'interrupted', 32)
    """

    path: Path
    data: dict[str, Any]

    @classmethod
    def start(
        cls,
        out: Path,
        identity: dict[str, Any],
        *,
        timesteps: int,
        source: Any,
        overrides: Mapping[str, Any],
        command: Iterable[str],
        packages: Iterable[str],
    ) -> RunRecord:
        """A new record (not yet written) of a run in ``out``.

        Args:
            out: the run directory.
            identity: what defines the run (the resolved scenario and the configuration).
            timesteps: the budget in environment steps.
            source: the scenario as given (a name, a path or a mapping).
            overrides: the ``--set`` values.
            command: the command line.
            packages: the packages whose :func:`versions` to record.

        Returns:
            The record, ``status: running`` at 0 environment steps.
        """
        data = {**identity, "timesteps": timesteps, "scenario_source": source,
                "overrides": dict(overrides), "command": list(command),
                "versions": versions(packages), "status": "running", "env_steps": 0}  # fmt: skip
        return cls(out / TRAIN_RECORD_FILE, data)

    def save(self, env_steps: int, status: str = "running", wrote: Iterable[Path] = ()) -> None:
        """Write the record with ``env_steps`` done and ``status``, and record the SHA-256 of
        it and of the model files just written (:func:`record_files`).

        Args:
            env_steps: environment steps done.
            status: ``running``, ``interrupted`` or ``finished``.
            wrote: the model files written since the last save (checkpoints, the final
                model).
        """
        self.data.update(env_steps=int(env_steps), status=status)
        write_yaml(self.path, self.data)
        record_files(self.path.parent, [self.path, *wrote])


def versions(packages: Iterable[str]) -> dict[str, str]:
    """The versions of Python and of some packages, for ``train.yaml``.

    Args:
        packages: distribution names, e.g. ``("numpy", "torch")``.

    Returns:
        ``{"python": ..., package: version or "not installed", ...}``.

    Example:
        >>> list(versions(["ssa-marl", "numpy"]))
        ['python', 'ssa-marl', 'numpy']
    """
    found = {"python": platform.python_version()}
    for name in packages:
        try:
            found[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            found[name] = "not installed"
    return found


def checkpoints(out: Path, suffix: str = ".zip") -> list[tuple[int, Path]]:
    """The checkpoints of a run directory, ``checkpoints/step_<env steps><suffix>``.

    Args:
        out: the run directory.
        suffix: the checkpoints' file suffix (``.zip`` for Stable-Baselines3, ``.pt`` for
            BenchMARL).

    Returns:
        ``(environment steps, path)`` of every checkpoint, oldest first (``[]`` if none).

    Example:
        >>> import tempfile
        >>> out = Path(tempfile.mkdtemp())
        >>> checkpoints(out)
        []
        >>> (out / "checkpoints").mkdir()
        >>> (out / "checkpoints" / "step_000000032.zip").touch()
        >>> [(steps, path.name) for steps, path in checkpoints(out)]
        [(32, 'step_000000032.zip')]
    """
    found = []
    for path in (out / CHECKPOINT_DIR).glob(f"step_*{suffix}"):
        match = re.fullmatch(r"step_(\d+)" + re.escape(suffix), path.name)
        if match:
            found.append((int(match.group(1)), path))
    return sorted(found)


def write_yaml(path: Path, data: dict) -> None:
    """Write ``data`` as YAML at ``path``, atomically (a temporary file, then renamed).

    Args:
        path: the file (replaced).
        data: plain data (``yaml.safe_dump``).

    Example:
        >>> import tempfile
        >>> path = Path(tempfile.mkdtemp()) / "train.yaml"
        >>> write_yaml(path, {"status": "running", "env_steps": 0})
        >>> path.read_text().splitlines()
        ['status: running', 'env_steps: 0']
    """
    tmp = path.with_suffix(".yaml.tmp")
    tmp.write_text(yaml.safe_dump(data, sort_keys=False))
    os.replace(tmp, path)


# -- the model files and their checksums -------------------------------------------------------


def record_files(out: Path, written: Iterable[Path] | None = None) -> Path:
    """Record the SHA-256 of model files in ``out/SHA256SUMS`` (atomically): of the files just
    written, the others' recorded digests kept (so a file damaged since it was recorded stays
    caught, however often the run is saved); or of every model file of the run (``train.yaml``
    and :data:`MODEL_SUFFIXES`, in ``out`` and ``out/checkpoints``) when the run has no
    manifest yet or ``written`` is ``None``.

    Args:
        out: the run directory.
        written: the files just written (in ``out``); ``None``: every model file.

    Returns:
        The manifest's path.

    Example:
        >>> import tempfile
        >>> out = Path(tempfile.mkdtemp())
        >>> write_yaml(out / "train.yaml", {"algo": "ppo"})
        >>> print(record_files(out).read_text(), end="")
        4bf9b1a455cdd71590cc998481bc7d39ae73d40ee3c2bbe53d4c83590b82e05d  train.yaml
    """
    target = out / MANIFEST_FILE
    if written is None or not target.exists():
        found = [*sorted(out.glob("*")), *sorted((out / CHECKPOINT_DIR).glob("*"))]
        written = [out / TRAIN_RECORD_FILE] if (out / TRAIN_RECORD_FILE).is_file() else []
        written += [path for path in found if path.is_file() and path.suffix in MODEL_SUFFIXES]
        sums: dict[str, str] = {}
    else:  # the lines that are still right; a damaged one is dropped (its file then unlisted)
        lines = re.findall(r"^([0-9a-f]{64})  (\S.*)$", target.read_text(errors="replace"), re.M)
        sums = {name: digest for digest, name in lines}
    for path in dict.fromkeys(written):
        sums[path.relative_to(out).as_posix()] = hashlib.sha256(path.read_bytes()).hexdigest()
    tmp = target.with_suffix(".tmp")
    tmp.write_text("".join(f"{digest}  {name}\n" for name, digest in sums.items()))
    os.replace(tmp, target)
    return target


def run_folder(path: Path) -> Path:
    """The run directory of a file in it: its folder, or the one above ``checkpoints/``.

    Args:
        path: ``train.yaml``, a model file or a checkpoint of a run.

    Returns:
        The folder holding the run's ``train.yaml`` (and ``SHA256SUMS``).

    Example:
        >>> run_folder(Path("runs/a/checkpoints/step_000000064.pt")).as_posix()
        'runs/a'
        >>> run_folder(Path("runs/a/policy.safetensors")).as_posix()
        'runs/a'
    """
    folder = path.parent
    if folder.name == CHECKPOINT_DIR and not (folder / TRAIN_RECORD_FILE).exists():
        return folder.parent
    return folder


def _sums(manifest: Path, what: str, error: type[SSAMarlError]) -> dict[str, str]:
    """``{relative path: SHA-256}`` of a ``SHA256SUMS``, read strictly: any damage is an error."""
    fix = f"copy the run again, or delete {manifest.name} to load the run unchecked"
    try:
        text = manifest.read_bytes().decode("ascii")
    except UnicodeDecodeError:
        raise error(f"{what}: {manifest}: not a checksums file (damaged); {fix}") from None
    lines = text.split("\n")
    if lines[-1] or len(lines) < 2:  # sha256sum's format ends every line, the last included
        raise error(f"{what}: {manifest}: cut short (damaged); {fix}")
    sums = {}
    for k, line in enumerate(lines[:-1], start=1):
        match = re.fullmatch(r"([0-9a-f]{64})  (\S[^\n]*)", line)
        if match is None or match.group(2) in sums:
            raise error(f"{what}: {manifest}: line {k} is not '<SHA-256>  <file>' (damaged); {fix}")
        sums[match.group(2)] = match.group(1)
    return sums


def read_model_file(
    path: Path, what: str, error: type[SSAMarlError] = PolicyError
) -> tuple[bytes, str]:
    """The bytes of a model file of a run (``train.yaml``, weights, a model or a checkpoint),
    checked against the run's ``SHA256SUMS`` when it has one (a run of 0.5 or before has none
    and is read unchecked).

    Args:
        path: the file.
        what: who reads it, for the message (``"sb3:runs/a"``).
        error: the error to raise (:class:`~ssa_marl.errors.PolicyError` for a policy spec,
            :class:`~ssa_marl.errors.TrainingError` for ``--resume``).

    Returns:
        ``(the file's bytes, their SHA-256)``.

    Raises:
        SSAMarlError: ``error``: the file cannot be read, ``SHA256SUMS`` is damaged or does not
            list it, or its SHA-256 is not the one recorded; one line naming the file, what is
            wrong and what to do.

    Example:
        >>> import tempfile
        >>> out = Path(tempfile.mkdtemp())
        >>> write_yaml(out / "train.yaml", {"algo": "ppo"})
        >>> _ = record_files(out)
        >>> read_model_file(out / "train.yaml", "sb3:run")[0]
        b'algo: ppo\\n'
        >>> _ = (out / "train.yaml").write_text("algo: dqn\\n")
        >>> read_model_file(out / "train.yaml", "sb3:run")
        Traceback (most recent call last):
        ...
        ssa_marl.errors.PolicyError: sb3:run: .../train.yaml: damaged or changed since training ...
    """
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise error(f"{what}: {path}: cannot be read ({exc.strerror or exc})") from None
    digest = hashlib.sha256(data).hexdigest()
    folder = run_folder(path)
    manifest = folder / MANIFEST_FILE
    if manifest.exists():
        name = path.relative_to(folder).as_posix()
        recorded = _sums(manifest, what, error).get(name)
        if recorded is None:
            raise error(f"{what}: {manifest} does not list {name} (damaged, or the file was "
                        f"added after training); copy the run again, or delete {manifest.name} "
                        "to load the run unchecked")  # fmt: skip
        if recorded != digest:
            raise error(f"{what}: {path}: damaged or changed since training (its SHA-256 is not "
                        f"the one {manifest.name} records); copy the run again or retrain it, "
                        f"or delete {manifest.name} to load it as it is")  # fmt: skip
    return data, digest


def unreadable(
    what: str, path: Path, exc: BaseException, error: type[SSAMarlError] = PolicyError
) -> SSAMarlError:
    """The one-line error for a model file that does not parse: the file, the parser's reason
    (its first 200 characters, on one line) and what to do.

    Args:
        what: who reads it (``"sb3:runs/a"``).
        path: the file.
        exc: the parser's exception.
        error: the error class to build.

    Returns:
        The error, to raise.

    Example:
        >>> print(unreadable("sb3:a", Path("a/policy.safetensors"), ValueError("bad\\nheader")))
        sb3:a: a/policy.safetensors: cannot be read (ValueError: bad header); the file is
        damaged: copy the run again or retrain it
    """
    return error(f"{what}: {path}: cannot be read ({exception_line(exc)}); the file is damaged: "
                 "copy the run again or retrain it")  # fmt: skip


def check_record(
    config: dict[str, Any], path: Path, what: str, checks: Mapping[str, Callable[[Any], bool]]
) -> None:
    """Refuse a ``train.yaml`` that lacks what rebuilding its model needs, naming the key.

    Args:
        config: the record as read (:func:`read_train_record`).
        path: its file, for the message.
        what: who reads it (``"sb3:runs/a"``).
        checks: ``{key: test of its value}``; a missing key or a value failing its test is an
            error.

    Raises:
        PolicyError: the first key missing or failing its test.

    Example:
        >>> check_record({"algo": "ppo"}, Path("a/train.yaml"), "sb3:a",
        ...              {"algo": lambda v: v in ("ppo",), "hyper": lambda v: True})
        Traceback (most recent call last):
        ...
        ssa_marl.errors.PolicyError: sb3:a: a/train.yaml: 'hyper' is not that of a training run ...
    """
    for key, valid in checks.items():
        if key not in config or not valid(config[key]):
            found = "missing" if key not in config else f"{config[key]!r:.60}"
            raise PolicyError(f"{what}: {path}: {key!r} is not that of a training run ({found}); "
                              "the file is damaged: copy the run again or retrain it")  # fmt: skip


def is_mapping_with(*keys: str) -> Callable[[Any], bool]:
    """A :func:`check_record` test: a mapping whose ``keys`` (dotted paths) are mappings or lists.

    Args:
        keys: dotted paths inside the value (``"sensors.sites"``).

    Returns:
        The test.

    Example:
        >>> test = is_mapping_with("observation", "sensors.sites")
        >>> test({"observation": {}, "sensors": {"sites": []}}), test({"observation": {}})
        (True, False)
    """

    def test(value: Any) -> bool:
        if not isinstance(value, dict):
            return False
        for key in keys:
            node: Any = value
            for part in key.split("."):
                node = node.get(part) if isinstance(node, dict) else None
            if not isinstance(node, (dict, list)):
                return False
        return True

    return test


_CONFIGS: dict[str, dict[str, Any]] = {}


def read_train_record(path: Path, what: str | None = None) -> dict[str, Any]:
    """A run's ``train.yaml`` read safely (plain YAML) and checked against ``SHA256SUMS``
    (:func:`read_model_file`), parsed once per process: later reads of the same content return
    a copy of the same data, so the policy instances of a batch of episodes (one per sensor and
    episode) do not parse it again.

    Args:
        path: the ``train.yaml``.
        what: who reads it, for messages (default: the path).

    Returns:
        Its data (a copy: changing it changes no other reader's).

    Raises:
        PolicyError: the file is damaged (:func:`read_model_file`), is not YAML or not a
            mapping.

    Example:
        >>> import tempfile
        >>> path = Path(tempfile.mkdtemp()) / "train.yaml"
        >>> write_yaml(path, {"algo": "mappo", "hyper": {"lr": 0.1}})
        >>> first = read_train_record(path)
        >>> first["hyper"]["lr"] = 1.0
        >>> read_train_record(path)
        {'algo': 'mappo', 'hyper': {'lr': 0.1}}
        >>> _ = path.write_text("algo: [mappo")
        >>> read_train_record(path, "benchmarl:run")
        Traceback (most recent call last):
        ...
        ssa_marl.errors.PolicyError: benchmarl:run: .../train.yaml: cannot be read (ParserError: ...
    """
    what = what or str(path)
    data, digest = read_model_file(path, what)
    if digest not in _CONFIGS:
        loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
        try:
            config = yaml.load(data.decode("utf-8"), Loader=loader)  # safe
        except (UnicodeDecodeError, yaml.YAMLError) as exc:
            raise unreadable(what, path, exc) from None
        if not isinstance(config, dict):
            raise PolicyError(f"{what}: {path}: not the record of a training run (a mapping "
                              f"of keys; got {type(config).__name__}); the file is damaged: copy "
                              "the run again or retrain it")  # fmt: skip
        _CONFIGS[digest] = config
    return copy.deepcopy(_CONFIGS[digest])


def _differences(old: dict, new: dict, prefix: str = "") -> list[str]:
    keys = sorted(set(old) | set(new), key=str)
    out = []
    for key in keys:
        a, b = old.get(key), new.get(key)
        if isinstance(a, dict) and isinstance(b, dict):
            out += _differences(a, b, f"{prefix}{key}.")
        elif a != b:
            out.append(f"{prefix}{key} ({a!r} there, {b!r} now)")
    return out


def prepare_run_dir(
    out: Path,
    identity: dict,
    resume: bool,
    *,
    keys: Iterable[str] | None = None,
    upgrade: Callable[[dict], dict] = dict,
    suffix: str = ".zip",
) -> tuple[Path | None, dict | None]:
    """Check that ``out`` can take a run of ``identity``: a new or empty directory, or the same
    run (its ``train.yaml`` records the same identity), to resume or already finished.

    Args:
        out: the run directory.
        identity: the run's identity: ``{"scenario": resolved mapping,
            **TrainConfig.identity()}``.
        resume: continue an unfinished run from its latest checkpoint.
        keys: the ``train.yaml`` keys that define a run (default: those of ``identity``).
        upgrade: renames the keys of an older ``train.yaml`` before they are compared.
        suffix: the checkpoints' file suffix (:func:`checkpoints`).

    Returns:
        ``(checkpoint to resume from, old train.yaml)``: ``(None, None)`` for a new run,
        ``(None, old)`` for a finished one without ``resume``, and with ``resume`` the
        latest checkpoint (``None`` if there is none yet) and the old record.

    Raises:
        TrainingError: ``out`` holds other files, a run of another configuration (naming what
            differs), or an unfinished run without ``resume``.

    Example:
        >>> import tempfile
        >>> out = Path(tempfile.mkdtemp())
        >>> prepare_run_dir(out, {"seed": 0}, resume=False)
        (None, None)
        >>> (out / "notes.txt").touch()
        >>> prepare_run_dir(out, {"seed": 0}, resume=False)
        Traceback (most recent call last):
        ...
        ssa_marl.errors.TrainingError: ... is not a training directory; choose another --out
    """
    config_path = out / TRAIN_RECORD_FILE
    if not config_path.exists():
        if out.exists() and any(out.iterdir()):
            raise TrainingError(
                f"{out} exists and is not a training directory; choose another --out"
            )
        return None, None
    try:
        old = upgrade(read_train_record(config_path, f"--out {out}"))
    except PolicyError as exc:
        raise TrainingError(f"{exc}; or choose another --out") from None
    recorded = {k: old[k] for k in (identity if keys is None else keys) if k in old}
    if "scenario" in recorded and same_scenario(recorded["scenario"], identity.get("scenario")):
        recorded["scenario"] = identity["scenario"]  # the same scenario, spelt as now
    different = _differences(recorded, identity)
    if different:
        raise TrainingError(
            f"{out} holds a training run of another configuration: "
            + "; ".join(different[:5])
            + (" ..." if len(different) > 5 else "")
            + "; choose another --out"
        )
    if not resume:
        if old.get("status") == "finished":
            return None, old
        raise TrainingError(
            f"{out} holds an unfinished training run (status {old.get('status')!r}, "
            f"{old.get('env_steps', 0)} environment steps); use --resume to continue it or "
            "choose another --out"
        )
    found = checkpoints(out, suffix)
    return (found[-1][1] if found else None), old


def write_rows_csv(rows: list[dict[str, Any]], path: Path) -> Path:
    """Write ``rows`` as a CSV file at ``path``, atomically (a temporary file, then renamed).

    Args:
        rows: the rows, as mappings from column name to value; the header is every key, in
            order of first appearance, and a row without a key leaves its cell empty.
        path: the file to write (replaced).

    Returns:
        ``path``.

    Example:
        >>> import tempfile
        >>> path = Path(tempfile.mkdtemp()) / "rows.csv"
        >>> write_rows_csv([{"a": 1}, {"a": 2, "b": 3}], path).read_text().splitlines()
        ['a,b', '1,', '2,3']
    """
    keys = list(dict.fromkeys(k for row in rows for k in row))
    tmp = path.with_suffix(".csv.tmp")
    with open(tmp, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=keys)
        writer.writeheader()
        writer.writerows(rows)
    os.replace(tmp, path)
    return path


def write_weights(state_dict: Mapping[str, Any], path: Path) -> Path:
    """Write a torch module's weights as safetensors (loading them runs no code), atomically.

    Args:
        state_dict: ``module.state_dict()``; entries that are not tensors (TensorDict's
            metadata) are left out, and every tensor is copied (safetensors refuses shared
            storage, e.g. a feature extractor shared by the actor and the critic).
        path: the ``.safetensors`` file (replaced; mode 0644).

    Returns:
        ``path``.

    Example:
        >>> import tempfile, torch
        >>> path = write_weights({"w": torch.ones(2), "meta": None},
        ...                      Path(tempfile.mkdtemp()) / "policy.safetensors")
        >>> from safetensors.torch import load_file
        >>> load_file(str(path))
        {'w': tensor([1., 1.])}
    """
    import torch
    from safetensors.torch import save_file

    weights = {k: v.detach().cpu().clone().contiguous() for k, v in state_dict.items()
               if isinstance(v, torch.Tensor)}  # fmt: skip
    tmp = path.with_suffix(".tmp")
    save_file(weights, str(tmp))
    tmp.chmod(0o644)  # safetensors writes 0600; a model file is shared
    tmp.replace(path)
    return path


def read_progress(path: Path, keep_until: int | None = None) -> list[dict[str, Any]]:
    """The rows of a ``progress.csv`` to keep when a run resumes.

    Args:
        path: the file.
        keep_until: keep the rows up to this many environment steps (``time/env_steps``; the
            rows after the checkpoint are dropped); ``None``: none (a new run starts empty).

    Returns:
        The rows kept, as read (strings).

    Example:
        >>> import tempfile
        >>> path = write_rows_csv([{"time/env_steps": 8}, {"time/env_steps": 16}],
        ...                       Path(tempfile.mkdtemp()) / "progress.csv")
        >>> read_progress(path, keep_until=8), read_progress(path)
        ([{'time/env_steps': '8'}], [])
    """
    if keep_until is None or not path.exists():
        return []
    with open(path, newline="") as handle:
        return [row for row in csv.DictReader(handle)
                if float(row.get("time/env_steps") or 0) <= keep_until]  # fmt: skip


def write_learning_curve(out: Path) -> Path | None:
    """Plot ``out/learning_curve.png`` from ``out/progress.csv``: the network return, the final
    mean covariance trace (log scale) and the final custody fraction against environment steps,
    the panels that have values.

    Args:
        out: the run directory.

    Returns:
        The figure's path, or ``None`` (nothing written) without matplotlib, without
        ``progress.csv`` or without values to plot.

    Example:
        >>> import tempfile
        >>> out = Path(tempfile.mkdtemp())
        >>> write_learning_curve(out) is None  # no progress.csv yet
        True
        >>> _ = write_rows_csv([{"time/env_steps": 32, "rollout/ep_rew_mean": 1.0}],
        ...                    out / PROGRESS_FILE)
        >>> path = write_learning_curve(out)
        >>> path is None or path.name == "learning_curve.png"  # None without matplotlib
        True
    """
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError:  # the plot extra is optional
        return None
    path = out / PROGRESS_FILE
    if not path.exists():
        return None
    with open(path, newline="") as handle:
        rows = list(csv.DictReader(handle))
    panels = [
        ("rollout/ep_rew_mean", "episode return (network)", False),
        ("rollout/ep_final_mean_trace_pos_km2", "final mean tr(P_1:3) (km²)", True),
        ("rollout/ep_final_custody_fraction", "final custody fraction", False),
    ]

    def series(key: str) -> tuple[list[float], list[float]]:
        pts = [(float(r["time/env_steps"]), float(r[key])) for r in rows if r.get(key)]
        return [p[0] for p in pts], [p[1] for p in pts]

    panels = [p for p in panels if series(p[0])[0]]
    if not panels:
        return None
    figure = Figure(figsize=(5.0 * len(panels), 3.6), constrained_layout=True)
    FigureCanvasAgg(figure)
    for k, (key, label, log) in enumerate(panels):
        ax = figure.add_subplot(1, len(panels), k + 1)
        ax.plot(*series(key), color="tab:blue")
        ax.set_xlabel("environment steps")
        ax.set_ylabel(label)
        if log:
            ax.set_yscale("log")
        ax.grid(alpha=0.3)
    target = out / CURVE_FILE
    figure.savefig(target, dpi=110)
    return target
