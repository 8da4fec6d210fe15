"""Stable-Baselines3 vector environments for both tasking schemes.

:func:`make_vec_env` builds ``num_envs`` copies of one scenario's world, each a
:class:`CopyEnv` (a thin ``gymnasium.Wrapper`` over the :class:`~ssa_marl.CentralisedTasker`),
stepped by SB3's ``DummyVecEnv`` (or ``SubprocVecEnv`` with ``subprocess=True``):

* ``scheme="centralised"``: one entry per copy; observation ``env.state()``, action
  ``MultiDiscrete([N + 1] * M)``, reward the network reward, flat ``[M * (N + 1)]`` masks.
* ``scheme="decentralised"``: parameter sharing; :class:`SharedPolicyVecEnv` fans every copy
  out into one entry per sensor agent (entry ``i * M + m`` is agent ``m`` of copy ``i``), each
  with that agent's ``"observation"`` vector (with ``agent_id=True`` followed by a one-hot
  sensor id), action ``Discrete(N + 1)``, the agent's own reward (``credit: team`` gives every
  agent the network reward) and its ``[N + 1]`` mask. ``critic="state"`` appends the global
  state ``env.state()`` to every agent's vector, for a critic that sees it (MAPPO-style
  centralised training, decentralised execution: the actor reads only the agent's part).

Both answer ``seed`` (copy ``i`` gets ``seed + i`` at its next reset, SB3's convention),
``env_method("action_masks")`` (what sb3-contrib's ``MaskablePPO`` calls; the
:class:`SharedPolicyVecEnv` and the batched copies also have ``action_masks()``),
``get_attr`` / ``set_attr`` / ``has_attr`` (attributes of the copies) and set
``TimeLimit.truncated`` and ``terminal_observation`` at episode ends. Episode statistics
(``info["episode"]``, SB3's ``rollout/ep_rew_mean``) are the network return and the final
``mean_trace_pos_km2``, ``median_trace_pos_km2`` and ``custody_fraction``, once per copy
episode in both schemes (in the decentralised scheme on the entry of agent 0).

>>> vec = make_vec_env("action_masking_study_corrected", scheme="centralised", num_envs=2,
...                    overrides={"targets.count": 4, "horizon_steps": 5})
>>> vec.reset().shape, vec.action_space
((2, 36), MultiDiscrete([5 5 5]))
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium
import numpy as np
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnv
from stable_baselines3.common.vec_env.base_vec_env import VecEnvStepReturn

from ssa_marl.envs.infos import EPISODE_KEYS  # final values recorded with each finished episode
from ssa_marl.envs.parallel import parallel_env
from ssa_marl.envs.tasker import CentralisedTasker
from ssa_marl.scenario import Scenario, load_scenario
from ssa_marl.training.agents import shared_policy_observations, shared_policy_space
from ssa_marl.training.layouts import CRITICS, appends_state
from ssa_marl.types import check_scheme


class CopyEnv(gymnasium.Wrapper):
    """One copy of the world for training, with lean infos.

    ``observation="state"``: the tasker's global state ``[G]``; ``"agents"``: the agents'
    vectors stacked ``[M, D]`` (``[M, D + M]`` with ``agent_id``; each row followed by the global
    state ``[G]`` with ``with_state``). The action is the joint ``[M]`` action of the tasker and
    the reward is the network reward; ``info["agent_rewards"]`` ``[M]`` has each agent's, and
    the info's other keys are the catalogue statistics of
    :data:`~ssa_marl.envs.infos.EPISODE_KEYS`. ``invalid_actions`` counts the masked actions
    requested over the copy's lifetime.

    Args:
        tasker: the :class:`~ssa_marl.envs.tasker.CentralisedTasker` of the copy's world.
        observation: ``"state"`` or ``"agents"``.
        agent_id: ``"agents"``: each row followed by the one-hot sensor id ``[M]``.
        with_state: ``"agents"``: each row followed by the global state ``[G]`` (for a critic
            that sees it).

    Raises:
        ValueError: ``observation`` is neither ``"state"`` nor ``"agents"``.

    Example:
        >>> import numpy as np
        >>> import ssa_marl
        >>> penv = ssa_marl.parallel_env("action_masking_study_corrected",
        ...                              overrides={"targets.count": 4, "horizon_steps": 5})
        >>> env = CopyEnv(CentralisedTasker(penv), "agents", agent_id=True)
        >>> observation, info = env.reset(seed=0)
        >>> observation.shape, env.action_masks().shape  # M = 3: [M, D + M], [M * (N + 1)]
        ((3, 31), (15,))
        >>> observation, reward, terminated, truncated, info = env.step(np.zeros(3, int))
        >>> info["agent_rewards"].shape, env.invalid_actions
        ((3,), 0)
    """

    def __init__(
        self,
        tasker: CentralisedTasker,
        observation: str,
        agent_id: bool = False,
        with_state: bool = False,
    ):
        super().__init__(tasker)
        if observation not in ("state", "agents"):
            raise ValueError(f"observation must be 'state' or 'agents', got {observation!r}")
        self.tasker = tasker
        self.penv = tasker.parallel_env
        self.agents_observation = observation == "agents"
        self.agent_id = agent_id
        self.with_state = with_state
        self.invalid_actions = 0
        if self.agents_observation:
            box = self.penv.observation_space(self.penv.possible_agents[0])["observation"]
            assert isinstance(box, gymnasium.spaces.Box)  # an agent's vector space
            self.observation_space = shared_policy_space(
                box.shape[0], self.penv.state_space.shape[0], self.penv.num_sensors, agent_id,
                with_state, self.penv.scenario.observation.clip,
            )  # fmt: skip

    def _observation(self, state: np.ndarray) -> np.ndarray:
        if not self.agents_observation:
            return state
        return shared_policy_observations(
            self.penv.agent_observations(), state, self.agent_id, self.with_state
        )

    def _info(self, info: dict[str, Any], agent_rewards: np.ndarray) -> dict[str, Any]:
        return {"agent_rewards": agent_rewards, **{key: info[key] for key in EPISODE_KEYS}}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start an episode of the copy's world.

        Args:
            seed: the episode's seed (``None``: go on from the copy's generator).
            options: the tasker's reset options.

        Returns:
            ``(observation, info)``: the observation of the class's layout, and the info with
            zero ``agent_rewards`` and the catalogue statistics.
        """
        state, info = self.env.reset(seed=seed, options=options)
        return self._observation(state), self._info(info, np.zeros(self.penv.num_sensors))

    def step(self, action):
        """One world step with the joint action ``[M]``.

        Args:
            action: sensor ``m``'s action at ``m`` (0 the null action, ``n + 1`` target ``n``).

        Returns:
            ``(observation, network reward, terminated, truncated, info)``, the info with the
            agents' rewards ``[M]`` and the catalogue statistics.
        """
        before = self.penv.invalid_actions
        state, reward, terminated, truncated, info = self.env.step(action)
        self.invalid_actions += self.penv.invalid_actions - before
        rewards = np.array([self.penv.last_rewards[a] for a in self.penv.possible_agents])
        return self._observation(state), reward, terminated, truncated, self._info(info, rewards)

    def action_masks(self) -> np.ndarray:
        """The flat ``[M * (N + 1)]`` boolean mask of the current state (sensor 0's actions
        first), as the tasker's."""
        return self.tasker.action_masks()


class SharedPolicyVecEnv(VecEnv):
    """Fans a VecEnv of ``n`` :class:`CopyEnv` copies (``"agents"`` observation) out into
    ``n * M`` single-agent entries for a parameter-shared policy: entry ``i * M + m`` is agent
    ``m`` of copy ``i``, with that agent's vector, its ``Discrete(N + 1)`` action, its own
    reward and its ``[N + 1]`` mask. Episode statistics (``info["episode"]``) go on the entry
    of agent 0 only, once per copy episode; attributes, methods and seeds are those of the
    copies.

    Args:
        copies: the VecEnv of ``n`` copies: observations ``[n, M, D]``, joint actions
            ``[n, M]``, ``info["agent_rewards"]`` ``[M]`` (a ``DummyVecEnv`` or
            ``SubprocVecEnv`` of :class:`CopyEnv`, or
            :class:`~ssa_marl.training.batched.BatchedCopies`).
        num_agents: ``M``, the sensor agents of each copy.
        num_actions: ``N + 1``, the actions of one agent.

    Example:
        >>> import ssa_marl
        >>> from stable_baselines3.common.vec_env import DummyVecEnv
        >>> def copy():
        ...     penv = ssa_marl.parallel_env("action_masking_study_corrected",
        ...                                  overrides={"targets.count": 4, "horizon_steps": 5})
        ...     return CopyEnv(CentralisedTasker(penv), "agents")
        >>> vec = SharedPolicyVecEnv(DummyVecEnv([copy, copy]), num_agents=3, num_actions=5)
        >>> vec.num_envs, vec.reset().shape, vec.action_masks().shape
        (6, (6, 28), (6, 5))
        >>> vec.seed(7)  # one seed per entry: copy i gets 7 + i
        [7, 7, 7, 8, 8, 8]
    """

    def __init__(self, copies: VecEnv, num_agents: int, num_actions: int) -> None:
        self.copies = copies
        self.num_agents = num_agents
        stacked = copies.observation_space
        assert isinstance(stacked, gymnasium.spaces.Box)  # the copies' [M, D] stacks
        observation_space = gymnasium.spaces.Box(
            stacked.low[0], stacked.high[0], stacked.shape[1:], np.float32
        )
        super().__init__(
            copies.num_envs * num_agents, observation_space, gymnasium.spaces.Discrete(num_actions)
        )

    def _flat(self, stacked: np.ndarray) -> np.ndarray:
        return stacked.reshape(self.num_envs, *stacked.shape[2:])

    def reset(self) -> np.ndarray:
        """Reset every copy (with the seeds and options set for the reset).

        Returns:
            The entries' first observations ``[n * M, D]``; ``reset_infos`` has one info per
            entry (its copy's).
        """
        obs = self.copies.reset()
        assert isinstance(obs, np.ndarray)  # the copies' Box observations
        self.reset_infos = [
            dict(info) for info in self.copies.reset_infos for _ in range(self.num_agents)
        ]
        return self._flat(obs)

    def step_async(self, actions: np.ndarray) -> None:
        """Send the entries' actions ``[n * M]`` to the copies as joint actions ``[n, M]``."""
        actions = np.asarray(actions).reshape(self.copies.num_envs, self.num_agents)
        self.copies.step_async(actions)

    def step_wait(self) -> VecEnvStepReturn:
        """Wait for the copies' step and fan it out to the entries.

        Returns:
            ``(observations [n * M, D], each agent's reward [n * M], dones [n * M], infos)``;
            each info has ``TimeLimit.truncated``, the catalogue statistics, the agent's
            ``terminal_observation`` at an episode's end and, on agent 0's entry, ``episode``.
        """
        obs, _, dones, copy_infos = self.copies.step_wait()
        assert isinstance(obs, np.ndarray)  # the copies' Box observations
        rewards = np.concatenate([info["agent_rewards"] for info in copy_infos]).astype(np.float32)
        infos = []
        for info in copy_infos:
            terminal = info.get("terminal_observation")
            for m in range(self.num_agents):
                entry = {
                    "TimeLimit.truncated": info.get("TimeLimit.truncated", False),
                    **{key: info[key] for key in EPISODE_KEYS},
                }
                if terminal is not None:
                    entry["terminal_observation"] = terminal[m]
                if m == 0 and "episode" in info:
                    entry["episode"] = info["episode"]
                infos.append(entry)
        return self._flat(obs), rewards, np.repeat(dones, self.num_agents), infos

    # -- masks, seeds, attributes ---------------------------------------------------------

    def action_masks(self) -> np.ndarray:
        """The entries' boolean masks ``[n * M, N + 1]``: row ``i * M + m`` is agent ``m`` of
        copy ``i``."""
        flat = np.stack(self.copies.env_method("action_masks"))
        return flat.reshape(self.num_envs, -1)

    def _per_entry(self, call, indices) -> list[Any]:
        """``call(copy indices)`` once per copy that the entries ``indices`` belong to, its
        results handed back to each entry."""
        copies = [i // self.num_agents for i in self._get_indices(indices)]
        unique = sorted(set(copies))
        results = dict(zip(unique, call(unique), strict=True))
        return [results[c] for c in copies]

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs):
        """Call a method of the copies, once per copy the entries ``indices`` belong to, the
        result handed to each entry; ``"action_masks"`` without arguments gives each entry its
        agent's mask ``[N + 1]``."""
        if method_name == "action_masks" and not method_args and not method_kwargs:
            masks = self.action_masks()
            return [masks[i] for i in self._get_indices(indices)]
        return self._per_entry(
            lambda c: self.copies.env_method(method_name, *method_args, indices=c, **method_kwargs),
            indices,
        )

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        """An attribute of the copies, one value per entry of ``indices`` (its copy's)."""
        return self._per_entry(lambda c: self.copies.get_attr(attr_name, c), indices)

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        """Set an attribute of the copies the entries ``indices`` belong to."""
        copies = sorted({i // self.num_agents for i in self._get_indices(indices)})
        self.copies.set_attr(attr_name, value, copies)

    def has_attr(self, attr_name: str) -> bool:
        """Whether the copies have ``attr_name`` (``action_masks`` always)."""
        return attr_name == "action_masks" or self.copies.has_attr(attr_name)

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        """Whether each entry's copy is wrapped in ``wrapper_class`` (SB3's ``Monitor`` check)."""
        return self._per_entry(lambda c: self.copies.env_is_wrapped(wrapper_class, c), indices)

    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        """Seed the copies' next reset: copy ``i`` gets ``seed + i``.

        Args:
            seed: the first copy's seed (``None``: no seed).

        Returns:
            One seed per entry (its copy's).
        """
        seeds = self.copies.seed(seed)
        return [seeds[i // self.num_agents] for i in range(self.num_envs)]

    def set_options(self, options=None) -> None:
        """Set the copies' reset options (a dict, or one per copy) for their next reset."""
        self.copies.set_options(options)

    def get_images(self):
        """The copies' renderings, one per copy (not per entry)."""
        return self.copies.get_images()

    def close(self) -> None:
        """Close the copies (and their worker processes)."""
        self.copies.close()


def _copy_factory(scenario: dict, observation: str, agent_id: bool, with_state: bool):
    def make() -> Monitor:
        penv = parallel_env(scenario)
        copy = CopyEnv(CentralisedTasker(penv), observation, agent_id, with_state)
        return Monitor(copy, info_keywords=EPISODE_KEYS)

    return make


def vector_env(
    scenario: str | Scenario | Mapping,
    num_envs: int,
    *,
    scheme: str = "decentralised",
    seed: int = 0,
    overrides: Mapping[str, Any] | None = None,
) -> VecEnv:
    """A Stable-Baselines3 ``VecEnv`` of ``num_envs`` copies of ``scenario`` stepped in one
    batched world: :func:`make_vec_env` with ``batched=True`` (decentralised: one entry per
    (copy, sensor); centralised: one per copy with the flat mask). Copy ``i`` is seeded with
    ``seed + i`` and reproduces ``CentralisedTasker(parallel_env(...)).reset(seed=seed + i)``
    step for step.

    Args:
        scenario: a bundled name, a YAML path, a mapping or a
            :class:`~ssa_marl.scenario.Scenario`.
        num_envs: copies of the world (an integer >= 1).
        scheme: ``"decentralised"`` (entries per sensor agent) or ``"centralised"``.
        seed: the first copy's seed.
        overrides: dotted scenario keys and values, e.g. ``{"targets.count": 10}``.

    Returns:
        A :class:`SharedPolicyVecEnv` over the batched copies (decentralised) or the
        :class:`~ssa_marl.training.batched.BatchedCopies` themselves (centralised).

    Raises:
        ValueError: a bad ``num_envs`` or ``scheme``.
        ScenarioError: the scenario or an override is invalid.

    Example:
        >>> vec = vector_env("environment_encoding_study_corrected", 64, scheme="centralised",
        ...                  overrides={"targets.count": 10})
        >>> vec.reset().shape, vec.action_masks().shape  # one sensor: N + 1 actions
        ((64, 101), (64, 11))
    """
    return make_vec_env(
        scenario, scheme=scheme, num_envs=num_envs, seed=seed, overrides=overrides, batched=True
    )


def make_vec_env(
    scenario: str | Scenario | Mapping,
    *,
    scheme: str,
    num_envs: int = 1,
    seed: int = 0,
    overrides: Mapping[str, Any] | None = None,
    agent_id: bool = False,
    subprocess: bool = False,
    critic: str = "local",
    batched: bool = False,
    n_envs: int | None = None,
) -> VecEnv:
    """A Stable-Baselines3 ``VecEnv`` of ``num_envs`` copies of ``scenario`` for training.

    Centralised: one entry per copy, the global state, the joint ``MultiDiscrete([N + 1] * M)``
    action, the network reward and the flat ``[M * (N + 1)]`` mask. Decentralised: a
    :class:`SharedPolicyVecEnv` with one entry per (copy, sensor agent), each with the agent's
    vector, ``Discrete(N + 1)`` action, own reward and ``[N + 1]`` mask. Each copy is a
    :class:`CopyEnv` in SB3's ``Monitor`` (episode statistics), stepped by a ``DummyVecEnv``
    (``SubprocVecEnv`` with ``subprocess``); ``batched=True`` steps every copy in one batched
    world instead (:class:`~ssa_marl.training.batched.BatchedCopies`: the same entries, bit for
    bit, and much faster for many copies of a small catalogue).

    Args:
        scenario: a bundled name, a YAML path, a mapping or a
            :class:`~ssa_marl.scenario.Scenario`.
        scheme: ``"centralised"`` or ``"decentralised"``.
        num_envs: copies of the world (an integer >= 1).
        seed: the first copy's seed; copy ``i`` gets ``seed + i`` at its first reset.
        overrides: dotted scenario keys and values, e.g. ``{"targets.count": 10}``.
        agent_id: decentralised: each agent's vector followed by its one-hot sensor id.
        subprocess: step the copies in worker processes (not with ``batched``).
        critic: ``"local"``, or ``"state"`` or ``"pooled_state"`` (decentralised: each agent's
            vector followed by the global state, for a critic that sees it; the two differ in
            the network only).
        batched: step the copies in one batched world.
        n_envs: the name of ``num_envs`` before 0.5 (deprecated: warns, then wins).

    Returns:
        The ``VecEnv``.

    Raises:
        ValueError: a bad ``scheme``, ``num_envs`` or ``critic``, ``agent_id`` or
            a state critic in the centralised scheme, or ``batched`` with ``subprocess``.
        ScenarioError: the scenario or an override is invalid.

    Example:
        >>> vec = make_vec_env("action_masking_study_corrected", scheme="decentralised",
        ...                    num_envs=2, overrides={"targets.count": 10})
        >>> observations = vec.reset()
        >>> vec.num_envs, observations.shape, vec.action_masks().shape  # 2 copies x 3 sensors
        (6, (6, 70), (6, 11))
        >>> vec.close()
    """
    scheme = check_scheme(scheme)
    if n_envs is not None:  # the name of before 0.5
        warnings.warn("make_vec_env(n_envs=) is deprecated: num_envs=", DeprecationWarning, 2)
        num_envs = n_envs
    if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
        raise ValueError(f"num_envs must be an integer >= 1, got {num_envs!r}")
    if agent_id and scheme == "centralised":
        raise ValueError("agent_id applies to the decentralised scheme only")
    if critic not in CRITICS or (appends_state(critic) and scheme == "centralised"):
        raise ValueError(
            f"critic must be one of {', '.join(CRITICS)} (a state critic: decentralised only), "
            f"got {critic!r}"
        )
    if batched and subprocess:
        raise ValueError("batched copies step in this process: subprocess does not apply")
    resolved = load_scenario(scenario, dict(overrides) if overrides else None)
    observation = "state" if scheme == "centralised" else "agents"
    copies: VecEnv
    if batched:
        from ssa_marl.training.batched import BatchedCopies

        copies = BatchedCopies(resolved, num_envs, observation, agent_id, appends_state(critic))
    else:
        factory = _copy_factory(resolved.to_dict(), observation, agent_id, appends_state(critic))
        fns = [factory for _ in range(num_envs)]
        copies = SubprocVecEnv(fns) if subprocess else DummyVecEnv(fns)
    vec = (
        copies
        if scheme == "centralised"
        else SharedPolicyVecEnv(copies, resolved.num_sensors, resolved.num_targets + 1)
    )
    vec.seed(seed)
    return vec
