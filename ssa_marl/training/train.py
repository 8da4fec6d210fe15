"""The training loop of ``ssa-marl train``: one run directory, checkpoints, resume, logs.

:func:`train` trains one :class:`~ssa_marl.training.config.TrainConfig` into ``DIR``:

* ``train.yaml``: the configuration (resolved scenario, scheme, algorithm, hyper-parameters,
  seeds), the command, package versions, ``status`` (``running`` | ``interrupted`` |
  ``finished``) and ``env_steps`` done;
* ``policy.safetensors``: the final policy's weights (``sb3:DIR`` in ``compare``: rebuilt from
  ``train.yaml``, nothing unpickled) and ``model.zip``, the model as SB3 saves it (a pickle;
  SB3's own ``load``);
* ``checkpoints/step_<env steps>.zip`` (for ``resume``: only its tensors are read, with
  ``weights_only=True``) and ``.safetensors`` (for ``sb3:``)
  every ``checkpoint_every`` environment steps, and one when training is interrupted (Ctrl-C);
* ``progress.csv`` (one row per policy update; ``time/env_steps`` is the x axis) and
  ``tensorboard/`` (the same values for TensorBoard);
* ``learning_curve.png`` (network return and final mean trace against environment steps).

``resume=True`` continues from the latest checkpoint of a run with the same configuration up
to ``timesteps``. Budgets count environment steps (world transitions) in both schemes; SB3's
own counter counts one per VecEnv entry, i.e. ``M`` per environment step when decentralised.
"""

from __future__ import annotations

import contextlib
import math
import signal
import threading
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import torch
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import KVWriter, Logger, TensorBoardOutputFormat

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
)
from ssa_marl.scenario import Scenario, load_scenario
from ssa_marl.training.config import TRAIN_IDENTITY_KEYS, TrainConfig, upgrade_keys
from ssa_marl.training.layouts import appends_state
from ssa_marl.training.loading import MODEL_FILE, WEIGHTS_FILE, save_weights
from ssa_marl.training.models import build_model
from ssa_marl.training.vec_env import make_vec_env

if not TYPE_CHECKING:  # the names of 0.5 that live elsewhere now (deprecated; not typed)
    __getattr__ = moved_names(__name__)

__all__ = [
    "VERSIONED",
    "ProgressCSV",
    "pretrain",
    "train",
]

VERSIONED = (
    "ssa-marl",
    "numpy",
    "scipy",
    "torch",
    "stable-baselines3",
    "sb3-contrib",
    "gymnasium",
    "pettingzoo",
)
"""The packages whose versions ``train.yaml`` records (with Python's)."""


# -- logging ------------------------------------------------------------------------------------


class ProgressCSV(KVWriter):
    """An SB3 logger output: ``progress.csv`` rewritten atomically at every update, one row per
    update (keys may appear later: the header grows; text and tensors are left out).

    Args:
        path: the CSV file.
        keep_until: resuming: keep the file's rows up to this many environment steps
            (``time/env_steps``; the rows after the checkpoint are dropped); ``None``: start
            empty.

    Example:
        >>> import tempfile
        >>> writer = ProgressCSV(Path(tempfile.mkdtemp()) / "progress.csv")
        >>> writer.write({"time/env_steps": 32, "rollout/ep_rew_mean": 1.5, "note": "x"}, {})
        >>> writer.path.read_text().splitlines()
        ['time/env_steps,rollout/ep_rew_mean', '32,1.5']
        >>> ProgressCSV(writer.path, keep_until=16).rows  # resumed at 16 steps
        []
    """

    def __init__(self, path: Path, keep_until: int | None = None) -> None:
        self.path = path
        self.rows = read_progress(path, keep_until)

    def write(self, key_values: dict[str, Any], key_excluded, step: int = 0) -> None:
        """Append one update's values (not text or tensors) and rewrite the file."""
        row = {k: v for k, v in key_values.items() if not isinstance(v, (str, torch.Tensor))}
        self.rows.append(row)
        write_rows_csv(self.rows, self.path)

    def close(self) -> None:
        """Nothing to close: every write leaves the file complete."""


@contextlib.contextmanager
def _interrupt_at_a_step(callback: _RunCallback):
    """While training: Ctrl-C (SIGINT) asks ``callback`` to stop at its next step, so that the
    interrupt is raised where the run can save itself, never inside a logger or a writer thread's
    lock (which could then hang the exit). A second Ctrl-C interrupts at once. Outside the main
    thread, signals are left alone."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def request_stop(signum, frame) -> None:
        if callback.interrupted:  # asked twice: now
            raise KeyboardInterrupt
        callback.interrupted = True

    previous = signal.signal(signal.SIGINT, request_stop)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


class _RunCallback(BaseCallback):
    """Environment-step accounting, the progress bar, checkpoints and episode statistics."""

    def __init__(self, out: Path, entries: int, every: int, total: int, progress: bool, on_save):
        super().__init__()
        self.out, self.entries, self.every, self.total = out, entries, every, total
        self.progress, self.on_save = progress, on_save
        self.bar = None
        self.next_save = 0
        self.interrupted = False  # set by Ctrl-C; acted on at the next step (a safe point)

    @property
    def env_steps(self) -> int:
        return self.num_timesteps // self.entries

    def _on_training_start(self) -> None:
        self.next_save = (self.env_steps // self.every + 1) * self.every
        if self.progress:
            from tqdm import tqdm

            self.bar = tqdm(
                total=self.total, initial=self.env_steps, unit="step", desc="train",
                dynamic_ncols=True,
            )  # fmt: skip

    def save_checkpoint(self) -> Path:
        path = self.out / CHECKPOINT_DIR / f"step_{self.env_steps:09d}.zip"
        path.parent.mkdir(exist_ok=True)
        self.model.save(path)  # for --resume; the weights for sb3: (no pickle)
        save_weights(self.model, path.with_suffix(".safetensors"))
        self.on_save(self.env_steps, wrote=[path, path.with_suffix(".safetensors")])
        return path

    def _on_step(self) -> bool:
        if self.interrupted:  # here, not wherever SIGINT happened to land (a logger's lock)
            raise KeyboardInterrupt
        if self.bar is not None:
            self.bar.update(self.env_steps - self.bar.n)
        if self.env_steps >= self.next_save:
            self.save_checkpoint()
            self.next_save += self.every
        return True

    def _on_rollout_end(self) -> None:
        self.logger.record("time/env_steps", self.env_steps)
        assert self.model.ep_info_buffer is not None  # made by learn()'s setup
        episodes = list(self.model.ep_info_buffer)
        for key in EPISODE_KEYS:  # means over SB3's buffer of the last 100 episodes
            values = [e[key] for e in episodes if key in e]
            if values:
                self.logger.record(f"rollout/ep_final_{key}", float(np.mean(values)))


# -- the run -----------------------------------------------------------------------------------


@contextlib.contextmanager
def _no_distribution_validation():
    """torch.distributions' argument checks off while training: SB3 builds its distributions
    from network logits, and the checks cost 20-45 % of a training step here
    (benchmarks/train_throughput.py)."""
    previous = torch.distributions.Distribution._validate_args
    torch.distributions.Distribution.set_default_validate_args(False)
    try:
        yield
    finally:
        torch.distributions.Distribution.set_default_validate_args(previous)


def pretrain(config: TrainConfig, model, scenario: Scenario, progress: bool = False) -> dict:
    """Clone the teacher ``config.pretrain``'s decisions into ``model`` before PPO (behaviour
    cloning, :mod:`ssa_marl.training.imitation`): ``config.pretrain_steps`` environment steps of
    demonstrations on episodes of their own (seeds from ``config.seed + 1000000``), fitted for
    ``config.pretrain_epochs`` passes in minibatches of the run's ``batch_size``.

    Args:
        config: the run's configuration, with a teacher (``pretrain``).
        model: the new ``MaskablePPO`` model (:func:`build_model`).
        scenario: the resolved scenario of the run.
        progress: show a progress bar over the demonstrations.

    Returns:
        The result of :func:`~ssa_marl.training.imitation.clone` (samples, agreement with the
        teacher, value error), recorded in ``train.yaml`` as ``pretrain_result``.

    Raises:
        TrainingError: the configuration has no teacher.

    Example:
        >>> from ssa_marl.training.vec_env import make_vec_env
        >>> config = TrainConfig("action_masking_study_corrected", "decentralised",
        ...                      overrides={"targets.count": 4, "horizon_steps": 5},
        ...                      hyper={"batch_size": 8, "net_arch": [8]}, pretrain="greedy",
        ...                      pretrain_steps=5, pretrain_epochs=1)
        >>> scenario = load_scenario(config.scenario, config.overrides)
        >>> model = build_model(config, make_vec_env(scenario, scheme="decentralised"), 0,
        ...                     scenario)
        >>> pretrain(config, model, scenario)["samples"]  # 5 steps x 3 agents
        15
    """
    from ssa_marl.training.imitation import clone, demonstrations, duplicate_fraction

    if config.pretrain is None:
        raise TrainingError("pretrain: the configuration names no teacher (--pretrain)")
    demos = demonstrations(
        scenario,
        config.pretrain,
        scheme=config.scheme,
        steps=config.pretrain_steps,
        gamma=config.resolved_hyper["gamma"],
        seed=config.seed + 1_000_000,  # episodes of their own, apart from PPO's
        agent_id=config.agent_id,
        with_state=appends_state(config.critic),
        progress=progress,
    )
    if config.net == "autoregressive" and (doubled := duplicate_fraction(demos.actions)) > 0:
        raise TrainingError(
            f"--pretrain {config.pretrain}: the teacher put two sensors on one target in "
            f"{doubled:.0%} of its steps, which --net autoregressive cannot do; clone a "
            "conflict-free teacher (assignment, coordinated_greedy)"
        )
    batch = config.resolved_hyper["batch_size"]
    return clone(model, demos, epochs=config.pretrain_epochs, batch_size=batch, seed=config.seed,
                 progress=progress)  # fmt: skip


def resume_from(model, checkpoint: Path, entries: int) -> None:
    """Put a checkpoint's state into a model built from the run's configuration: the weights
    and the optimiser's state, read with ``torch.load(weights_only=True)`` (SB3's
    ``load_from_zip_file(load_data=False)``), and the step counters from the checkpoint's name.
    The zip's cloudpickled ``data`` (spaces, schedules) is never unpickled: the configuration
    in ``train.yaml`` rebuilds all of it.

    Args:
        model: the new model of the run (:func:`build_model`).
        checkpoint: ``checkpoints/step_<env steps>.zip`` of the same run.
        entries: VecEnv entries per environment step (``M`` decentralised, else 1).

    Example:
        >>> import tempfile
        >>> from ssa_marl.training.vec_env import make_vec_env
        >>> config = TrainConfig("action_masking_study_corrected", "centralised",
        ...                      overrides={"targets.count": 4, "horizon_steps": 5},
        ...                      hyper={"net_arch": [8]})
        >>> scenario = load_scenario(config.scenario, config.overrides)
        >>> model = build_model(config, make_vec_env(scenario, scheme="centralised"), 0, scenario)
        >>> path = Path(tempfile.mkdtemp()) / "step_000000064.zip"
        >>> model.save(path)
        >>> again = build_model(config, make_vec_env(scenario, scheme="centralised"), 1, scenario)
        >>> resume_from(again, path, entries=1)
        >>> again.num_timesteps
        64
    """
    from stable_baselines3.common.save_util import load_from_zip_file

    what = f"--resume from {checkpoint.name}"
    read_model_file(checkpoint, what, TrainingError)  # checked; SB3 reads it again, by name
    try:
        _, params, _ = load_from_zip_file(checkpoint, device="cpu", load_data=False)
        model.set_parameters(params, exact_match=True, device="cpu")
    except Exception as exc:  # whatever a damaged checkpoint raises: one line, not a trace
        raise TrainingError(f"{what}: {checkpoint}: cannot be read ({exception_line(exc)}); "
                            "the checkpoint is damaged: delete it to resume from the one "
                            "before") from None  # fmt: skip
    model.num_timesteps = int(checkpoint.stem.removeprefix("step_")) * entries
    rollout = model.n_steps * model.n_envs
    model._n_updates = model.num_timesteps // rollout * model.n_epochs


def train(
    config: TrainConfig,
    out: str | Path,
    *,
    resume: bool = False,
    progress: bool = True,
    command: list[str] | tuple[str, ...] = (),
) -> TrainResult:
    """Train ``config`` into the run directory ``out``: ``train.yaml`` (configuration, command,
    versions, status, environment steps), ``model.zip``, ``checkpoints/step_<env steps>.zip``
    (every ``config.every()`` environment steps, at the end and on Ctrl-C),
    ``progress.csv``, ``tensorboard/`` and ``learning_curve.png``. The budget counts
    environment steps in both schemes; SB3 stops after the rollout that reaches it.

    Args:
        config: the run's configuration.
        out: the run directory (made if missing).
        resume: continue the same run from its latest checkpoint up to ``config.timesteps``
            (a larger budget extends a finished run).
        progress: show a progress bar.
        command: the command line to record in ``train.yaml``.

    Returns:
        The :class:`TrainResult`; ``already_finished`` when ``out`` holds the same finished run
        and ``resume`` is off (nothing is trained).

    Raises:
        TrainingError: ``out`` holds other files, another run, or an unfinished run without
            ``resume``.
        ScenarioError: the scenario or an override is invalid.
        TrainingInterrupted: Ctrl-C, after saving a checkpoint.

    Example:
        >>> import shutil, tempfile
        >>> config = TrainConfig("action_masking_study_corrected", "centralised", timesteps=32,
        ...                      overrides={"targets.count": 4, "horizon_steps": 5},
        ...                      checkpoint_every=32, hyper={"rollout_steps": 32,
        ...                      "batch_size": 32, "n_epochs": 1, "net_arch": [8]})
        >>> out = tempfile.mkdtemp()
        >>> result = train(config, out, progress=False)
        >>> result.env_steps, result.model.name, [steps for steps, _ in checkpoints(result.out)]
        (32, 'model.zip', [32])
        >>> train(config, out, progress=False).already_finished  # the same finished run
        True
        >>> shutil.rmtree(out)
    """
    out = Path(out)
    torch.set_num_threads(config.threads)
    scenario = load_scenario(config.scenario, config.overrides or None)
    identity = {"scenario": scenario.to_dict(), **config.identity()}
    checkpoint, old = prepare_run_dir(
        out, identity, resume, keys=TRAIN_IDENTITY_KEYS, upgrade=upgrade_keys
    )
    if old is not None and old.get("status") == "finished" and not resume:
        return TrainResult(out, out / MODEL_FILE, int(old["env_steps"]), 0.0, None, True)
    out.mkdir(parents=True, exist_ok=True)
    record = RunRecord.start(out, identity, timesteps=config.timesteps, source=config.scenario,
                             overrides=config.overrides, command=command,
                             packages=VERSIONED)  # fmt: skip
    save_record = record.save

    entries = scenario.num_sensors if config.scheme == "decentralised" else 1
    vec = make_vec_env(
        scenario,
        scheme=config.scheme,
        num_envs=config.num_envs,
        seed=config.seed,
        agent_id=config.agent_id,
        subprocess=config.subprocess,
        critic=config.critic,
        batched=config.batched,
    )
    model = build_model(config, vec, config.seed, scenario)
    wrote: list[Path] = []
    if checkpoint is not None:
        resume_from(model, checkpoint, entries)
        vec.seed(config.seed + model.num_timesteps)  # fresh episodes, not the first ones again
    elif config.pretrain is not None:  # kept as checkpoint 0: the clone before PPO
        record.data["pretrain_result"] = pretrain(config, model, scenario, progress)
        (out / CHECKPOINT_DIR).mkdir(exist_ok=True)
        wrote = [
            out / CHECKPOINT_DIR / f"step_{0:09d}{suffix}" for suffix in (".zip", ".safetensors")
        ]
        model.save(wrote[0])
        save_weights(model, wrote[1])
    start_steps = model.num_timesteps // entries
    save_record(start_steps, wrote=wrote)
    model.set_logger(
        Logger(
            str(out),
            [
                ProgressCSV(out / PROGRESS_FILE, start_steps if checkpoint else None),
                TensorBoardOutputFormat(str(out / TENSORBOARD_DIR)),
            ],
        )
    )
    # SB3 stops after the rollout that reaches the budget: the bar's total is where it stops.
    per_rollout = model.n_steps * vec.num_envs // entries  # environment steps
    planned = start_steps + math.ceil(max(config.timesteps - start_steps, 0) / per_rollout) * (
        per_rollout
    )
    callback = _RunCallback(out, entries, config.every(), planned, progress, save_record)
    t0 = time.perf_counter()
    try:
        if start_steps < config.timesteps:
            with _no_distribution_validation(), _interrupt_at_a_step(callback):
                # SB3 counts a resumed run's budget from its checkpoint: ask for what is left.
                done = model.num_timesteps if checkpoint is not None else 0
                model.learn(
                    total_timesteps=config.timesteps * entries - done,
                    callback=callback,
                    reset_num_timesteps=checkpoint is None,
                )
    except KeyboardInterrupt:
        callback.model = model
        saved = callback.save_checkpoint()
        save_record(callback.env_steps, "interrupted")
        raise TrainingInterrupted(saved, callback.env_steps) from None
    finally:
        if callback.bar is not None:
            callback.bar.close()
        vec.close()
    env_steps = model.num_timesteps // entries
    found = checkpoints(out)
    if not found or found[-1][0] < env_steps:  # --resume of a finished run starts here
        callback.save_checkpoint()
    model.save(out / MODEL_FILE)
    save_weights(model, out / WEIGHTS_FILE)
    save_record(env_steps, "finished", wrote=[out / MODEL_FILE, out / WEIGHTS_FILE])
    write_learning_curve(out)
    return TrainResult(out, out / MODEL_FILE, env_steps, time.perf_counter() - t0, checkpoint)
