"""RLlib checkpoints as tasking policies (``rllib:PATH``; the ``ray`` extra).

``PATH`` is a checkpoint written by :func:`ssa_marl.rllib.save_checkpoint` (an algorithm built
from :func:`ssa_marl.rllib.ppo_config`): the RL modules are loaded from
``PATH/learner_group/learner/rl_module`` and ``PATH/ssa_marl.yaml`` says the scenario, scheme
and policies they were trained with. As for ``sb3:``, a decentralised model (one shared module
or one per sensor) runs in both schemes, a centralised one in the centralised scheme only, and
a scenario of other sizes than the training run's is refused; the policy observes with the
training run's observation settings, whatever the scenario's.
Actions are the most probable allowed ones (``deterministic=true``, the default) or draws from
the masked softmax with the policy's seeded generator (``rllib:PATH?deterministic=false``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import ArrayLike

from ssa_marl.errors import PolicyError, exception_line
from ssa_marl.experiments.training_runs import check_record, is_mapping_with, unreadable
from ssa_marl.policies.base import Policy, masked_choice, observed_scenario
from ssa_marl.policies.registry import PICKLE_NOTE
from ssa_marl.scenario import Observation
from ssa_marl.types import SCHEMES, agent_name

MODULE_DIR = Path("learner_group") / "learner" / "rl_module"
"""Where a checkpoint of an RLlib algorithm keeps its RL modules."""
_MODULES: dict[tuple[str, float], Any] = {}


def _load_modules(path: Path) -> Any:
    """The checkpoint's ``MultiRLModule``, loaded once per process."""
    from ray.rllib.core.rl_module.rl_module import RLModule

    folder = path / MODULE_DIR
    key = (str(folder.resolve()), folder.stat().st_mtime)
    if key not in _MODULES:
        try:
            _MODULES[key] = RLModule.from_checkpoint(folder)
        except Exception as exc:  # whatever a damaged checkpoint raises: one line, not a trace
            raise PolicyError(f"rllib:{path}: {folder} cannot be loaded ({exception_line(exc)}); "
                              "the checkpoint is damaged: save it again") from None  # fmt: skip
    return _MODULES[key]


class RLlibPolicy(Policy):
    """A checkpoint of an algorithm of :func:`ssa_marl.rllib.ppo_config` as a tasking policy
    (the spec ``rllib:PATH``): its RL modules pick the most probable allowed action (or sample
    the masked softmax); a decentralised model (one shared module or one per sensor) runs in
    both schemes, a centralised one in the centralised scheme only.

    Args:
        path: the checkpoint directory (:func:`ssa_marl.rllib.save_checkpoint`).
        deterministic: take the most probable allowed action; ``False`` samples the masked
            softmax with the policy's seeded generator.
        threads: torch threads (CPU).
        trust: required: an RLlib checkpoint is a pickle (RLlib's ``RLModule.from_checkpoint``
            unpickles its classes), so it loads only when you trust where it came from.

    Raises:
        PolicyError: ``deterministic`` or ``trust`` is not a boolean, ``trust`` is not given,
            Ray is not installed, or ``path`` is no checkpoint of
            :func:`~ssa_marl.rllib.save_checkpoint`.

    Example:
        >>> import tempfile
        >>> import ssa_marl
        >>> from ssa_marl.rllib import RLlibParallelEnv, ppo_config, save_checkpoint
        >>> config = ppo_config("action_masking_study_corrected", overrides={"targets.count": 4})
        >>> class Untrained:  # stands in for config.build_algo(): saves untrained modules
        ...     def __init__(self):
        ...         self.config = config
        ...     def save_to_path(self, path):
        ...         env = RLlibParallelEnv(config.env_config)
        ...         config.get_multi_rl_module_spec(env=env).build().save_to_path(
        ...             Path(path) / MODULE_DIR)
        >>> path = save_checkpoint(Untrained(), Path(tempfile.mkdtemp()) / "ppo")
        >>> policy = RLlibPolicy(str(path), trust=True)  # our own checkpoint
        >>> policy.centralised_only, policy.meta["policies"]
        (False, 'shared')
        >>> scenario = ssa_marl.load_scenario("action_masking_study_corrected",
        ...                                   overrides={"targets.count": 4})
        >>> policy.check(scenario, "decentralised")
        >>> observations, infos = ssa_marl.parallel_env(scenario).reset(seed=0)
        >>> obs = observations["sensor_0"]
        >>> action = policy.act(obs["observation"], obs["action_mask"] > 0, infos["sensor_0"])
        >>> bool(obs["action_mask"][action])
        True
    """

    name = "rllib"
    reads_catalogue = False  # its observations only

    def __init__(
        self, path: str, deterministic: bool = True, threads: int = 1, trust: bool = False
    ) -> None:
        super().__init__()
        if not isinstance(deterministic, bool) or not isinstance(trust, bool):
            raise PolicyError(f"rllib:{path}: deterministic and trust must be true or false")
        if not trust:
            raise PolicyError(f"rllib:{path}: an RLlib checkpoint is {PICKLE_NOTE}")
        try:
            from ssa_marl.rllib import META_FILE
        except ImportError:
            raise PolicyError(f"rllib:{path}: needs Ray: pip install -e '.[ray]'") from None
        import torch

        torch.set_num_threads(threads)
        folder = Path(path)
        if not (folder / META_FILE).exists() or not (folder / MODULE_DIR).is_dir():
            raise PolicyError(
                f"rllib:{path}: not a checkpoint of ssa_marl.rllib.save_checkpoint (expected "
                f"{META_FILE} and {MODULE_DIR} in it)"
            )
        self.path, self.deterministic = path, deterministic
        meta = folder / META_FILE
        try:
            self.meta = yaml.safe_load(meta.read_bytes().decode("utf-8"))
        except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
            raise unreadable(f"rllib:{path}", meta, exc) from None
        check_record(self.meta, meta, f"rllib:{path}", {
            "scenario": is_mapping_with("observation", "sensors.sites", "targets"),
            "scheme": lambda v: v in SCHEMES,
            "policies": lambda v: isinstance(v, str),
        })  # fmt: skip
        try:
            self.observation_settings = Observation.model_validate(
                self.meta["scenario"]["observation"]
            )
        except ValueError as exc:  # pydantic's ValidationError
            raise PolicyError(f"rllib:{path}: {meta}: the observation settings are not valid "
                              f"({exception_line(exc)}); the file is damaged: save the "
                              "checkpoint again") from None  # fmt: skip
        self.modules = _load_modules(folder)

    @property
    def centralised_only(self) -> bool:  # type: ignore[override]  # Policy's is a class attribute
        """Whether the checkpoint was trained centralised (one module for the joint action)."""
        return self.meta["scheme"] == "centralised"

    def check(self, scenario, scheme: str) -> None:
        """Refuse a scenario whose catalogue size ``N`` or number of sensors ``M`` differ from
        the training run's, or that its observation settings do not fit.

        Args:
            scenario: the :class:`~ssa_marl.scenario.Scenario` to run.
            scheme: the scheme to run it in.

        Raises:
            PolicyError: the scenario does not match; names both.
        """
        trained = self.meta["scenario"]
        observed_scenario(self, scenario, f"rllib:{self.path}")
        problems = []
        sizes = (trained["targets"]["count"], len(trained["sensors"]["sites"]))
        if sizes != (scenario.num_targets, scenario.num_sensors):
            problems.append(
                f"sizes: trained with N = {sizes[0]}, M = {sizes[1]}; the scenario has N = "
                f"{scenario.num_targets}, M = {scenario.num_sensors}"
            )
        if problems:
            raise PolicyError(
                f"rllib:{self.path} (trained on {trained['name']!r}, {self.meta['scheme']}) "
                f"does not match scenario {scenario.name!r}: " + "; ".join(problems)
            )

    def _logits(self, module_id: str, observations: ArrayLike, masks: ArrayLike) -> np.ndarray:
        import torch
        from ray.rllib.core.columns import Columns

        from ssa_marl.rllib import MASK_KEY, OBS_KEY

        obs = {
            OBS_KEY: torch.as_tensor(np.asarray(observations, dtype=np.float32)),
            MASK_KEY: torch.as_tensor(np.asarray(masks, dtype=np.float32)),
        }
        with torch.no_grad():
            out = self.modules[module_id].forward_inference({Columns.OBS: obs})
        return out[Columns.ACTION_DIST_INPUTS].numpy()

    def _module_of(self, sensor: int) -> str:
        from ssa_marl.rllib import SHARED_POLICY

        return SHARED_POLICY if self.meta["policies"] == "shared" else agent_name(sensor)

    def act(self, observation, mask, info) -> int:
        """One sensor's action from its observation vector ``[D]`` and mask ``[N + 1]``
        (``info["sensor"]`` picks the module of ``per_agent`` policies); raises
        :class:`~ssa_marl.errors.PolicyError` for a checkpoint trained centralised."""
        if self.centralised_only:
            raise PolicyError(f"rllib:{self.path} was trained centralised: it has no act()")
        mask = np.asarray(mask, dtype=bool)[None]
        logits = self._logits(self._module_of(int(info.get("sensor", 0))), [observation], mask)
        return int(masked_choice(logits, mask, self.deterministic, self.rng)[0])

    def act_joint(self, observations, masks: np.ndarray, info) -> np.ndarray:
        """Every sensor's action ``[M]`` from the masks ``[M, N + 1]``: a centralised module
        reads the state ``observations``, decentralised ones each sensor's vector of
        ``info["agent_observations"]`` (a shared module in one batch)."""
        masks = np.asarray(masks, dtype=bool)  # [M, N + 1]
        if self.centralised_only:
            from ray.rllib.core.rl_module.rl_module import DEFAULT_MODULE_ID

            flat = masks.reshape(1, -1)
            logits = self._logits(DEFAULT_MODULE_ID, np.asarray(observations)[None], flat)
            return masked_choice(logits.reshape(masks.shape), masks, self.deterministic, self.rng)
        agents = np.asarray(info["agent_observations"])
        if self.meta["policies"] == "shared":  # one module: every sensor in one forward pass
            logits = self._logits(self._module_of(0), agents, masks)
        else:
            logits = np.concatenate(
                [self._logits(self._module_of(m), agents[m : m + 1], masks[m : m + 1])
                 for m in range(len(masks))]
            )  # fmt: skip
        return masked_choice(logits, masks, self.deterministic, self.rng)
