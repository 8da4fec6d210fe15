"""RLlib as a client (the ``ray`` extra): environments, an action-masking RL module, PPO configs.

::

    from ssa_marl.rllib import ppo_config, save_checkpoint

    config = ppo_config("action_masking_study_corrected", scheme="decentralised",
                        policies="shared", overrides={"targets.count": 20})
    algo = config.build_algo()
    for _ in range(10):
        result = algo.train()   # result["env_runners"]["invalid_actions"] == 0
    save_checkpoint(algo, "runs/rllib_ppo")  # then: compare --policies rllib:runs/rllib_ppo

Environments (registered with Ray's registry under :data:`ENV_DECENTRALISED` and
:data:`ENV_CENTRALISED`, built from ``env_config = {"scenario": mapping}``):

* :class:`RLlibParallelEnv`, a ``MultiAgentEnv`` over :class:`~ssa_marl.SSAParallelEnv`: one
  agent per sensor, ``Discrete(N + 1)`` actions;
* :class:`RLlibTaskerEnv`, a ``gymnasium.Env`` over the
  :class:`~ssa_marl.envs.tasker.CentralisedTasker`: one ``MultiDiscrete([N + 1] * M)`` action.

Their observations are ``Dict({"action_mask": Box(0, 1, float32), "observations": Box})``: the
key RLlib's action-masking example module expects (PettingZoo's is ``observation``), so
RLlib's own ``ActionMaskingTorchRLModule`` runs on them too. Infos are kept small
(``invalid_action`` per agent, ``invalid_actions`` for the tasker: RLlib stores infos in its
episodes); :class:`InvalidActionCounter` sums them into the results as ``invalid_actions``.

:class:`MaskedPPOTorchRLModule` is RLlib's default PPO torch module fed the ``observations``
alone, with ``log(mask)`` added to its logits (masked logits at the most negative float), so
masked actions are never sampled (for ``MultiDiscrete`` the flat mask lines up with the
concatenated logits of the sensors). :func:`ppo_config` builds a new-API-stack ``PPOConfig``
with it: ``policies="shared"`` (one module for every sensor) or ``"per_agent"`` (one per
sensor) in the decentralised scheme, one module in the centralised scheme. Defaults: the
environment's pre-check on (it samples unmasked actions: the default ``on_invalid_action:
null`` counts them instead of raising), no remote env runners (pass ``num_env_runners`` to
:meth:`PPOConfig.env_runners` to scale out), our SB3 defaults for learning rate, network and
discount (``docs/training.md``).

:func:`save_checkpoint` saves an algorithm and writes ``ssa_marl.yaml`` (scenario, scheme,
policies) beside it; the policy spec ``rllib:PATH`` (:mod:`ssa_marl.rllib.policy`) evaluates it in
``ssa-marl compare`` and ``run``.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
import yaml
from ray.rllib.algorithms.ppo import PPOConfig
from ray.rllib.algorithms.ppo.torch.default_ppo_torch_rl_module import DefaultPPOTorchRLModule
from ray.rllib.callbacks.callbacks import RLlibCallback
from ray.rllib.core.columns import Columns
from ray.rllib.core.rl_module.multi_rl_module import MultiRLModuleSpec
from ray.rllib.core.rl_module.rl_module import RLModuleSpec
from ray.rllib.env.multi_agent_env import MultiAgentEnv
from ray.rllib.utils.torch_utils import FLOAT_MIN
from ray.rllib.utils.typing import AgentID
from ray.tune.registry import register_env

from ssa_marl.envs.arguments import DEFAULT_SCENARIO
from ssa_marl.envs.parallel import SSAParallelEnv
from ssa_marl.envs.tasker import CentralisedTasker
from ssa_marl.scenario import Scenario, load_scenario
from ssa_marl.types import agent_names, check_scheme

ENV_DECENTRALISED = "ssa_marl/RLlibParallel-v0"
"""The registered name of :class:`RLlibParallelEnv` (the decentralised scheme)."""
ENV_CENTRALISED = "ssa_marl/RLlibTasker-v0"
"""The registered name of :class:`RLlibTaskerEnv` (the centralised scheme)."""
OBS_KEY = "observations"  # RLlib's action-masking convention
"""The key of the observation vector in the environments' ``Dict`` observations."""
MASK_KEY = "action_mask"
"""The key of the action mask (float32, 1 where allowed) in the ``Dict`` observations."""
POLICY_MODES = ("shared", "per_agent")
"""``ppo_config(policies=...)``: one module for every sensor, or one per sensor."""
SHARED_POLICY = "shared"
"""The module id of the shared policy (``policies="shared"``)."""
META_FILE = "ssa_marl.yaml"
"""Beside a checkpoint: the scenario mapping, scheme and policies it was trained with."""


def _masked_space(observation: gymnasium.spaces.Space, mask_size: int) -> gymnasium.spaces.Dict:
    mask = gymnasium.spaces.Box(0.0, 1.0, (mask_size,), np.float32)
    return gymnasium.spaces.Dict({MASK_KEY: mask, OBS_KEY: observation})


def _masked(observation: np.ndarray, mask: np.ndarray) -> dict[str, np.ndarray]:
    return {MASK_KEY: mask.astype(np.float32), OBS_KEY: observation}


def _scenario(config: Mapping[str, Any] | None) -> Scenario:
    config = config or {}
    return load_scenario(config.get("scenario", DEFAULT_SCENARIO), config.get("overrides") or None)


class RLlibParallelEnv(MultiAgentEnv):
    """The parallel env for RLlib: a ``MultiAgentEnv`` over
    :class:`~ssa_marl.SSAParallelEnv`, one agent per sensor (``sensor_0``, ...), actions
    ``Discrete(N + 1)``, observations ``Dict({"action_mask": [N + 1], "observations": [D]})``
    (RLlib's action-masking layout), each agent's own reward, ``"__all__"`` in the
    terminations and truncations, and infos with ``invalid_action`` alone.

    Args:
        config: RLlib's ``env_config``: ``{"scenario": a bundled name, path, mapping or
            Scenario, "overrides": {dotted key: value}}``; ``None`` or no ``scenario``: the
            corrected action masking study.

    Raises:
        ScenarioError: the scenario or an override is invalid.

    Example:
        >>> env = RLlibParallelEnv({"scenario": "action_masking_study_corrected",
        ...                         "overrides": {"targets.count": 4, "horizon_steps": 5}})
        >>> observations, infos = env.reset(seed=0)
        >>> observations["sensor_0"]["action_mask"].shape, infos["sensor_0"]
        ((5,), {'invalid_action': False})
        >>> observations, rewards, terminateds, truncateds, infos = env.step(
        ...     {agent: 0 for agent in env.agents})
        >>> sorted(rewards), terminateds["__all__"]
        (['sensor_0', 'sensor_1', 'sensor_2'], False)
    """

    def __init__(self, config: Mapping[str, Any] | None = None) -> None:
        super().__init__()
        self.env = SSAParallelEnv(_scenario(config))
        self.possible_agents = list(self.env.possible_agents)
        self.agents = list(self.possible_agents)
        names = self.env.possible_agents  # the same names, as str
        space = _masked_space(
            self.env.observation_space(names[0])["observation"], self.env.num_targets + 1
        )
        self.observation_spaces = {agent: space for agent in self.possible_agents}
        self.action_spaces = {agent: self.env.action_space(agent) for agent in names}

    def _convert(self, observations: dict, infos: dict) -> tuple[dict, dict]:
        obs = {a: _masked(o["observation"], o["action_mask"]) for a, o in observations.items()}
        small = {
            a: {"invalid_action": bool(i.get("invalid_action", False))} for a, i in infos.items()
        }
        return obs, small

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start an episode.

        Args:
            seed: the episode's seed (``None``: go on from the env's generator).
            options: the parallel env's reset options.

        Returns:
            ``(observations, infos)`` per agent.
        """
        observations, infos = self.env.reset(seed=seed, options=options)
        self.agents = list(self.env.agents)
        return self._convert(observations, infos)

    def step(self, action_dict: Mapping[AgentID, Any]):
        """One world step with every live agent's action.

        Args:
            action_dict: each agent's action (0 the null action, ``n + 1`` target ``n``).

        Returns:
            ``(observations, rewards, terminateds, truncateds, infos)`` per agent, the flags
            with ``"__all__"``.
        """
        actions = {str(agent): int(action) for agent, action in action_dict.items()}
        observations, rewards, terminations, truncations, infos = self.env.step(actions)
        obs, small = self._convert(observations, infos)
        terminations = {**terminations, "__all__": all(terminations.values())}
        truncations = {**truncations, "__all__": all(truncations.values())}
        self.agents = list(self.env.agents)
        return obs, rewards, terminations, truncations, small

    def close(self) -> None:
        """Close the parallel env (and its window)."""
        self.env.close()


class RLlibTaskerEnv(gymnasium.Env):
    """The centralised tasker for RLlib: a ``gymnasium.Env`` over the
    :class:`~ssa_marl.envs.tasker.CentralisedTasker`, one ``MultiDiscrete([N + 1] * M)`` action,
    observations ``Dict({"action_mask": [M (N + 1)], "observations": [G]})`` (the flat mask,
    sensor 0's actions first, and the global state), the network reward, and infos with
    ``invalid_actions`` (the step's masked requests) alone.

    Args:
        config: RLlib's ``env_config``, as :class:`RLlibParallelEnv`'s.

    Raises:
        ScenarioError: the scenario or an override is invalid.

    Example:
        >>> env = RLlibTaskerEnv({"scenario": "action_masking_study_corrected",
        ...                       "overrides": {"targets.count": 4, "horizon_steps": 5}})
        >>> observation, info = env.reset(seed=0)
        >>> observation["action_mask"].shape, observation["observations"].shape, info
        ((15,), (36,), {'invalid_actions': 0})
        >>> env.action_space
        MultiDiscrete([5 5 5])
    """

    def __init__(self, config: Mapping[str, Any] | None = None) -> None:
        penv = SSAParallelEnv(_scenario(config))
        self.tasker = CentralisedTasker(penv)
        self.action_space = self.tasker.action_space
        n, m = penv.num_targets, penv.num_sensors
        self.observation_space = _masked_space(self.tasker.observation_space, m * (n + 1))

    def _convert(self, observation: np.ndarray, info: dict) -> tuple[dict, dict]:
        invalid = int(np.sum(info["invalid_action"]))  # [M] flags of the last step
        return _masked(observation, self.tasker.action_masks()), {"invalid_actions": invalid}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start an episode.

        Args:
            seed: the episode's seed (``None``: go on from the tasker's generator).
            options: the tasker's reset options.

        Returns:
            ``(observation, info)``.
        """
        super().reset(seed=seed)
        return self._convert(*self.tasker.reset(seed=seed, options=options))

    def step(self, action):
        """One world step with the joint action ``[M]``.

        Args:
            action: sensor ``m``'s action at ``m``.

        Returns:
            ``(observation, network reward, terminated, truncated, info)``.
        """
        observation, reward, terminated, truncated, info = self.tasker.step(np.asarray(action))
        obs, small = self._convert(observation, info)
        return obs, reward, terminated, truncated, small

    def close(self) -> None:
        """Close the tasker (and its window)."""
        self.tasker.close()


def register_envs() -> None:
    """Register both environments with Ray's registry, under :data:`ENV_DECENTRALISED` and
    :data:`ENV_CENTRALISED`; :func:`ppo_config` calls it. Every call registers again: the
    registry lives in the running Ray cluster, so a cluster started after ``ray.shutdown()``
    has none of an earlier one's names.

    Example:
        >>> register_envs()  # idempotent; RLlib then finds the envs by these names
        >>> ENV_DECENTRALISED, ENV_CENTRALISED
        ('ssa_marl/RLlibParallel-v0', 'ssa_marl/RLlibTasker-v0')
    """
    register_env(ENV_DECENTRALISED, RLlibParallelEnv)
    register_env(ENV_CENTRALISED, RLlibTaskerEnv)


class InvalidActionCounter(RLlibCallback):
    """Logs ``invalid_actions`` (masked actions requested, summed over each episode's steps and
    agents) into the env runners' results: 0 when the masks are obeyed. :func:`ppo_config`
    installs it.

    Example:
        >>> class Episode:  # what the callback reads of RLlib's episodes
        ...     custom_data = {}
        ...     def get_infos(self, index):
        ...         return {"sensor_0": {"invalid_action": True}, "sensor_1": {}}
        >>> episode = Episode()
        >>> InvalidActionCounter().on_episode_step(episode=episode)
        >>> episode.custom_data
        {'invalid_actions': 1}
    """

    def on_episode_step(self, *, episode: Any, **kwargs: Any) -> None:
        """Add the step's masked requests (the tasker's count, or the agents' flags) to the
        episode's ``custom_data["invalid_actions"]``."""
        infos = episode.get_infos(-1)
        if "invalid_actions" in infos:  # the tasker: one count for every sensor
            count = int(infos["invalid_actions"])
        else:  # the parallel env: the agents that stepped, one flag each
            count = sum(int(info.get("invalid_action", False)) for info in infos.values())
        data = episode.custom_data
        data["invalid_actions"] = data.get("invalid_actions", 0) + count

    def on_episode_end(self, *, episode: Any, metrics_logger: Any = None, **kwargs: Any) -> None:
        """Log the episode's total as ``invalid_actions`` (summed over the episodes)."""
        if metrics_logger is not None:
            total = episode.custom_data.get("invalid_actions", 0)
            metrics_logger.log_value("invalid_actions", total, reduce="sum")


class MaskedPPOTorchRLModule(DefaultPPOTorchRLModule):
    """RLlib's default PPO torch module fed the ``observations`` alone, with ``log(mask)``
    added to its logits (clamped at the most negative float), so masked actions are never
    sampled; the value function reads the ``observations`` too.

    Args:
        observation_space: the ``Dict({"action_mask", "observations"})`` space of this
            package's environments (the networks are built for its ``observations``).
        **kwargs: ``DefaultPPOTorchRLModule``'s keywords: ``action_space``, ``model_config``
            (e.g. ``fcnet_hiddens``, ``fcnet_activation``), ``inference_only``, ...

    Raises:
        ValueError: another observation space.

    Example:
        >>> import torch
        >>> from ray.rllib.core.columns import Columns
        >>> env = RLlibParallelEnv({"overrides": {"targets.count": 4}})
        >>> module = MaskedPPOTorchRLModule(observation_space=env.observation_spaces["sensor_0"],
        ...                                 action_space=env.action_spaces["sensor_0"],
        ...                                 model_config={"fcnet_hiddens": [8]})
        >>> mask = torch.tensor([[1.0, 0.0, 0.0, 1.0, 0.0]])
        >>> out = module.forward_inference({Columns.OBS: {MASK_KEY: mask,
        ...                                               OBS_KEY: torch.zeros(1, 28)}})
        >>> (out[Columns.ACTION_DIST_INPUTS] < -1e30).tolist()  # the masked actions' logits
        [[False, True, True, False, True]]
    """

    def __init__(self, *, observation_space: gymnasium.spaces.Space | None = None, **kwargs):
        if not isinstance(observation_space, gymnasium.spaces.Dict) or set(
            observation_space.spaces
        ) != {MASK_KEY, OBS_KEY}:
            raise ValueError(
                f"MaskedPPOTorchRLModule needs a Dict({MASK_KEY!r}, {OBS_KEY!r}) observation "
                f"space (ssa_marl.rllib's environments), got {observation_space}"
            )
        self._space_with_mask = observation_space
        super().__init__(observation_space=observation_space[OBS_KEY], **kwargs)

    def setup(self) -> None:
        """Build the default PPO networks for the ``observations`` space, then restore the
        ``Dict`` space with the mask as the module's own."""
        super().setup()  # the networks see the observations only
        self.observation_space = self._space_with_mask

    @staticmethod
    def _split(batch: dict[str, Any]) -> tuple[Any, dict[str, Any]]:
        """(mask, batch with the observations alone); a batch already split keeps its mask."""
        obs = batch[Columns.OBS]
        if isinstance(obs, Mapping):
            batch = {**batch, Columns.OBS: obs[OBS_KEY], MASK_KEY: obs[MASK_KEY]}
        return batch[MASK_KEY], batch

    @staticmethod
    def _mask(outputs: dict[str, Any], mask: Any) -> dict[str, Any]:
        import torch

        logits = outputs[Columns.ACTION_DIST_INPUTS]
        outputs[Columns.ACTION_DIST_INPUTS] = logits + torch.clamp(torch.log(mask), min=FLOAT_MIN)
        return outputs

    def _forward_inference(self, batch: dict[str, Any], **kwargs) -> dict[str, Any]:
        mask, batch = self._split(batch)
        return self._mask(super()._forward_inference(batch, **kwargs), mask)

    def _forward_exploration(self, batch: dict[str, Any], **kwargs) -> dict[str, Any]:
        mask, batch = self._split(batch)
        return self._mask(super()._forward_exploration(batch, **kwargs), mask)

    def _forward_train(self, batch: dict[str, Any], **kwargs) -> dict[str, Any]:
        mask, batch = self._split(batch)
        return self._mask(super()._forward_train(batch, **kwargs), mask)

    def compute_values(self, batch: dict[str, Any], embeddings: Any = None) -> Any:
        """The value function of the batch's ``observations`` (the mask dropped)."""
        _, batch = self._split(batch)
        return super().compute_values(batch, embeddings)


def shared_policy(agent_id: AgentID, episode: Any = None, **kwargs: Any) -> str:
    """The policy mapping of ``policies="shared"``: every sensor to one module.

    Args:
        agent_id: the agent (``sensor_<m>``).
        episode: RLlib's episode (unused).
        **kwargs: RLlib's other arguments (unused).

    Returns:
        :data:`SHARED_POLICY`.

    Example:
        >>> shared_policy("sensor_2")
        'shared'
    """
    return SHARED_POLICY


def own_policy(agent_id: AgentID, episode: Any = None, **kwargs: Any) -> str:
    """The policy mapping of ``policies="per_agent"``: each sensor to its own module.

    Args:
        agent_id: the agent (``sensor_<m>``).
        episode: RLlib's episode (unused).
        **kwargs: RLlib's other arguments (unused).

    Returns:
        The agent's name, its module's id.

    Example:
        >>> own_policy("sensor_2")
        'sensor_2'
    """
    return str(agent_id)


def ppo_config(
    scenario: str | Scenario | Mapping[str, Any],
    *,
    scheme: str = "decentralised",
    policies: str = "shared",
    overrides: Mapping[str, Any] | None = None,
) -> PPOConfig:
    """A new-API-stack ``PPOConfig`` training masked policies (:class:`MaskedPPOTorchRLModule`,
    FC [256, 256] tanh) on ``scenario``: the environment registered for the scheme, with the
    resolved scenario as its ``env_config``, no remote env runners, the
    :class:`InvalidActionCounter` and our SB3 defaults for learning rate (3e-4), discount
    (0.99), GAE lambda (0.95) and entropy bonus (0.01). Refine it with RLlib's own methods
    (``.training(...)``, ``.env_runners(...)``), then ``build_algo()``.

    Args:
        scenario: a bundled name, a YAML path, a mapping or a
            :class:`~ssa_marl.scenario.Scenario`.
        scheme: ``"decentralised"`` (:class:`RLlibParallelEnv`) or ``"centralised"``
            (:class:`RLlibTaskerEnv`, one module).
        policies: decentralised: ``"shared"`` (one module for every sensor) or
            ``"per_agent"`` (one per sensor, named as the agents).
        overrides: dotted scenario keys and values, e.g. ``{"targets.count": 20}``.

    Returns:
        The ``PPOConfig``.

    Raises:
        ValueError: a bad ``scheme`` or ``policies``, or ``policies="per_agent"`` in the
            centralised scheme.
        ScenarioError: the scenario or an override is invalid.

    Example:
        >>> config = ppo_config("action_masking_study_corrected", policies="per_agent",
        ...                     overrides={"targets.count": 4})
        >>> config.env, sorted(config.policies)
        ('ssa_marl/RLlibParallel-v0', ['sensor_0', 'sensor_1', 'sensor_2'])
        >>> ppo_config("action_masking_study_corrected", scheme="centralised").env
        'ssa_marl/RLlibTasker-v0'
    """
    scheme = check_scheme(scheme)
    if policies not in POLICY_MODES:
        raise ValueError(f"policies must be one of {', '.join(POLICY_MODES)}, got {policies!r}")
    if scheme == "centralised" and policies != "shared":
        raise ValueError("the centralised scheme has one policy: policies='shared'")
    resolved = load_scenario(scenario, overrides or None)
    register_envs()
    module = RLModuleSpec(
        module_class=MaskedPPOTorchRLModule,
        model_config={"fcnet_hiddens": [256, 256], "fcnet_activation": "tanh"},
    )
    env_config = {"scenario": resolved.to_dict(), "scheme": scheme, "policies": policies}
    config = (
        PPOConfig()
        .environment(
            ENV_DECENTRALISED if scheme == "decentralised" else ENV_CENTRALISED,
            env_config=env_config,
        )
        .framework("torch")
        .env_runners(num_env_runners=0)
        .callbacks(InvalidActionCounter)
        .training(lr=3.0e-4, gamma=0.99, lambda_=0.95, entropy_coeff=0.01)
    )
    if scheme == "centralised":
        return config.rl_module(rl_module_spec=module)
    agents = agent_names(resolved.num_sensors)
    ids = [SHARED_POLICY] if policies == "shared" else agents
    mapping = shared_policy if policies == "shared" else own_policy
    return config.multi_agent(policies=set(ids), policy_mapping_fn=mapping).rl_module(
        rl_module_spec=MultiRLModuleSpec(rl_module_specs=dict.fromkeys(ids, module))
    )


def save_checkpoint(algo: Any, path: str | Path) -> Path:
    """Save ``algo`` (built from :func:`ppo_config`) to ``path`` with :data:`META_FILE`
    (the scenario, scheme and policies of its ``env_config``) in it, so that ``rllib:PATH``
    (:class:`~ssa_marl.rllib.policy.RLlibPolicy`) can evaluate it.

    Args:
        algo: the algorithm (``config.build_algo()``); it is saved with its ``save_to_path``.
        path: the checkpoint directory.

    Returns:
        The checkpoint directory, absolute.

    Example:
        >>> import tempfile
        >>> class Algorithm:  # a stand-in with what save_checkpoint uses of an algorithm
        ...     config = ppo_config("action_masking_study_corrected")
        ...     def save_to_path(self, path):
        ...         Path(path).mkdir(parents=True)
        >>> path = save_checkpoint(Algorithm(), Path(tempfile.mkdtemp()) / "ppo")
        >>> sorted(yaml.safe_load((path / META_FILE).read_text()))
        ['policies', 'scenario', 'scheme']
    """
    path = Path(path).resolve()
    algo.save_to_path(str(path))
    env_config = dict(algo.config.env_config)
    meta = {key: env_config[key] for key in ("scenario", "scheme", "policies")}
    (path / META_FILE).write_text(yaml.safe_dump(meta, sort_keys=False))
    return path
