"""The training loop of ``ssa-marl train``: one run directory, checkpoints, resume, logs.

:func:`train` trains one :class:`~ssa_marl.training.config.TrainConfig` into ``DIR``:

* ``train.yaml``: the configuration (resolved scenario, scheme, algorithm, hyper-parameters,
  seeds), the command, package versions, ``status`` (``running`` | ``interrupted`` |
  ``finished``) and ``env_steps`` done;
* ``model.zip``: the final model (``sb3:DIR`` in ``compare``);
* ``checkpoints/step_<env steps>.zip`` every ``checkpoint_every`` environment steps, and one
  when training is interrupted (Ctrl-C);
* ``progress.csv`` (one row per policy update; ``time/env_steps`` is the x axis) and
  ``tensorboard/`` (the same values for TensorBoard);
* ``learning_curve.png`` (network return and final mean trace against environment steps).

``resume=True`` continues from the latest checkpoint of a run with the same configuration up
to ``timesteps``. Budgets count environment steps (world transitions) in both schemes; SB3's
own counter counts one per VecEnv entry, i.e. ``M`` per environment step when decentralised.
"""

from __future__ import annotations

import contextlib
import csv
import math
import os
import platform
import re
import time
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np
import torch
import yaml
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import KVWriter, Logger, TensorBoardOutputFormat

from ssa_marl.envs.observations import ObservationBuilder
from ssa_marl.scenario import Scenario, load_scenario
from ssa_marl.training.config import IDENTITY_KEYS, TrainConfig, TrainingError, upgrade_keys
from ssa_marl.training.policy import CHECKPOINT_DIR, CONFIG_FILE, MODEL_FILE, algorithm_class
from ssa_marl.training.vec_env import EPISODE_KEYS, make_vec_env

PROGRESS_FILE = "progress.csv"
CURVE_FILE = "learning_curve.png"
TENSORBOARD_DIR = "tensorboard"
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
_CHECKPOINT = re.compile(r"step_(\d+)\.zip")


class TrainingInterrupted(KeyboardInterrupt):
    """Ctrl-C during training; the model was saved as a checkpoint first."""

    def __init__(self, checkpoint: Path, env_steps: int):
        super().__init__(f"interrupted at {env_steps} environment steps; saved {checkpoint}")
        self.checkpoint = checkpoint
        self.env_steps = env_steps


@dataclass(frozen=True)
class TrainResult:
    out: Path
    model: Path
    env_steps: int  # done in total
    wall_time_s: float  # of this call
    resumed_from: Path | None  # the checkpoint this call continued
    already_finished: bool = False  # nothing to do: the same run had finished


# -- the run directory ------------------------------------------------------------------------


def versions() -> dict[str, str]:
    found = {"python": platform.python_version()}
    for name in VERSIONED:
        try:
            found[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            found[name] = "not installed"
    return found


def checkpoints(out: Path) -> list[tuple[int, Path]]:
    """``(env steps, path)`` of every checkpoint, oldest first."""
    found = []
    for path in (out / CHECKPOINT_DIR).glob("step_*.zip"):
        match = _CHECKPOINT.fullmatch(path.name)
        if match:
            found.append((int(match.group(1)), path))
    return sorted(found)


def _write_yaml(path: Path, data: dict) -> None:
    tmp = path.with_suffix(".yaml.tmp")
    tmp.write_text(yaml.safe_dump(data, sort_keys=False))
    os.replace(tmp, path)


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


def prepare_run_dir(out: Path, identity: dict, resume: bool) -> tuple[Path | None, dict | None]:
    """Check ``out`` against ``identity``; ``(checkpoint to resume from, old train.yaml)``."""
    config_path = out / CONFIG_FILE
    if not config_path.exists():
        if out.exists() and any(out.iterdir()):
            raise TrainingError(
                f"{out} exists and is not a training directory; choose another --out"
            )
        return None, None
    old = upgrade_keys(yaml.safe_load(config_path.read_text()) or {})
    recorded = {k: old[k] for k in IDENTITY_KEYS if k in old}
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
    found = checkpoints(out)
    return (found[-1][1] if found else None), old


# -- logging ------------------------------------------------------------------------------------


def write_rows_csv(rows: list[dict[str, Any]], path: Path) -> Path:
    """``rows`` as a CSV at ``path``, atomically; the header is every key, in order of first
    appearance (a row without a key leaves its cell empty)."""
    keys = list(dict.fromkeys(k for row in rows for k in row))
    tmp = path.with_suffix(".csv.tmp")
    with open(tmp, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=keys)
        writer.writeheader()
        writer.writerows(rows)
    os.replace(tmp, path)
    return path


class ProgressCSV(KVWriter):
    """``progress.csv`` rewritten atomically at every update (keys may appear later; a resumed
    run keeps the rows up to its checkpoint)."""

    def __init__(self, path: Path, keep_until: int | None = None) -> None:
        self.path = path
        self.rows: list[dict[str, Any]] = []
        if keep_until is not None and path.exists():
            with open(path, newline="") as handle:
                for row in csv.DictReader(handle):
                    if float(row.get("time/env_steps") or 0) <= keep_until:
                        self.rows.append(row)

    def write(self, key_values: dict[str, Any], key_excluded, step: int = 0) -> None:
        row = {k: v for k, v in key_values.items() if not isinstance(v, (str, torch.Tensor))}
        self.rows.append(row)
        write_rows_csv(self.rows, self.path)

    def close(self) -> None:
        pass


class _RunCallback(BaseCallback):
    """Environment-step accounting, the progress bar, checkpoints and episode statistics."""

    def __init__(self, out: Path, entries: int, every: int, total: int, progress: bool, on_save):
        super().__init__()
        self.out, self.entries, self.every, self.total = out, entries, every, total
        self.progress, self.on_save = progress, on_save
        self.bar = None
        self.next_save = 0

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
        self.model.save(path)
        self.on_save(self.env_steps)
        return path

    def _on_step(self) -> bool:
        if self.bar is not None:
            self.bar.update(self.env_steps - self.bar.n)
        if self.env_steps >= self.next_save:
            self.save_checkpoint()
            self.next_save += self.every
        return True

    def _on_rollout_end(self) -> None:
        self.logger.record("time/env_steps", self.env_steps)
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
    """Clone ``config.pretrain``'s decisions into ``model`` (behaviour cloning) before PPO."""
    from ssa_marl.training.imitation import clone, demonstrations

    demos = demonstrations(
        scenario,
        config.pretrain,
        scheme=config.scheme,
        steps=config.pretrain_steps,
        gamma=config.resolved_hyper["gamma"],
        seed=config.seed + 1_000_000,  # episodes of their own, apart from PPO's
        agent_id=config.agent_id,
        with_state=config.critic == "state",
        progress=progress,
    )
    batch = config.resolved_hyper["batch_size"]
    return clone(model, demos, epochs=config.pretrain_epochs, batch_size=batch, seed=config.seed)


def build_model(config: TrainConfig, vec, seed: int, scenario: Scenario):
    """A new model of ``config`` on ``vec`` with the resolved hyper-parameters."""
    hyper = dict(config.resolved_hyper)
    activation = {"tanh": torch.nn.Tanh, "relu": torch.nn.ReLU}[hyper.pop("activation")]
    policy_kwargs = {"net_arch": hyper.pop("net_arch"), "activation_fn": activation}
    hyper.pop("rollout_steps")
    hyper["n_steps"] = config.n_steps()
    policy: str | type = "MlpPolicy"
    masked = config.algo != "ppo"
    if "lstm_hidden_size" in hyper:  # the recurrent algorithm: FC -> LSTM -> mask (Fig. 5.2)
        from ssa_marl.training.recurrent import FCFeatures

        policy = "MlpLstmPolicy"
        policy_kwargs = {
            "features_extractor_class": FCFeatures,
            "features_extractor_kwargs": {"layers": policy_kwargs["net_arch"],
                                          "activation": activation},
            "net_arch": [],
            "lstm_hidden_size": hyper.pop("lstm_hidden_size"),
        }  # fmt: skip
    elif config.net == "target_scoring":
        from ssa_marl.training import networks

        policy = networks.TargetScoringPolicy if masked else networks.TargetScoringPPOPolicy
        view = "state" if config.scheme == "centralised" else "agent"
        policy_kwargs["layout"] = networks.layout_spec(
            scenario.observation, scenario.num_sensors, view, config.agent_id, config.critic
        )
    elif config.critic == "state":
        from ssa_marl.training import networks

        policy = networks.StateCriticPolicy if masked else networks.StateCriticPPOPolicy
        state_size = ObservationBuilder(
            scenario.observation, scenario.num_targets, scenario.num_sensors
        ).state_size
        policy_kwargs["actor_size"] = vec.observation_space.shape[0] - state_size
    return algorithm_class(config.algo)(
        policy, vec, policy_kwargs=policy_kwargs, seed=seed, device="cpu", verbose=0, **hyper
    )


def train(
    config: TrainConfig,
    out: str | Path,
    *,
    resume: bool = False,
    progress: bool = True,
    command: list[str] | tuple[str, ...] = (),
) -> TrainResult:
    """Train ``config`` into ``out`` (module docstring); :class:`TrainingError` on bad input,
    :class:`TrainingInterrupted` after saving a checkpoint on Ctrl-C."""
    out = Path(out)
    torch.set_num_threads(config.threads)
    scenario = load_scenario(config.scenario, config.overrides or None)
    identity = {"scenario": scenario.to_dict(), **config.identity()}
    checkpoint, old = prepare_run_dir(out, identity, resume)
    if old is not None and old.get("status") == "finished" and not resume:
        return TrainResult(out, out / MODEL_FILE, int(old["env_steps"]), 0.0, None, True)
    out.mkdir(parents=True, exist_ok=True)
    record = {
        **identity,
        "timesteps": config.timesteps,
        "scenario_source": config.scenario,
        "overrides": dict(config.overrides),
        "command": list(command),
        "versions": versions(),
        "status": "running",
        "env_steps": 0,
    }

    def save_record(env_steps: int, status: str = "running") -> None:
        record.update(env_steps=int(env_steps), status=status)
        _write_yaml(out / CONFIG_FILE, record)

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
    if checkpoint is not None:
        model = algorithm_class(config.algo).load(checkpoint, env=vec, device="cpu")
        vec.seed(config.seed + model.num_timesteps)  # fresh episodes, not the first ones again
    else:
        model = build_model(config, vec, config.seed, scenario)
        if config.pretrain is not None:  # kept as checkpoint 0: the clone before PPO
            record["pretrain_result"] = pretrain(config, model, scenario, progress)
            (out / CHECKPOINT_DIR).mkdir(exist_ok=True)
            model.save(out / CHECKPOINT_DIR / f"step_{0:09d}.zip")
    start_steps = model.num_timesteps // entries
    save_record(start_steps)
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
            with _no_distribution_validation():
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
    save_record(env_steps, "finished")
    write_learning_curve(out)
    return TrainResult(out, out / MODEL_FILE, env_steps, time.perf_counter() - t0, checkpoint)


def write_learning_curve(out: Path) -> Path | None:
    """``learning_curve.png`` from ``progress.csv`` (skipped without matplotlib or rows)."""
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
