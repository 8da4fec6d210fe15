"""Trained Stable-Baselines3 models as tasking policies (``sb3:PATH``), and the layout of a
training directory.

``ssa-marl train ... --out DIR`` leaves ``DIR/model.zip``, ``DIR/train.yaml`` (the resolved
scenario, scheme, algorithm, hyper-parameters, seeds and versions) and ``DIR/checkpoints/``.
``sb3:DIR`` (or ``sb3:DIR/model.zip``, or a checkpoint ``.zip``) loads the model together with
``train.yaml``, so the policy knows the observation settings it was trained on:

* a model trained **decentralised** (one shared per-sensor policy) runs in both schemes; in the
  centralised one it decides every sensor from ``info["agent_observations"]``;
* a model trained **centralised** (the joint ``MultiDiscrete`` action) runs only centralised;
* a scenario whose observation settings or spaces differ from the training run's is refused
  with a :class:`~ssa_marl.errors.PolicyError` naming both; a ``target_scoring`` network
  runs at any catalogue size (only the observation settings, and the number of sensors where
  its inputs depend on it, must match).

Actions are chosen from the policy network's logits with the mask applied (masked logits set to
``-inf``): ``deterministic=true`` (the default) takes the most probable allowed action,
``false`` samples with the policy's seeded generator (``sb3:DIR?deterministic=false``). A model
trained without masks (plain PPO) is masked the same way at evaluation, unless ``masked=false``
(the dissertation's penalty policies act unmasked: their masked requests are then refused or,
with ``masks.enforce: false``, executed and penalised). A recurrent model
(``maskable_recurrent_ppo``) keeps its LSTM state across the steps of an episode (one state per
instance: per sensor in the decentralised scheme) and starts afresh at ``reset``. torch runs on
the CPU with ``threads`` threads (default 1).
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ssa_marl.policies.base import Policy, PolicyError, masked_choice

ZOO = Path(__file__).resolve().parent / "zoo"
"""The bundled trained models (``sb3:zoo/NAME``), package data."""
MODEL_FILE = "model.zip"
CONFIG_FILE = "train.yaml"
CHECKPOINT_DIR = "checkpoints"

ALGORITHMS = {
    "ppo": "stable_baselines3:PPO",
    "maskable_ppo": "sb3_contrib:MaskablePPO",
    "maskable_recurrent_ppo": "ssa_marl.training.recurrent:MaskableRecurrentPPO",
}
"""``ssa-marl train --algo`` names and the classes that implement (and load) them."""


def algorithm_class(name: str) -> type:
    """The SB3 class of an algorithm name of :data:`ALGORITHMS`."""
    if name not in ALGORITHMS:
        raise PolicyError(f"unknown algorithm {name!r}; allowed: {', '.join(ALGORITHMS)}")
    module, _, attr = ALGORITHMS[name].partition(":")
    return getattr(importlib.import_module(module), attr)


@dataclass(frozen=True)
class TrainedRun:
    """A model file and the ``train.yaml`` of the run that produced it."""

    model_path: Path
    config: dict[str, Any]

    @classmethod
    def from_path(cls, path: str | Path) -> TrainedRun:
        """``path``: a training directory (its ``model.zip``) or a ``.zip`` inside one (the
        directory itself or its ``checkpoints/``)."""
        path = Path(path)
        if not path.exists() and path.parts[:1] == ("zoo",) and (ZOO.parent / path).exists():
            path = ZOO.parent / path  # sb3:zoo/NAME: a bundled model, from anywhere
        if path.is_dir():
            model = path / MODEL_FILE
            if not model.exists():
                raise PolicyError(
                    f"sb3:{path}: no {MODEL_FILE} (an unfinished run? give a checkpoint, e.g. "
                    f"sb3:{path / CHECKPOINT_DIR}/<file>.zip, or resume the training)"
                )
        elif path.suffix == ".zip" and path.exists():
            model = path
        else:
            raise PolicyError(f"sb3:{path}: not found (expected a training directory or a .zip)")
        folder = model.parent
        if folder.name == CHECKPOINT_DIR and not (folder / CONFIG_FILE).exists():
            folder = folder.parent
        config_path = folder / CONFIG_FILE
        if not config_path.exists():
            raise PolicyError(
                f"sb3:{path}: no {CONFIG_FILE} beside the model; sb3: loads models trained by "
                "ssa-marl train (train.yaml holds the observation settings the model needs)"
            )
        return cls(model, yaml.safe_load(config_path.read_text()))

    @property
    def scheme(self) -> str:
        return self.config["scheme"]

    @property
    def agent_id(self) -> bool:
        return bool(self.config.get("agent_id", False))


_MODELS: dict[tuple[str, float], Any] = {}


def load_model(run: TrainedRun, threads: int = 1):
    """The SB3 model of ``run`` on the CPU, loaded once per process (cached by path and mtime)."""
    import torch

    torch.set_num_threads(threads)
    key = (str(run.model_path.resolve()), run.model_path.stat().st_mtime)
    if key not in _MODELS:
        _MODELS[key] = algorithm_class(run.config["algo"]).load(run.model_path, device="cpu")
    return _MODELS[key]


def recurrent_logits(policy, observations: np.ndarray, state):
    """``(logits [B, K], new state)`` of a recurrent SB3 policy; ``state`` ``None`` starts an
    episode (zero LSTM state)."""
    import torch

    obs, _ = policy.obs_to_tensor(observations)
    n = obs.shape[0]
    with torch.no_grad():
        if state is None:
            zeros = torch.zeros((policy.lstm_actor.num_layers, n, policy.lstm_actor.hidden_size))
            state = (zeros, zeros.clone())
        starts = torch.zeros(n)
        features = policy.extract_features(obs)
        features = features[0] if isinstance(features, tuple) else features
        latent, state = policy._process_sequence(features, state, starts, policy.lstm_actor)
        logits = policy.action_net(policy.mlp_extractor.forward_actor(latent))
    return logits.cpu().numpy(), state


def policy_logits(policy, observations: np.ndarray) -> np.ndarray:
    """Raw action logits ``[B, sum of action sizes]`` of an SB3 actor-critic policy."""
    import torch

    if hasattr(policy, "action_logits"):  # ours, at any catalogue size: no space check
        with torch.no_grad():
            return policy.action_logits(observations).cpu().numpy()
    with torch.no_grad():
        obs, _ = policy.obs_to_tensor(observations)
        features = policy.extract_features(obs)
        if isinstance(features, tuple):  # separate actor and critic feature extractors
            features = features[0]
        latent = policy.mlp_extractor.forward_actor(features)
        return policy.action_net(latent).cpu().numpy()


class SB3Policy(Policy):
    """A model trained by ``ssa-marl train`` (module docstring)."""

    name = "sb3"

    def __init__(
        self, path: str, deterministic: bool = True, masked: bool = True, threads: int = 1
    ) -> None:
        super().__init__()
        for name, value in (("deterministic", deterministic), ("masked", masked)):
            if not isinstance(value, bool):
                raise PolicyError(f"sb3:{path}: {name} must be true or false, got {value!r}")
        self.path = path
        self.deterministic = deterministic
        self.masked = masked
        self.run = TrainedRun.from_path(path)
        self.model = load_model(self.run, threads)
        self.recurrent = hasattr(self.model.policy, "lstm_actor")
        self._state = None  # LSTM state, kept across the steps of an episode

    def reset(self, seed=None) -> None:
        super().reset(seed)
        self._state = None

    @property
    def centralised_only(self) -> bool:
        return self.run.scheme == "centralised"

    @property
    def size_free(self) -> bool:
        """Whether the network runs at any catalogue size (``--net target_scoring``)."""
        return self.run.config.get("net", "mlp") == "target_scoring"

    # -- compatibility ------------------------------------------------------------------------

    def expected_spaces(self, scenario) -> tuple[tuple[int, ...], list[int]]:
        """(observation shape, action sizes) the model needs on ``scenario``."""
        from ssa_marl.envs.observations import ObservationBuilder

        n, m = scenario.num_targets, scenario.num_sensors
        builder = ObservationBuilder(scenario.observation, n, m)
        if self.run.scheme == "centralised":
            return (builder.state_size,), [n + 1] * m
        size = builder.agent_size + (m if self.run.agent_id else 0)
        if self.run.config.get("critic", "local") == "state":  # the state follows, for the critic
            size += builder.state_size
        return (size,), [n + 1]

    def model_spaces(self) -> tuple[tuple[int, ...], list[int]]:
        space = self.model.action_space
        sizes = [int(space.n)] if hasattr(space, "n") else [int(k) for k in space.nvec]
        return tuple(self.model.observation_space.shape), sizes

    def check(self, scenario, scheme: str) -> None:
        trained = self.run.config.get("scenario", {})
        trained_obs = trained.get("observation")
        given_obs = scenario.to_dict()["observation"]
        model_obs, model_actions = self.model_spaces()
        obs_shape, actions = self.expected_spaces(scenario)
        problems = []
        if trained_obs != given_obs:
            problems.append(
                f"observation settings: trained with {trained_obs}, the scenario has {given_obs}"
            )
        if self.size_free:  # the same weights score any number of targets
            trained_sensors = len(trained.get("sensors", {}).get("sites", []))
            needs_sensors = (
                self.run.scheme == "centralised"
                or self.run.agent_id
                or ((trained_obs or {}).get("share_other_sensors", False))
            )
            if needs_sensors and trained_sensors != scenario.num_sensors:
                problems.append(
                    f"sensors: trained with M = {trained_sensors}, the scenario has M = "
                    f"{scenario.num_sensors} (this model's inputs depend on M)"
                )
        elif (model_obs, model_actions) != (obs_shape, actions):
            t_sensors = len(trained.get("sensors", {}).get("sites", [])) or "?"
            t_targets = trained.get("targets", {}).get("count", "?")
            problems.append(
                f"spaces: the model takes observations {model_obs} and actions {model_actions} "
                f"(trained with N = {t_targets} targets, M = {t_sensors} sensors); the scenario "
                f"gives observations {obs_shape} and actions {actions} (N = "
                f"{scenario.num_targets}, M = {scenario.num_sensors})"
            )
        if problems:
            raise PolicyError(
                f"sb3:{self.path} (trained on {trained.get('name', '?')!r}, "
                f"{self.run.scheme}) does not match scenario {scenario.name!r}: "
                + "; ".join(problems)
            )

    # -- acting -------------------------------------------------------------------------------

    def _decentralised_actions(
        self, observations: np.ndarray, masks: np.ndarray, sensors: np.ndarray
    ) -> np.ndarray:
        """Actions of the agents ``sensors [B]`` from their vectors ``[B, D]``."""
        if self.run.agent_id:
            ids = np.eye(self.num_sensors, dtype=np.float32)[sensors]
            observations = np.concatenate([observations, ids], axis=1)
        masks = masks if self.masked else np.ones_like(masks)
        return masked_choice(self._logits(observations), masks, self.deterministic, self.rng)

    def _logits(self, observations: np.ndarray) -> np.ndarray:
        if not self.recurrent:
            return policy_logits(self.model.policy, observations)
        logits, self._state = recurrent_logits(self.model.policy, observations, self._state)
        return logits

    @property
    def num_sensors(self) -> int:
        return len(self.run.config["scenario"]["sensors"]["sites"])

    def act(self, observation, mask, info) -> int:
        if self.centralised_only:
            raise PolicyError(f"sb3:{self.path} was trained centralised: it has no act()")
        sensor = np.array([int(info.get("sensor", 0))])
        return int(
            self._decentralised_actions(np.asarray(observation)[None], mask[None], sensor)[0]
        )

    def act_joint(self, observations, masks: np.ndarray, info) -> np.ndarray:
        masks = np.asarray(masks, dtype=bool)
        if not self.centralised_only:
            agents = np.asarray(info["agent_observations"])
            return self._decentralised_actions(agents, masks, np.arange(len(masks)))
        logits = self._logits(np.asarray(observations)[None])
        masks = masks if self.masked else np.ones_like(masks)
        return masked_choice(logits.reshape(masks.shape), masks, self.deterministic, self.rng)
