"""Policies trained by ``ssa-marl train --framework benchmarl`` as tasking policies
(``benchmarl:PATH``, the ``benchmarl`` extra).

``benchmarl:DIR`` rebuilds the run's BenchMARL policy from ``DIR/train.yaml`` (the resolved
scenario, algorithm and configurations: plain YAML) and loads ``DIR/policy.safetensors`` (weights
only: nothing in either file can run code). ``benchmarl:DIR/checkpoints/step_<N>.pt`` loads a
checkpoint instead, with ``torch.load(weights_only=True)`` (tensors and plain containers only).

The policy decides every sensor of a step, of every episode of a batch, in one forward pass
(:meth:`BenchmarlPolicy.act_each` in the decentralised scheme,
:meth:`BenchmarlPolicy.act_joint_each` in the centralised one): the sensors' actors are
decentralised in every BenchMARL algorithm, so it runs in both schemes. It observes with its
training run's observation settings, whatever the scenario's
(:attr:`~ssa_marl.policies.base.Policy.observation_settings`).
``deterministic=true`` (the default) takes the most probable (or, for QMIX, VDN and IQL, the
highest-valued) allowed action; ``deterministic=false`` samples the policy's masked distribution
with the policy's seeded generator (MAPPO, IPPO, MASAC, ISAC). The network is a fixed-size MLP:
a scenario of another number of targets or sensors is refused with the reason and the fix.
"""

from __future__ import annotations

import io
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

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
)
from ssa_marl.policies.base import Policy, masked_choice, observed_scenario
from ssa_marl.policies.registry import BENCHMARL_PREFIX
from ssa_marl.scenario import Observation
from ssa_marl.torchrl.env import GROUP
from ssa_marl.torchrl.train import (
    CHECKPOINT_SUFFIX,
    FRAMEWORK,
    WEIGHTS_FILE,
    build_experiment,
    quiet,
)

PREFIX = BENCHMARL_PREFIX
VALUE_BASED = ("qmix", "vdn", "iql")
"""Algorithms that learn action values, not a distribution to sample."""


@dataclass(frozen=True)
class BenchmarlRun:
    """A BenchMARL run directory's weights (or a checkpoint) and its ``train.yaml``.

    Attributes:
        weights_path: ``policy.safetensors`` or a checkpoint ``.pt``.
        config: the run's ``train.yaml`` as read.
    """

    weights_path: Path
    config: dict[str, Any]

    @classmethod
    def from_path(cls, path: str | Path) -> BenchmarlRun:
        """Find the weights and the ``train.yaml`` of a BenchMARL run.

        Args:
            path: a run directory (its ``policy.safetensors``) or a checkpoint ``.pt`` in its
                ``checkpoints/``.

        Returns:
            The run, ``train.yaml`` read (safely: plain YAML).

        Raises:
            PolicyError: ``path`` is missing, a directory without weights (an unfinished run),
                without ``train.yaml``, a run of another framework, or its ``train.yaml`` is
                damaged (:func:`~ssa_marl.experiments.training_runs.read_train_record`) or lacks
                what rebuilding the policy needs.
        """
        path = Path(path)
        if path.is_dir():
            weights, folder = path / WEIGHTS_FILE, path
            if not weights.exists():
                raise PolicyError(
                    f"{PREFIX}{path}: no {WEIGHTS_FILE} (an unfinished run? give a checkpoint, "
                    f"e.g. {PREFIX}{path / CHECKPOINT_DIR}/<file>{CHECKPOINT_SUFFIX}, or resume "
                    "the training)"
                )
        elif path.suffix == CHECKPOINT_SUFFIX and path.exists():
            weights, folder = path, path.parent.parent
        else:
            raise PolicyError(
                f"{PREFIX}{path}: not found (expected a run directory of ssa-marl train "
                f"--framework benchmarl, or a checkpoint {CHECKPOINT_SUFFIX})"
            )
        config_path = folder / TRAIN_RECORD_FILE
        if not config_path.exists():
            raise PolicyError(f"{PREFIX}{path}: no {TRAIN_RECORD_FILE} in {folder}")
        config = read_train_record(config_path, f"{PREFIX}{path}")
        if config.get("framework") != FRAMEWORK:
            raise PolicyError(
                f"{PREFIX}{path}: a run of {config.get('framework', 'sb3')}, not of BenchMARL "
                f"(use sb3:{folder})"
            )
        check_record(config, config_path, f"{PREFIX}{path}", {
            "scenario": is_mapping_with("observation", "sensors.sites"),
            "algo": lambda v: isinstance(v, str),
            "hyper": is_mapping_with("experiment"),
            "seed": lambda v: isinstance(v, int),
        })  # fmt: skip
        return cls(weights, config)


_MODULES: dict[tuple[str, int, int], Any] = {}


def _load_module(run: BenchmarlRun, threads: int = 1) -> Any:
    """The run's BenchMARL policy (a ``TensorDictSequential``: in ``("sensor", "observation")``
    and ``("sensor", "action_mask")``, out ``("sensor", "action")``) with its trained weights,
    on the CPU, once per process (the same file, path and modification time, gives the same
    module); a :class:`PolicyError` if the weights do not fit the network of ``train.yaml``."""
    torch.set_num_threads(threads)
    stat = run.weights_path.stat()
    key = (str(run.weights_path.resolve()), stat.st_mtime_ns, stat.st_size)
    if key in _MODULES:
        return _MODULES[key]
    what = f"{PREFIX}{run_folder(run.weights_path)}"
    data, _ = read_model_file(run.weights_path, what)
    try:  # tensors and plain containers only: nothing in either format runs code
        if run.weights_path.suffix == CHECKPOINT_SUFFIX:
            checkpoint = torch.load(io.BytesIO(data), map_location="cpu", weights_only=True)
        else:
            from safetensors.torch import load

            weights = load(data)
    except Exception as exc:  # whatever a damaged file raises: one line, not a trace
        raise unreadable(what, run.weights_path, exc) from None
    try:  # what train.yaml describes: a damaged (or hand-made) record fails here, not later
        hyper = {section: dict(values) for section, values in run.config["hyper"].items()}
        for kind in ("on_policy", "off_policy"):  # one copy: the network does not depend on it
            hyper["experiment"][f"{kind}_n_envs_per_worker"] = 1
            hyper["experiment"][f"{kind}_collected_frames_per_batch"] = 1
        with tempfile.TemporaryDirectory(prefix="benchmarl-") as folder:
            experiment = build_experiment(run.config["scenario"], run.config["algo"], hyper,
                                          int(run.config["seed"]), folder=Path(folder))  # fmt: skip
    except (SSAMarlError, KeyError, TypeError, ValueError, AttributeError) as exc:
        raise PolicyError(
            f"{what}: {TRAIN_RECORD_FILE} describes no policy this version builds "
            f"({exception_line(exc)}); copy the run again or retrain it"
        ) from None
    module = experiment.policy
    if run.weights_path.suffix == CHECKPOINT_SUFFIX:
        try:
            experiment.load_state_dict(checkpoint)
        except (RuntimeError, KeyError, TypeError, ValueError) as exc:
            raise PolicyError(
                f"{what}: the checkpoint does not fit the experiment of "
                f"{TRAIN_RECORD_FILE} ({exception_line(exc)})"
            ) from None
    else:
        state = module.state_dict()
        expected = {k for k, v in state.items() if isinstance(v, torch.Tensor)}
        if set(weights) != expected:
            raise PolicyError(
                f"{PREFIX}{run.weights_path}: the weights do not fit the network of "
                f"{TRAIN_RECORD_FILE} (missing {sorted(expected - set(weights))[:3]}, unexpected "
                f"{sorted(set(weights) - expected)[:3]})"
            )
        state.update(weights)
        try:
            module.load_state_dict(state)
        except RuntimeError as exc:  # torch's: a tensor's shape is not the network's
            raise PolicyError(
                f"{what}: the weights do not fit the network of {TRAIN_RECORD_FILE} "
                f"({exception_line(exc)})"
            ) from None
    module.eval()
    _MODULES[key] = module
    return module


class BenchmarlPolicy(Policy):
    """A policy trained by ``ssa-marl train --framework benchmarl`` as a tasking policy (the
    spec ``benchmarl:PATH``).

    Args:
        path: a run directory or a checkpoint ``.pt`` (:meth:`BenchmarlRun.from_path`).
        deterministic: the most probable (highest-valued) allowed action; ``False`` samples
            the masked distribution with the policy's generator (not for value-based
            algorithms).
        threads: torch threads (CPU).

    Raises:
        PolicyError: ``path`` is no BenchMARL run, ``deterministic`` is not a boolean, or
            ``deterministic=false`` with QMIX, VDN or IQL.

    Example:
        >>> import tempfile
        >>> import ssa_marl
        >>> from ssa_marl.torchrl.train import BenchmarlConfig, train
        >>> tiny = {"targets.count": 4, "horizon_steps": 5}
        >>> out = tempfile.mkdtemp()
        >>> _ = train(BenchmarlConfig("action_masking_study_corrected", "mappo", timesteps=20,
        ...     num_envs=2, overrides=tiny, hyper={"on_policy_collected_frames_per_batch": 20,
        ...     "on_policy_minibatch_size": 10, "on_policy_n_minibatch_iters": 1}), out)
        >>> policy = BenchmarlPolicy(out)
        >>> scenario = ssa_marl.load_scenario("action_masking_study_corrected", tiny)
        >>> policy.check(scenario, "centralised")
        >>> tasker = ssa_marl.CentralisedTasker(ssa_marl.parallel_env(scenario))
        >>> observations, infos = tasker.reset(seed=0)
        >>> actions = policy.act_joint(observations, infos["action_mask"].reshape(3, 5), infos)
        >>> bool(infos["action_mask"].reshape(3, 5)[[0, 1, 2], actions].all())
        True
    """

    name = "benchmarl"
    reads_catalogue = False  # its observations only

    def __init__(self, path: str, deterministic: bool = True, threads: int = 1) -> None:
        super().__init__()
        if not isinstance(deterministic, bool):
            raise PolicyError(
                f"{PREFIX}{path}: deterministic must be true or false, got {deterministic!r}"
            )
        self.path = path
        self.run = BenchmarlRun.from_path(path)
        self.algo = self.run.config["algo"]
        if not deterministic and self.algo in VALUE_BASED:
            raise PolicyError(
                f"{PREFIX}{path}: deterministic=false samples a policy's distribution; "
                f"{self.algo} learns action values (it acts greedily)"
            )
        self.deterministic = deterministic
        self.module = _load_module(self.run, threads)
        self.num_sensors = len(self.run.config["scenario"]["sensors"]["sites"])
        self.observation_settings = Observation.model_validate(
            self.run.config["scenario"]["observation"]
        )

    def check(self, scenario, scheme: str) -> None:
        """Refuse a scenario the network cannot run: another number of targets or sensors (the
        MLP's input and output sizes depend on them), or one its observation settings do not
        fit (:func:`~ssa_marl.policies.base.observed_scenario`).

        Args:
            scenario: the :class:`~ssa_marl.scenario.Scenario` to run.
            scheme: the scheme (both run: the actors are decentralised).

        Raises:
            PolicyError: the scenario does not match the training run; names both and the fix.
        """
        trained = self.run.config["scenario"]
        observed_scenario(self, scenario, f"{PREFIX}{self.path}")
        problems = []
        sizes = [(len(trained["sensors"]["sites"]), trained["targets"]["count"]),
                 (scenario.num_sensors, scenario.num_targets)]  # fmt: skip
        if sizes[0] != sizes[1]:
            (m, n), (m2, n2) = sizes
            problems.append(
                f"sizes: trained with N = {n} targets, M = {m} sensors (a fixed-size MLP), the "
                f"scenario has N = {n2}, M = {m2}"
                + (f" (run it with --set targets.count={n})" if m == m2 else "")
            )
        if problems:
            raise PolicyError(
                f"{PREFIX}{self.path} cannot run this scenario: " + "; ".join(problems)
            )

    def decide(self, observations: np.ndarray, masks: np.ndarray) -> np.ndarray:
        """Every sensor's action of one or more steps, in one forward pass.

        Args:
            observations: ``[B, M, D]`` every sensor's observation vector.
            masks: ``[B, M, N + 1]`` bool, the allowed actions.

        Returns:
            ``[B, M]`` int64 actions, each allowed by its mask.
        """
        return self._decide(observations, masks, self.rng)

    def _forward(self, observations: np.ndarray, masks: np.ndarray):
        """The module's output for ``[B, M, D]`` observations and ``[B, M, N + 1]`` masks."""
        from tensordict import TensorDict
        from torchrl.envs.utils import ExplorationType, set_exploration_type

        b, m = masks.shape[:2]
        group = TensorDict(
            {"observation": torch.from_numpy(np.ascontiguousarray(observations, np.float32)),
             "action_mask": torch.from_numpy(np.ascontiguousarray(masks, bool))},
            batch_size=(b, m),
        )  # fmt: skip
        td = TensorDict({GROUP: group}, batch_size=(b,))
        # quiet: torchrl's masked categorical warns of torch's deprecations
        with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC), quiet():
            return self.module(td)

    def _decide(self, observations: np.ndarray, masks: np.ndarray, rng) -> np.ndarray:
        """:meth:`decide`, sampling with ``rng`` (a generator, or one per row ``[B * M]``)."""
        out = self._forward(observations, masks)
        if self.deterministic:
            return out.get((GROUP, "action")).numpy().astype(np.int64)
        b, m = masks.shape[:2]
        logits = out.get((GROUP, "logits")).numpy().reshape(b * m, -1)
        return masked_choice(logits, masks.reshape(b * m, -1), False, rng).reshape(b, m)

    def act(self, observation: np.ndarray, mask: np.ndarray, info: dict[str, Any]) -> int:
        """One sensor's action (``info["sensor"]`` says which: its actor's row).

        Args:
            observation: ``[D]`` the sensor's observation vector.
            mask: ``[N + 1]`` bool.
            info: the agent's info (``"sensor"``).

        Returns:
            The action, an int in ``0..N``.
        """
        m, sensor = self.num_sensors, int(info.get("sensor", 0))
        out = self._forward(np.broadcast_to(observation, (1, m, len(observation))),
                            np.broadcast_to(mask, (1, m, len(mask))))  # fmt: skip
        if self.deterministic:
            return int(out.get((GROUP, "action"))[0, sensor])
        logits = out.get((GROUP, "logits"))[0, sensor].numpy()[None]
        return int(masked_choice(logits, np.asarray(mask, bool)[None], False, self.rng)[0])

    @classmethod
    def act_each(cls, policies, observations, masks, infos) -> np.ndarray:
        """The decisions of several instances at once: rows that are whole teams (sensors
        ``0..M-1`` of each episode in turn, as the episode runners give them) in one forward
        pass, each instance sampling with its own generator; other rows one :meth:`act` each.

        Args:
            policies: ``[B]`` instances of one spec.
            observations: ``[B, D]``.
            masks: ``[B, N + 1]`` bool.
            infos: ``[B]`` their infos (``"sensor"``).

        Returns:
            ``[B]`` int64 actions.
        """
        lead, m = policies[0], policies[0].num_sensors
        sensors = np.array([int(info.get("sensor", 0)) for info in infos])
        if len(sensors) % m or not (sensors == np.tile(np.arange(m), len(sensors) // m)).all():
            return super().act_each(policies, observations, masks, infos)
        teams = len(sensors) // m
        return lead._decide(np.asarray(observations).reshape(teams, m, -1),
                            np.asarray(masks, bool).reshape(teams, m, -1),
                            [p.rng for p in policies]).reshape(-1)  # fmt: skip

    @classmethod
    def act_joint_each(cls, policies, observations, masks, infos) -> np.ndarray:
        """The joint decisions of several instances (one per episode) in one forward pass over
        every ``info["agent_observations"]``.

        Args:
            policies: ``[B]`` instances of one spec.
            observations: ``[B, S]`` the tasker's observations (unused).
            masks: ``[B, M, N + 1]`` bool.
            infos: ``[B]`` the tasker's infos (``"agent_observations"`` ``[M, D]``).

        Returns:
            ``[B, M]`` int64 actions.
        """
        masks = np.asarray(masks, bool)
        rngs = [p.rng for p in policies for _ in range(masks.shape[1])]
        vectors = np.stack([np.asarray(info["agent_observations"]) for info in infos])
        return policies[0]._decide(vectors, masks, rngs)

    def act_joint(self, observations: Any, masks: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        """Every sensor's action in one forward pass.

        Args:
            observations: the tasker's observation (unused).
            masks: ``[M, N + 1]`` bool.
            info: the tasker's info (``"agent_observations"`` ``[M, D]``).

        Returns:
            ``[M]`` int64 actions.
        """
        return self.act_joint_each([self], np.asarray(observations)[None], masks[None], [info])[0]
