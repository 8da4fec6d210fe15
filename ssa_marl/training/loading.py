"""The files of a training directory and the models in them: finding a run's model and its
``train.yaml``, loading it safely, rebuilding it from its weights, writing its weights, and the
algorithm classes that train and load models.

``ssa-marl train ... --out DIR`` leaves ``DIR/model.zip``, ``DIR/train.yaml`` (the resolved
scenario, scheme, algorithm, hyper-parameters, seeds and versions), ``DIR/policy.safetensors``
and ``DIR/checkpoints/``. The weights (safetensors) are data: loading them runs no code, and the
network they go into is rebuilt from ``train.yaml``. A pickled SB3 ``.zip`` can run code when
loaded: it is loaded only when trusted (``trust=True``), and only where it has no weights beside
it. The policy of these models (``sb3:PATH``) is :class:`~ssa_marl.training.policy.SB3Policy`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ssa_marl.errors import PolicyError, SSAMarlError, exception_line
from ssa_marl.experiments.training_runs import (
    CHECKPOINT_DIR,
    TRAIN_RECORD_FILE,
    check_record,
    is_mapping_with,
    read_model_file,
    read_train_record,
    run_folder,
    unreadable,
    write_weights,
)
from ssa_marl.policies.registry import PICKLE_NOTE
from ssa_marl.training.config import ALGORITHMS
from ssa_marl.training.models import algorithm_class
from ssa_marl.types import SCHEMES

ZOO = Path(__file__).resolve().parent / "zoo"
"""The bundled trained models (``sb3:zoo/NAME``), package data."""
MODEL_FILE = "model.zip"
"""The final model of a training directory, as Stable-Baselines3 saves it (a pickle: for
resuming and for SB3 itself; ``sb3:`` loads it only when trusted)."""
WEIGHTS_FILE = "policy.safetensors"
"""The final policy's weights (safetensors: loading them runs no code), beside ``train.yaml``,
which rebuilds the network; what ``sb3:DIR`` loads. Each checkpoint ``step_<N>.zip`` has its
``step_<N>.safetensors``."""


@dataclass(frozen=True)
class TrainedRun:
    """A model file and the ``train.yaml`` of the run that produced it.

    Attributes:
        model_path: the model ``.zip`` (``model.zip`` or a checkpoint).
        config: the run's ``train.yaml`` as read (scenario, scheme, algorithm, network,
            hyper-parameters, ...).

    Example:
        >>> run = TrainedRun.from_path("zoo/encoding10_ts")
        >>> run.model_path.name, run.scheme, run.agent_id, run.config["algo"]
        ('policy.safetensors', 'decentralised', False, 'maskable_ppo')
    """

    model_path: Path
    config: dict[str, Any]

    @classmethod
    def from_path(cls, path: str | Path, trust: bool = False) -> TrainedRun:
        """Find the model and the ``train.yaml`` of a training run: its weights
        (``policy.safetensors``, or a checkpoint's ``step_<N>.safetensors``), or with ``trust``
        a pickled SB3 ``.zip`` that has none.

        Args:
            path: a training directory, a ``.safetensors`` or ``.zip`` inside one (the
                directory itself or its ``checkpoints/``), or ``zoo/NAME`` (a bundled model,
                found from any working directory).
            trust: allow loading a pickled ``.zip`` (it can run code) when there are no
                weights beside it.

        Returns:
            The run, ``train.yaml`` read (plain YAML, safely).

        Raises:
            PolicyError: ``path`` is missing, a directory without a model (an unfinished run),
                a pickle without ``trust``, has no ``train.yaml`` beside it, or its
                ``train.yaml`` is damaged
                (:func:`~ssa_marl.experiments.training_runs.read_train_record`) or is not the
                record of an ``ssa-marl train`` run.
        """
        path = Path(path)
        if not path.exists() and path.parts[:1] == ("zoo",) and (ZOO.parent / path).exists():
            path = ZOO.parent / path  # sb3:zoo/NAME: a bundled model, from anywhere
        if path.is_dir():
            model = path / WEIGHTS_FILE
            if not model.exists():
                model = path / MODEL_FILE
            if not model.exists():
                raise PolicyError(
                    f"sb3:{path}: no {WEIGHTS_FILE} (an unfinished run? give a checkpoint, e.g. "
                    f"sb3:{path / CHECKPOINT_DIR}/<file>.safetensors, or resume the training)"
                )
        elif path.suffix in (".zip", ".safetensors") and path.exists():
            weights = path.with_suffix(".safetensors")
            model = weights if weights.exists() else path
        else:
            raise PolicyError(
                f"sb3:{path}: not found (expected a training directory, a .safetensors or a .zip)"
            )
        if model.suffix == ".zip" and not trust:
            raise PolicyError(
                f"sb3:{path}: {model.name} has no weights file beside it; it is " + PICKLE_NOTE
            )
        config_path = run_folder(model) / TRAIN_RECORD_FILE
        if not config_path.exists():
            raise PolicyError(
                f"sb3:{path}: no {TRAIN_RECORD_FILE} beside the model; sb3: loads models trained "
                "by ssa-marl train (train.yaml holds the observation settings the model needs)"
            )
        config = read_train_record(config_path, f"sb3:{path}")
        check_record(config, config_path, f"sb3:{path}", {
            "scenario": is_mapping_with("observation"),
            "scheme": lambda v: v in SCHEMES,
            "algo": lambda v: v in ALGORITHMS,
            "hyper": lambda v: isinstance(v, dict),
        })  # fmt: skip
        return cls(model, config)

    @property
    def scheme(self) -> str:
        """The scheme the model was trained in: ``"centralised"`` or ``"decentralised"``."""
        return self.config["scheme"]

    @property
    def agent_id(self) -> bool:
        """Whether the model's inputs end with the one-hot sensor id (``--agent-id``)."""
        return bool(self.config.get("agent_id", False))


_MODELS: dict[tuple[str, int, int], Any] = {}


def load_model(run: TrainedRun, threads: int = 1):
    """Load the SB3 model of ``run`` on the CPU, once per process: later calls with the same
    file (path and modification time) return the same object. Weights (``.safetensors``) go
    into the network ``train.yaml`` describes, rebuilt (:func:`rebuild_model`); a ``.zip``
    (only with ``trust``, :meth:`TrainedRun.from_path`) is SB3's own ``load``.

    Args:
        run: the training run (:meth:`TrainedRun.from_path`).
        threads: torch threads to use from now on (``torch.set_num_threads``).

    Returns:
        The model, an instance of ``algorithm_class(run.config["algo"])``.

    Example:
        >>> run = TrainedRun.from_path("zoo/encoding10_ts")
        >>> model = load_model(run)
        >>> type(model).__name__, model is load_model(run)
        ('MaskablePPO', True)
    """
    import torch

    torch.set_num_threads(threads)
    stat = run.model_path.stat()
    key = (str(run.model_path.resolve()), stat.st_mtime_ns, stat.st_size)
    if key not in _MODELS:
        if run.model_path.suffix == ".safetensors":
            _MODELS[key] = rebuild_model(run.config, run.model_path)
        else:  # a trusted pickle (TrainedRun.from_path refuses one otherwise)
            what = f"sb3:{run_folder(run.model_path)}"
            read_model_file(run.model_path, what)  # checked; SB3 reads it again, by name
            try:
                model = algorithm_class(run.config["algo"]).load(run.model_path, device="cpu")
            except Exception as exc:  # whatever a damaged pickle raises: one line, not a trace
                raise unreadable(what, run.model_path, exc) from None
            _MODELS[key] = model
    return _MODELS[key]


def rebuild_model(config: dict[str, Any], weights: Path):
    """A run's model rebuilt from its ``train.yaml`` (scenario, scheme, algorithm, network,
    hyper-parameters) with the weights of a ``.safetensors`` file: nothing is unpickled.

    Args:
        config: the run's ``train.yaml``.
        weights: a file of :func:`save_weights`.

    Returns:
        The model (its policy has the weights; no optimiser state: for acting).

    Raises:
        PolicyError: the weights are damaged or do not fit the network ``train.yaml`` describes,
            or ``train.yaml`` describes none this version builds.

    Example:
        >>> run = TrainedRun.from_path("zoo/encoding10_ts")
        >>> model = rebuild_model(run.config, run.model_path)
        >>> type(model.policy).__name__
        'TargetScoringPolicy'
    """
    from safetensors.torch import load

    from ssa_marl.scenario import load_scenario
    from ssa_marl.training.config import TrainConfig
    from ssa_marl.training.models import build_model
    from ssa_marl.training.vec_env import make_vec_env

    what = f"sb3:{run_folder(weights)}"
    data, _ = read_model_file(weights, what)
    try:
        state = load(data)
    except Exception as exc:  # safetensors' errors of a damaged file: one line, not a trace
        raise unreadable(what, weights, exc) from None
    vec = None
    try:  # what train.yaml describes: a damaged (or hand-made) record fails here, not later
        scenario = load_scenario(config["scenario"])
        run = TrainConfig(scenario=scenario.name, scheme=config["scheme"], algo=config["algo"],
                          net=config.get("net", "mlp"), critic=config.get("critic", "local"),
                          agent_id=bool(config.get("agent_id", False)),
                          hyper=dict(config["hyper"]))  # fmt: skip
        vec = make_vec_env(
            scenario, scheme=run.scheme, num_envs=1, agent_id=run.agent_id, critic=run.critic
        )
        model = build_model(run, vec, 0, scenario)
        model.policy.load_state_dict(state)
    except RuntimeError as exc:  # torch's: the weights' names or shapes are not the network's
        raise PolicyError(
            f"{what}: the weights do not fit the network of {TRAIN_RECORD_FILE}: "
            f"{exception_line(exc, 300)}"
        ) from None
    except (SSAMarlError, KeyError, TypeError, ValueError) as exc:
        path = run_folder(weights) / TRAIN_RECORD_FILE
        raise PolicyError(
            f"{what}: {path} describes no model this version builds "
            f"({exception_line(exc)}); copy the run again or retrain it"
        ) from None
    finally:
        if vec is not None:
            vec.close()
    return model


def save_weights(model, path: Path) -> Path:
    """Write an SB3 model's policy weights as safetensors (atomically).

    Args:
        model: an SB3 model.
        path: the ``.safetensors`` file (replaced).

    Returns:
        ``path``.

    Example:
        >>> import tempfile
        >>> model = load_model(TrainedRun.from_path("zoo/encoding10_ts"))
        >>> path = save_weights(model, Path(tempfile.mkdtemp()) / "policy.safetensors")
        >>> rebuild_model(TrainedRun.from_path("zoo/encoding10_ts").config, path).policy is None
        False
    """
    return write_weights(model.policy.state_dict(), path)
