"""Training with BenchMARL (``ssa-marl train --framework benchmarl``): one of its discrete-action
algorithms on a scenario's batched TorchRL env, into the run directory layout of the SB3 runs
(:mod:`ssa_marl.experiments.training_runs`).

:func:`train` trains one :class:`BenchmarlConfig` into ``DIR``:

* ``train.yaml``: ``framework: benchmarl``, the resolved scenario, the algorithm, the resolved
  BenchMARL configurations (``hyper``: ``experiment``, ``algorithm``, ``model``,
  ``critic_model``), seeds, the command, versions, ``status`` and ``env_steps``;
* ``policy.safetensors``: the policy's weights (a format that cannot run code when loaded;
  ``benchmarl:DIR`` in ``compare``);
* ``checkpoints/step_<env steps>.pt``: BenchMARL's whole experiment state (losses, optimisers,
  buffers, collector), tensors only: it loads with ``torch.load(weights_only=True)``;
* ``progress.csv``, ``tensorboard/``, ``learning_curve.png`` as for SB3 runs.

Environment steps are BenchMARL's frames: one world transition of one copy. ``resume=True``
continues the latest checkpoint of the same run up to ``timesteps``.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import logging
import math
import tempfile
import time
import warnings
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import torch
from benchmarl.algorithms import algorithm_config_registry
from benchmarl.experiment import Callback, Experiment, ExperimentConfig
from benchmarl.models import MlpConfig
from tensordict import TensorDictBase

from ssa_marl._compat import moved_names
from ssa_marl.envs.infos import EPISODE_KEYS
from ssa_marl.errors import TrainingError, exception_line
from ssa_marl.experiments.training_runs import (
    CHECKPOINT_DIR,
    PROGRESS_FILE,
    TENSORBOARD_DIR,
    RunRecord,
    TrainingInterrupted,
    TrainResult,
    checkpoints,
    prepare_run_dir,
    read_model_file,
    read_progress,
    write_learning_curve,
    write_rows_csv,
    write_weights,
)
from ssa_marl.scenario import Scenario, load_scenario
from ssa_marl.torchrl.env import GROUP
from ssa_marl.torchrl.tasks import SSATaskClass

if not TYPE_CHECKING:  # the names of 0.5 that live elsewhere now (deprecated; not typed)
    __getattr__ = moved_names(__name__)

FRAMEWORK = "benchmarl"
"""``train.yaml``'s ``framework`` of a BenchMARL run."""
ALGORITHMS = ("mappo", "ippo", "masac", "isac", "qmix", "vdn", "iql")
"""BenchMARL's algorithms for discrete actions, the ``--algo`` names with ``--framework
benchmarl`` (MADDPG and IDDPG act continuously only)."""
WEIGHTS_FILE = "policy.safetensors"
"""The trained policy's weights, in the run directory."""
CHECKPOINT_SUFFIX = ".pt"
"""BenchMARL checkpoints: ``checkpoints/step_<env steps>.pt``."""
BENCHMARL_IDENTITY_KEYS = ("scenario", "framework", "algo", "seed", "num_envs", "hyper")
"""``train.yaml`` keys that define a BenchMARL run (compared on ``--resume``)."""
VERSIONED = ("ssa-marl", "numpy", "torch", "torchrl", "tensordict", "benchmarl")
"""The packages whose versions ``train.yaml`` records."""
SECTIONS = ("experiment", "algorithm", "model", "critic_model")
"""The parts of ``hyper``: BenchMARL's ``ExperimentConfig``, the algorithm's config, and the
actor's and the critic's ``MlpConfig``."""
EXPERIMENT_DEFAULTS: dict[str, Any] = {
    "sampling_device": "cpu",
    "train_device": "cpu",
    "buffer_device": "cpu",
    "share_policy_params": True,
    "prefer_continuous_actions": False,
    "loggers": [],
    "create_json": False,
    "evaluation": False,
    "render": False,
    "keep_checkpoints_num": None,
    # the measured recipe (docs/training.md): it beat BenchMARL's VMAS-tuned defaults' 5e-5
    # learning rate and 45 passes over every 6,000 frames on our tasks
    "lr": 3.0e-4,
    "on_policy_collected_frames_per_batch": 4608,
    "on_policy_minibatch_size": 512,
    "on_policy_n_minibatch_iters": 20,
}
"""Where ``ssa-marl train`` departs from BenchMARL's experiment defaults: the CPU, one policy
shared by the sensors, our own logs (``progress.csv``, ``tensorboard/``) instead of BenchMARL's
loggers, no evaluation rollouts (``ssa-marl compare`` evaluates), every checkpoint kept, and
the on-policy settings of the measured recipe."""
ALGORITHM_DEFAULTS: dict[str, dict[str, Any]] = {"mappo": {"entropy_coef": 0.01},
                                                 "ippo": {"entropy_coef": 0.01}}  # fmt: skip
"""The recipe's algorithm settings over BenchMARL's (an entropy bonus for the PPO variants)."""
MODEL_DEFAULTS: dict[str, Any] = {"num_cells": [128, 128]}
"""The recipe's actor and critic MLPs (BenchMARL's default is [256, 256])."""
_RUN_KEYS = ("max_n_frames", "max_n_iters", "checkpoint_interval", "checkpoint_at_end",
             "save_folder", "restore_file", "restore_map_location")  # fmt: skip
"""Experiment fields set by the run itself (budget, checkpoints, folders), not by ``hyper``."""


def _plain(value: Any) -> Any:
    """A config value as YAML data: classes by their dotted name."""
    if isinstance(value, type):
        return f"{value.__module__}.{value.__qualname__}"
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    return value


def _model_config(values: Mapping[str, Any]) -> MlpConfig:
    """An ``MlpConfig`` from plain data (class names imported, as BenchMARL's YAML loader does)."""
    from benchmarl.utils import _class_from_name

    kwargs = {k: (_class_from_name(v) if k.endswith("class") and isinstance(v, str) else v)
              for k, v in values.items()}  # fmt: skip
    return MlpConfig(**kwargs)


@dataclass(frozen=True)
class BenchmarlConfig:
    """One BenchMARL training run of ``ssa-marl train --framework benchmarl``.

    Args:
        scenario: a bundled name, a YAML path or a mapping.
        algo: one of :data:`ALGORITHMS`.
        timesteps: environment steps (BenchMARL frames) to train; BenchMARL stops after the
            collection batch that reaches it.
        seed: the experiment's seed (copy ``i`` of the env starts from ``seed + i``).
        num_envs: copies of the world stepped together per collection
            (``on_policy_n_envs_per_worker`` / ``off_policy_n_envs_per_worker``).
        overrides: dotted scenario keys and values.
        hyper: BenchMARL settings over its defaults and ours (:data:`EXPERIMENT_DEFAULTS`):
            ``lr``, ``gamma``, ``on_policy_collected_frames_per_batch``, ... (fields of
            ``ExperimentConfig``, or ``experiment.KEY``), ``algorithm.KEY`` (the algorithm's
            config), ``model.KEY`` and ``critic_model.KEY`` (``MlpConfig``: ``num_cells``,
            ``activation_class``, ...).
        checkpoint_every: environment steps between checkpoints (rounded up to whole
            collection batches; default a tenth of the budget).
        threads: torch threads.

    Raises:
        TrainingError: an unknown algorithm (naming the allowed ones, and why MADDPG/IDDPG are
            not), a non-positive budget or count, or an unknown ``hyper`` key (naming the
            allowed ones).

    Example:
        >>> config = BenchmarlConfig("action_masking_study_corrected", "qmix",
        ...                          hyper={"lr": 1e-3, "model.num_cells": [64]})
        >>> resolved = config.resolved_hyper
        >>> resolved["experiment"]["lr"], resolved["model"]["num_cells"], config.on_policy
        (0.001, [64], False)
        >>> BenchmarlConfig("action_masking_study_corrected", "maddpg")
        Traceback (most recent call last):
        ...
        ssa_marl.errors.TrainingError: --algo maddpg: BenchMARL's MADDPG acts continuously ...
    """

    scenario: str | Mapping
    algo: str = "mappo"
    timesteps: int = 100_000
    seed: int = 0
    num_envs: int = 16
    overrides: Mapping[str, Any] = field(default_factory=dict)
    hyper: Mapping[str, Any] = field(default_factory=dict)
    checkpoint_every: int | None = None
    threads: int = 1

    def __post_init__(self) -> None:
        if self.algo in ("maddpg", "iddpg"):
            raise TrainingError(
                f"--algo {self.algo}: BenchMARL's {self.algo.upper()} acts continuously only; "
                f"sensor tasking is discrete: {', '.join(ALGORITHMS)}"
            )
        if self.algo not in ALGORITHMS:
            raise TrainingError(
                f"unknown algorithm {self.algo!r} with --framework benchmarl; allowed: "
                + ", ".join(ALGORITHMS)
            )
        for name in ("timesteps", "num_envs", "threads"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise TrainingError(f"{name} must be an integer >= 1, got {value!r}")
        self.resolved_hyper  # noqa: B018  (unknown keys fail here, not mid-run)

    @property
    def on_policy(self) -> bool:
        """Whether the algorithm learns on-policy (MAPPO, IPPO) rather than from a replay
        buffer."""
        return algorithm_config_registry[self.algo].on_policy()

    @property
    def resolved_hyper(self) -> dict[str, dict[str, Any]]:
        """Every BenchMARL setting of the run but its budget and folders, as plain data.

        Returns:
            ``{"experiment": ..., "algorithm": ..., "model": ..., "critic_model": ...}``:
            BenchMARL's YAML defaults, then :data:`EXPERIMENT_DEFAULTS` and ``num_envs``, then
            ``hyper``.

        Raises:
            TrainingError: an unknown key.
        """
        experiment = dataclasses.asdict(ExperimentConfig.get_from_yaml())
        for key in _RUN_KEYS:
            experiment.pop(key)
        experiment.update(EXPERIMENT_DEFAULTS)
        experiment["on_policy_n_envs_per_worker"] = self.num_envs
        experiment["off_policy_n_envs_per_worker"] = self.num_envs
        algorithm = algorithm_config_registry[self.algo].get_from_yaml()
        mlp = {**_plain(dataclasses.asdict(MlpConfig.get_from_yaml())), **MODEL_DEFAULTS}
        sections = {
            "experiment": experiment,
            "algorithm": {**dataclasses.asdict(algorithm), **ALGORITHM_DEFAULTS.get(self.algo, {})},
            "model": mlp,
            "critic_model": dict(mlp),
        }
        for key, value in self.hyper.items():
            section, _, name = key.rpartition(".")
            section = section or "experiment"
            if section not in sections or name not in sections[section]:
                allowed = sections.get(section, sections["experiment"])
                raise TrainingError(
                    f"--hyper {key}: unknown BenchMARL setting; {section} takes "
                    f"{', '.join(sorted(allowed))}"
                    + ("" if section in sections else f" (sections: {', '.join(SECTIONS)})")
                )
            sections[section][name] = _plain(value)
        return sections

    def identity(self) -> dict[str, Any]:
        """What defines the run, for ``train.yaml`` and ``--resume`` (the scenario aside).

        Returns:
            The :data:`BENCHMARL_IDENTITY_KEYS` values but the scenario, ``hyper`` resolved.
        """
        return {"framework": FRAMEWORK, "algo": self.algo, "seed": self.seed,
                "num_envs": self.num_envs, "hyper": self.resolved_hyper}  # fmt: skip


def _frames_per_batch(hyper: Mapping[str, Mapping[str, Any]], on_policy: bool) -> int:
    """Environment steps BenchMARL collects per iteration.

    Args:
        hyper: a resolved ``hyper`` (:attr:`BenchmarlConfig.resolved_hyper`).
        on_policy: the algorithm learns on-policy.

    Returns:
        ``on_policy_collected_frames_per_batch`` or ``off_policy_collected_frames_per_batch``.
    """
    kind = "on_policy" if on_policy else "off_policy"
    return int(hyper["experiment"][f"{kind}_collected_frames_per_batch"])


@contextlib.contextmanager
def quiet() -> Iterator[None]:
    """Silence, for the call, what torchrl and torch print that a user of ours cannot act on:
    the deprecation of the collector BenchMARL 1.5 builds (``SyncDataCollector``), torch's
    ``size_average`` deprecation inside torchrl's masked categorical, and torchrl's INFO lines
    (restored afterwards; every other warning is left as it is).

    Yields:
        Nothing: the silenced block runs inside it.

    Example:
        >>> import warnings
        >>> with warnings.catch_warnings(record=True) as seen, quiet():
        ...     warnings.warn("SyncDataCollector has been deprecated", DeprecationWarning)
        ...     warnings.warn("something of yours", UserWarning)
        >>> [str(w.message) for w in seen]
        ['something of yours']
    """
    logger = logging.getLogger("torchrl")
    level = logger.level
    with warnings.catch_warnings():
        warnings.filterwarnings(
            "ignore", "SyncDataCollector has been deprecated", DeprecationWarning
        )
        warnings.filterwarnings(
            "ignore", "size_average and reduce args will be deprecated", UserWarning
        )
        logger.setLevel(max(level, logging.WARNING))
        try:
            yield
        finally:
            logger.setLevel(level)


def build_experiment(
    scenario: Scenario | Mapping,
    algo: str,
    hyper: Mapping[str, Mapping[str, Any]],
    seed: int,
    *,
    folder: Path,
    run: Mapping[str, Any] | None = None,
    callbacks: list[Callback] | None = None,
    experiment_class: type[Experiment] = Experiment,
    task_class: type[SSATaskClass] = SSATaskClass,
    **kwargs: Any,
) -> Experiment:
    """A BenchMARL ``Experiment`` of a scenario's task from plain configuration data (a
    ``train.yaml``'s), the way :func:`train` and ``benchmarl:DIR`` build it.

    Args:
        scenario: the resolved scenario (a :class:`~ssa_marl.scenario.Scenario` or its
            mapping).
        algo: one of :data:`ALGORITHMS`.
        hyper: the resolved ``hyper`` sections.
        seed: the experiment's seed.
        folder: BenchMARL's ``save_folder`` (its ``config.pkl`` goes there; never read back).
        run: the run's own experiment fields (budget, checkpoints, ``restore_file``).
        callbacks: BenchMARL callbacks.
        experiment_class: ``Experiment`` or a subclass.
        task_class: :class:`~ssa_marl.torchrl.tasks.SSATaskClass` or a subclass.
        **kwargs: passed to ``experiment_class``.

    Returns:
        The experiment, built (environments, algorithm, collector), not run.

    Example:
        >>> import tempfile
        >>> from ssa_marl.scenario import load_scenario
        >>> scenario = load_scenario("action_masking_study_corrected", {"targets.count": 4})
        >>> config = BenchmarlConfig(scenario.to_dict(), "iql", num_envs=2)
        >>> experiment = build_experiment(scenario, "iql", config.resolved_hyper, 0,
        ...                               folder=Path(tempfile.mkdtemp()))
        >>> experiment.group_map, experiment.on_policy
        ({'sensor': ['sensor_0', 'sensor_1', 'sensor_2']}, False)
    """
    mapping = scenario.to_dict() if isinstance(scenario, Scenario) else dict(scenario)
    fields = {"max_n_frames": None, "max_n_iters": 1, "checkpoint_interval": 0,
              "checkpoint_at_end": False, "restore_file": None, "restore_map_location": None,
              **hyper["experiment"], **(run or {}), "save_folder": str(folder)}  # fmt: skip
    config = ExperimentConfig(**fields)
    algorithm = algorithm_config_registry[algo](**hyper["algorithm"])
    task = task_class("ssa_marl", {"scenario": mapping, "overrides": {}})
    with quiet():
        return experiment_class(
            task=task,
            algorithm_config=algorithm,
            model_config=_model_config(hyper["model"]),
            critic_model_config=_model_config(hyper["critic_model"]),
            seed=seed,
            config=config,
            callbacks=callbacks,
            **kwargs,
        )


class _Run(Experiment):
    """BenchMARL's experiment, checkpointing into the run directory's layout; it closes (its
    collector and environments) when :meth:`finish` says, not when its run loop ends or is
    interrupted, so that the last checkpoint can still be saved."""

    def __init__(self, *args: Any, out: Path, on_save: Any, **kwargs: Any) -> None:
        self.out, self.on_save = out, on_save
        super().__init__(*args, **kwargs)

    def close(self) -> None:  # BenchMARL's, called at the end of run() and on an exception
        pass

    def finish(self) -> None:
        super().close()

    def save_checkpoint(self) -> Path:
        path = self.out / CHECKPOINT_DIR / f"step_{self.total_frames:09d}{CHECKPOINT_SUFFIX}"
        path.parent.mkdir(exist_ok=True)
        torch.save(self.state_dict(), path)
        self.on_save(self.total_frames, wrote=[path])
        return path

    def _save_experiment(self) -> None:  # BenchMARL's hook: every checkpoint_interval frames
        self.save_checkpoint()

    def _load_experiment(self) -> Experiment:  # BenchMARL's restore, tensors only (no code)
        checkpoint = Path(self.config.restore_file)
        what = f"--resume from {checkpoint.name}"
        data, _ = read_model_file(checkpoint, what, TrainingError)
        try:
            state = torch.load(
                io.BytesIO(data), map_location=self.config.restore_map_location, weights_only=True
            )
            self.load_state_dict(state)
        except Exception as exc:  # whatever a damaged checkpoint raises: one line, not a trace
            raise TrainingError(f"{what}: {checkpoint}: cannot be read ({exception_line(exc)}); "
                                "the checkpoint is damaged: delete it to resume from the one "
                                "before") from None  # fmt: skip
        return self


class _Progress(Callback):
    """``progress.csv`` and ``tensorboard/``: one row per iteration, the SB3 runs' columns."""

    def __init__(self, out: Path, keep_until: int | None) -> None:
        super().__init__()
        self.out = out
        self.rows = read_progress(out / PROGRESS_FILE, keep_until)
        self.row: dict[str, Any] = {}
        try:
            from torch.utils.tensorboard import SummaryWriter

            self.writer: Any = SummaryWriter(str(out / TENSORBOARD_DIR))
        except ImportError:  # tensorboard is in the train extra
            self.writer = None

    def __getstate__(self) -> dict[str, Any]:  # BenchMARL pickles its callbacks (config.pkl)
        return {"out": self.out}

    def on_batch_collected(self, batch: TensorDictBase) -> None:
        experiment = self.experiment
        assert experiment is not None
        self.row = {"time/env_steps": experiment.total_frames,
                    "time/iterations": experiment.n_iters_performed + 1}  # fmt: skip
        done = batch.get(("next", "done")).squeeze(-1)
        invalid = batch.get(("next", GROUP, "info", "invalid_action"))
        self.row["rollout/invalid_action_fraction"] = float(invalid.float().mean())
        if bool(done.any()):
            returns = batch.get(("next", GROUP, "episode_reward"))[done]  # [episodes, M, 1]
            self.row["rollout/ep_rew_mean"] = float(returns.mean())
            self.row["rollout/episodes"] = int(done.sum())
            for key in EPISODE_KEYS:
                final = batch.get(("next", "info", key))[done]
                self.row[f"rollout/ep_final_{key}"] = float(final.mean())

    def on_train_end(self, training_td: TensorDictBase, group: str) -> None:
        for key in training_td.keys():  # noqa: SIM118  (a TensorDict's keys)
            if isinstance(key, str) and key.startswith("loss"):
                self.row[f"train/{key}"] = float(training_td.get(key).mean())
        self.rows.append(self.row)
        write_rows_csv(self.rows, self.out / PROGRESS_FILE)
        if self.writer is not None:
            steps = self.row["time/env_steps"]
            for key, value in self.row.items():
                if key != "time/env_steps":
                    self.writer.add_scalar(key, value, steps)
            self.writer.flush()


def train(
    config: BenchmarlConfig,
    out: str | Path,
    *,
    resume: bool = False,
    command: list[str] | tuple[str, ...] = (),
) -> TrainResult:
    """Train ``config`` with BenchMARL into the run directory ``out`` (see the module
    docstring): BenchMARL's own ``Experiment.run()`` on the scenario's
    :class:`~ssa_marl.torchrl.tasks.SSATaskClass`, BenchMARL's progress bar (iterations).

    Args:
        config: the run's configuration.
        out: the run directory (made if missing).
        resume: continue the same run from its latest checkpoint up to ``config.timesteps``.
        command: the command line to record in ``train.yaml``.

    Returns:
        The :class:`~ssa_marl.experiments.training_runs.TrainResult` (``model`` is
        ``out/policy.safetensors``).

    Raises:
        TrainingError: ``out`` holds other files, another run, or an unfinished run without
            ``resume``.
        ScenarioError: the scenario or an override is invalid.
        TrainingInterrupted: Ctrl-C, after saving a checkpoint.

    Example:
        >>> import shutil, tempfile
        >>> config = BenchmarlConfig(
        ...     "action_masking_study_corrected", "mappo", timesteps=40, num_envs=2,
        ...     overrides={"targets.count": 4, "horizon_steps": 5},
        ...     hyper={"on_policy_collected_frames_per_batch": 20,
        ...            "on_policy_minibatch_size": 10, "on_policy_n_minibatch_iters": 1})
        >>> out = tempfile.mkdtemp()
        >>> result = train(config, out)
        >>> result.env_steps, result.model.name, [s for s, _ in checkpoints(result.out, ".pt")]
        (40, 'policy.safetensors', [20, 40])
        >>> shutil.rmtree(out)
    """
    out = Path(out)
    torch.set_num_threads(config.threads)
    scenario = load_scenario(config.scenario, dict(config.overrides) or None)
    identity = {"scenario": scenario.to_dict(), **config.identity()}
    checkpoint, old = prepare_run_dir(
        out, identity, resume, keys=BENCHMARL_IDENTITY_KEYS, suffix=CHECKPOINT_SUFFIX
    )
    if old is not None and old.get("status") == "finished" and not resume:
        return TrainResult(out, out / WEIGHTS_FILE, int(old["env_steps"]), 0.0, None, True)
    out.mkdir(parents=True, exist_ok=True)
    record = RunRecord.start(out, identity, timesteps=config.timesteps, source=config.scenario,
                             overrides=config.overrides, command=command,
                             packages=VERSIONED)  # fmt: skip
    save_record = record.save

    hyper = config.resolved_hyper
    batch = _frames_per_batch(hyper, config.on_policy)
    every = config.checkpoint_every or max(config.timesteps // 10, 1)
    iterations = math.ceil(config.timesteps / batch)
    run = {"max_n_frames": None, "max_n_iters": iterations,
           "checkpoint_interval": math.ceil(every / batch) * batch, "checkpoint_at_end": False,
           "restore_file": None if checkpoint is None else str(checkpoint)}  # fmt: skip
    start = checkpoints(out, CHECKPOINT_SUFFIX)[-1][0] if checkpoint is not None else 0
    progress = _Progress(out, start if checkpoint is not None else None)
    save_record(start)
    with tempfile.TemporaryDirectory(prefix="benchmarl-") as folder:
        seed = config.seed + start  # a resumed run: fresh episodes, not the first ones again
        experiment = build_experiment(scenario, config.algo, hyper, seed,
                                      folder=Path(folder), run=run, callbacks=[progress],
                                      experiment_class=_Run, out=out,
                                      on_save=save_record)  # fmt: skip
        t0 = time.perf_counter()
        try:
            if experiment.n_iters_performed < iterations:
                with quiet():
                    experiment.run()
            env_steps = experiment.total_frames
            found = checkpoints(out, CHECKPOINT_SUFFIX)
            if not found or found[-1][0] < env_steps:
                experiment.save_checkpoint()
            write_weights(experiment.policy.state_dict(), out / WEIGHTS_FILE)
        except KeyboardInterrupt:  # an iteration whose batch was collected counts as done
            experiment.n_iters_performed = experiment.total_frames // batch  # (the collector's)
            saved = experiment.save_checkpoint()
            save_record(experiment.total_frames, "interrupted")
            raise TrainingInterrupted(saved, experiment.total_frames) from None
        finally:
            experiment.finish()
            if progress.writer is not None:
                progress.writer.close()
    save_record(env_steps, "finished", wrote=[out / WEIGHTS_FILE])
    write_learning_curve(out)
    return TrainResult(out, out / WEIGHTS_FILE, env_steps, time.perf_counter() - t0, checkpoint)
