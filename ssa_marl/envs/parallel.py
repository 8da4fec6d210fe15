"""SSA sensor tasking as a PettingZoo parallel environment: one agent per sensor.

=================== ==========================================================================
Import              ``ssa_marl.parallel_env(scenario, overrides={...})``; AEC: ``ssa_marl.env``
Actions             Discrete
Parallel API        Yes
Manual control      No
Agents              ``sensor_0 ... sensor_{M-1}`` (one per site of the scenario)
Action shape        ``Discrete(N + 1)`` per agent
Action values       0 the null action, ``n + 1`` tasks target ``n``
Observation shape   ``Dict(observation: Box(float32, (D,)), action_mask: Box(0, 1, (N + 1,)))``
Observation values  ``[-clip, clip]`` (the scenario's ``observation.clip``); the mask 0 or 1
State shape         ``Box(float32, (S,))``: every catalogue feature and every sensor's column
Default             the corrected action masking study: M = 3 sensors, N = 100 targets, 288 steps
=================== ==========================================================================

Every sensor of a ground network is an agent; all of them share one simulated world: one
catalogue of N resident space objects whose estimates live in one bank of unscented Kalman
filters. A step of the environment is one :func:`ssa_marl.sim.world.transition` of that world
with the joint assignment of every sensor: each sensor measures the target it was tasked with
(if it truly sees it), the filters fuse the measurements, and everything moves on by one time
step. The team's aim is a small uncertainty (the trace of the positional covariance) over the
whole catalogue.

Arguments
    ``scenario``: a bundled name (:func:`ssa_marl.scenario.bundled_scenarios`), a YAML path, a
    mapping or a :class:`~ssa_marl.scenario.Scenario`; the default
    (:data:`~ssa_marl.envs.arguments.DEFAULT_SCENARIO`) is the corrected action masking study,
    whose filter stays consistent and whose observations stay of order one. ``overrides``: the
    scenario's dotted keys and their values (``{"targets.count": 40}``). ``render_mode``:
    ``"human"`` or ``"rgb_array"``. ``catalogue_view=True`` adds ``"view"`` to the infos.

Observations
    The same space for every agent; ``D`` is set by the scenario's ``observation`` section
    (features, scale, transform, ``share_other_sensors``: ``docs/environment.md``). ``state()``
    gives the global observation for centralised training; ``agent_observations()`` the
    ``[M, D]`` stack of the agents' vectors; ``observation_layout()`` and ``state_layout()`` say
    which positions belong to which target.

Action masks
    The ``masks`` section selects the layers ``visibility`` (only targets estimated visible),
    ``wasted_action`` (no null action while a target is visible) and ``custody`` (only targets
    in custody); the null action is allowed when nothing else is. ``enforce: true`` refuses a
    masked action: with ``on_invalid_action: null`` (the default) it is not executed and is
    counted (``infos[agent]["invalid_action"]``), so clients that sample unmasked actions work
    unmodified; with ``raise`` it raises :class:`~ssa_marl.errors.ActionError` naming the
    agent, the action and why. ``enforce: false`` is the penalty scheme: any action in range
    is executed. A bad action (not an integer in ``0..N``, a missing or unknown agent) raises
    :class:`~ssa_marl.errors.ActionError`.

Rewards
    The ``reward`` section's components (``mean_trace_sigmoid``, ``median_trace_sigmoid``,
    ``active_action_subsidy``, ``invalid_action_penalty``, ``custody_fraction``,
    ``information_gain``), combined as a sum or as z-scores and credited to the whole team or
    per sensor (``docs/environment.md``).

Infos
    Numbers and arrays only, the same keys after a reset and after every step
    (:data:`~ssa_marl.envs.infos.AGENT_INFO_KEYS`): ``sensor``, ``step``, ``time_s``,
    ``mean_trace_pos_km2``, ``median_trace_pos_km2``, ``custody_fraction``, ``action``
    (executed), ``invalid_action``, ``failed_observation``, ``duplicate_tasking``,
    ``slewing``, ``team_reward`` and ``TimeLimit.truncated`` (after a reset: 0, ``False``,
    0.0), so that clients which turn every info value into a tensor (TorchRL, BenchMARL) take
    them as they are. What is not a number is asked for: ``env.site_names``,
    ``env.last_reward_components`` (the raw value of each reward component) and
    ``env.catalogue_view()`` (the estimated catalogue the heuristics read; in every info as
    ``"view"`` with ``catalogue_view=True``).

Episode end
    Truncation at ``horizon_steps``; with ``terminate_when_all_lost: true``, termination once
    every target is out of custody. All agents leave together.

Version history
    * ``ssa_marl_v1`` (0.6): the version bumped for the breaking changes ``v0`` lived through
      (below); the same env. A change of what an agent sees or gets bumps it again.
    * ``ssa_marl_v0`` (0.1): first release. 0.2: ``on_invalid_action`` defaults to ``null``
      (was ``raise``) and the default scenario is the corrected masking study (was the
      dissertation's, whose filter diverges). 0.5: overrides are passed as ``overrides=``
      (keywords are deprecated); a bad action raises ``ActionError`` (a ``ValueError``); the
      infos hold numbers only, with the same keys after a reset and a step (``site`` and
      ``reward_components`` moved to the env; ``view`` only with ``catalogue_view=True``).

Example:
    >>> import ssa_marl
    >>> env = ssa_marl.parallel_env(overrides={"targets.count": 10})
    >>> observations, infos = env.reset(seed=0)
    >>> env.agents, env.action_space("sensor_0")
    (['sensor_0', 'sensor_1', 'sensor_2'], Discrete(11))
    >>> actions = {agent: 0 for agent in env.agents}
    >>> observations, rewards, terminations, truncations, infos = env.step(actions)
    >>> infos["sensor_0"]["step"]
    1
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import gymnasium
import numpy as np
from gymnasium.utils import seeding
from pettingzoo import ParallelEnv
from pettingzoo.utils.conversions import parallel_to_aec

from ssa_marl.envs.arguments import DEFAULT_SCENARIO, merged_overrides
from ssa_marl.envs.infos import StepInfo, sensor_infos
from ssa_marl.envs.masks import allowed_actions, refuse_masked
from ssa_marl.envs.observations import ObservationBuilder, ObservationLayout
from ssa_marl.envs.rewards import StepOutcome, step_rewards
from ssa_marl.envs.spaces import agent_action_space, agent_observation_space, observation_box
from ssa_marl.envs.view import CatalogueView
from ssa_marl.errors import ActionError
from ssa_marl.scenario import Scenario, load_scenario
from ssa_marl.sim.actions import validate_assignment
from ssa_marl.sim.state import StepEvents, WorldState, median
from ssa_marl.sim.world import initial_world, transition
from ssa_marl.types import agent_names


class SSAParallelEnv(ParallelEnv):
    """The PettingZoo parallel env over one shared SSA world: one agent per sensor, each
    choosing the null action (0) or a target (``n + 1``) every step; one step of the env is one
    :func:`~ssa_marl.sim.world.transition` of the world with every sensor's action. The full
    card (spaces, masks, rewards, infos, episode end) is the :mod:`ssa_marl.envs.parallel`
    module's docstring.

    Args:
        scenario: a bundled name, a YAML path, a mapping or a
            :class:`~ssa_marl.scenario.Scenario`.
        render_mode: ``None``, ``"human"`` or ``"rgb_array"``.
        overrides: dotted scenario keys and values, e.g. ``{"targets.count": 40}``.
        catalogue_view: also put the :class:`~ssa_marl.envs.view.CatalogueView` in every info
            (``"view"``; not a number: off by default, :meth:`catalogue_view` gives it).

    Raises:
        ScenarioError: the scenario or an override is invalid (one line per problem).
        ValueError: an unknown ``render_mode``.

    Attributes:
        scenario: the validated :class:`~ssa_marl.scenario.Scenario`.
        world: the :class:`~ssa_marl.sim.state.WorldState` now (``None`` before ``reset``).
        mask: ``[N + 1, M]`` the allowed actions now (row 0 the null action).
        last_events: the :class:`~ssa_marl.sim.state.StepEvents` of the last step.
        last_invalid: ``[M]`` the masked requests of the last step.
        invalid_actions: masked requests since the last reset.
        site_names: ``[M]`` the sensors' site names, in agent order.
        last_reward_components: the raw network value of each reward component in the last
            step (by component name).

    Example:
        >>> env = SSAParallelEnv("environment_encoding_study", overrides={"targets.count": 5})
        >>> env.num_sensors, env.num_targets, env.state_space.shape
        (1, 5, (51,))
    """

    metadata: ClassVar[dict[str, Any]] = {
        "name": "ssa_marl_v1",
        "render_modes": ["human", "rgb_array"],
        "is_parallelizable": True,
        "render_fps": 4,
    }

    def __init__(
        self,
        scenario: str | Scenario | Mapping = DEFAULT_SCENARIO,
        render_mode: str | None = None,
        overrides: Mapping[str, Any] | None = None,
        *,
        catalogue_view: bool = False,
        **more_overrides: Any,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {self.metadata['render_modes']} or None, "
                f"got {render_mode!r}"
            )
        merged = merged_overrides(overrides, more_overrides, type(self).__name__)
        self.scenario: Scenario = load_scenario(scenario, merged)
        self.render_mode = render_mode
        self._view_in_infos = catalogue_view
        self._view: CatalogueView | None = None  # of the current step, made when asked for
        sc = self.scenario
        self.num_targets = sc.num_targets
        self.num_sensors = sc.num_sensors
        self.possible_agents = agent_names(self.num_sensors)
        self.agents: list[str] = []
        self._index = {a: m for m, a in enumerate(self.possible_agents)}
        self.site_names: tuple[str, ...] = tuple(sc.site_names)
        self._builder = ObservationBuilder(sc.observation, self.num_targets, self.num_sensors)
        clip = sc.observation.clip
        self._observation_space = agent_observation_space(
            clip, self._builder.agent_size, self.num_targets
        )
        self._obs_box = self._observation_space["observation"]
        self._mask_box = self._observation_space["action_mask"]
        self.state_space = observation_box(clip, self._builder.state_size)
        self._action_spaces: dict[str, gymnasium.spaces.Discrete] = {
            a: agent_action_space(self.num_targets) for a in self.possible_agents
        }
        self._observation_spaces = {a: self._observation_space for a in self.possible_agents}
        self.np_random: np.random.Generator | None = None
        self.world: WorldState | None = None
        self.mask: np.ndarray | None = None  # [(N+1), M] mask of the current state
        self.last_events: StepEvents | None = None
        self.last_team_reward = 0.0
        self.last_rewards: dict[str, float] = {}
        self.last_reward_components: dict[str, float] = {}
        self.last_invalid: np.ndarray | None = None  # [M] bool, the last step's masked requests
        self.invalid_actions = 0
        self._global_state: np.ndarray | None = None
        self._agent_observations: np.ndarray | None = None
        self._renderer = None

    # -- spaces ------------------------------------------------------------------------------

    def observation_space(self, agent: str) -> gymnasium.spaces.Dict:
        """An agent's observation space, the same for every agent (cached: the same object on
        every call).

        Args:
            agent: an agent name of ``possible_agents`` (``"sensor_0"``, ...).

        Returns:
            ``Dict(observation: Box(float32, (D,)), action_mask: Box(int8, (N + 1,)))``.
        """
        return self._observation_spaces[agent]

    def action_space(self, agent: str) -> gymnasium.spaces.Discrete:
        """An agent's action space (cached: the same object on every call).

        Args:
            agent: an agent name of ``possible_agents``.

        Returns:
            ``Discrete(N + 1)``: 0 is the null action, ``n + 1`` target ``n``.
        """
        return self._action_spaces[agent]

    # -- episode -----------------------------------------------------------------------------

    def reset(
        self, seed: int | None = None, options: dict | None = None
    ) -> tuple[dict[str, dict], dict[str, dict]]:
        """Start a new episode: sample the world's initial conditions and observe them.

        Args:
            seed: reseeds the env's random generator (initial conditions and every step's
                noise); ``None`` continues the current one (seeded by the OS on the first
                reset).
            options: ignored (PettingZoo's signature).

        Returns:
            ``(observations, infos)``, keyed by agent (every agent is live again):
            observations ``{"observation": [D] float32, "action_mask": [N + 1] int8}``, infos
            as the module's card lists (``action_mask``, ``site``, ``sensor``, ``step``, ...).
        """
        if seed is not None or self.np_random is None:
            self.np_random, self.np_random_seed = seeding.np_random(seed)
        self.world = initial_world(self.scenario, self.np_random)
        self.agents = list(self.possible_agents)
        self.last_events = None
        self.last_team_reward = 0.0
        self.invalid_actions = 0
        observations, infos = self._observe(StepInfo.neutral(self.num_sensors), False)
        return observations, infos

    def step(self, actions: Mapping[str, Any]):
        """Advance the world by one time step with every live agent's action (PettingZoo's
        parallel step).

        Args:
            actions: ``{agent: action}`` for every live agent: an integer in ``0..N``, 0 the
                null action, ``n + 1`` target ``n``. A masked action is handled as the
                scenario's ``masks`` section says (by default the null action is executed
                instead, and it is counted).

        Returns:
            ``(observations, rewards, terminations, truncations, infos)``, dicts keyed by
            agent: the observations as :meth:`reset`'s, float rewards, bool terminations and
            truncations (all agents end together, and ``agents`` is then empty), and the
            infos with the step's fields (``action``, ``invalid_action``, ``team_reward``,
            ``TimeLimit.truncated``, ...; the schema in :mod:`ssa_marl.envs.infos`).

        Raises:
            ActionError: ``actions`` is not a dict, names an unknown agent or misses a live
                one, holds an action that is not an integer in ``0..N``, or (with
                ``on_invalid_action: raise``) a masked action.
            RuntimeError: before ``reset()``, or after the episode has ended.

        Example:
            >>> env = parallel_env(overrides={"targets.count": 5})
            >>> _ = env.reset(seed=0)
            >>> observations, rewards, terminations, truncations, infos = env.step(
            ...     {"sensor_0": 0, "sensor_1": 0, "sensor_2": 0})
            >>> sorted(rewards), terminations["sensor_0"], truncations["sensor_0"]
            (['sensor_0', 'sensor_1', 'sensor_2'], False, False)
            >>> infos["sensor_1"]["step"], infos["sensor_1"]["action"]
            (1, 0)
        """
        self._check_running()
        return self.step_joint(self._parse_actions(actions))

    def _check_running(self) -> tuple[WorldState, np.ndarray, np.random.Generator]:
        """The world, its mask and the generator of a running episode (set by ``reset()``)."""
        world, mask, rng = self.world, self.mask, self.np_random
        if world is None or mask is None or rng is None or not self.agents:
            raise RuntimeError("call reset() before step() (and after the episode has ended)")
        return world, mask, rng

    def step_joint(self, assignment: Any):
        """The step for a joint action: sensor ``m``'s action at position ``m`` (the
        centralised tasker's step).

        Args:
            assignment: ``[M]`` one action per sensor (0 the null action, ``n + 1`` target
                ``n``).

        Returns:
            What :meth:`step` returns: ``(observations, rewards, terminations, truncations,
            infos)`` keyed by agent.

        Raises:
            ActionError: not one integer in ``0..N`` per sensor, or (with
                ``on_invalid_action: raise``) a masked action.
            RuntimeError: before ``reset()``, or after the episode has ended.

        Example:
            >>> env = parallel_env(overrides={"targets.count": 5})
            >>> _ = env.reset(seed=0)
            >>> _, rewards, _, _, infos = env.step_joint([1, 0, 0])  # no target visible yet
            >>> infos["sensor_0"]["invalid_action"], infos["sensor_0"]["action"]
            (True, 0)
        """
        world, mask, rng = self._check_running()
        requested = validate_assignment(assignment, self.num_sensors, self.num_targets)
        executed, invalid = refuse_masked(
            requested[None], mask[None], self.scenario.masks, lambda _: world
        )
        executed, invalid = executed[0], invalid[0]
        self.invalid_actions += int(invalid.sum())
        self.last_invalid = invalid
        self.world, events = transition(world, executed, rng)
        self.last_events = events
        outcome = StepOutcome(self.world, events, executed, invalid)
        agent_rewards, team, components = step_rewards(self.scenario.reward, outcome)
        self.last_team_reward = team
        self.last_reward_components = components
        truncated = self.world.done
        terminated = bool(self.scenario.terminate_when_all_lost and not self.world.custody.any())
        step = StepInfo(executed, invalid, events.failed, events.duplicate, events.slewing, team)
        observations, infos = self._observe(step, truncated and not terminated)
        rewards = dict(zip(self.possible_agents, agent_rewards.tolist(), strict=True))
        self.last_rewards = rewards
        terminations = dict.fromkeys(self.possible_agents, terminated)
        truncations = dict.fromkeys(self.possible_agents, truncated and not terminated)
        if terminated or truncated:
            self.agents = []
        if self.render_mode == "human":
            self.render()
        return observations, rewards, terminations, truncations, infos

    def _parse_actions(self, actions: Mapping[str, Any]) -> list[Any]:
        if not isinstance(actions, Mapping):
            raise ActionError(
                f"actions must be a dict {{agent: action}} for agents {self.agents}, "
                f"got {type(actions).__name__}"
            )
        unknown = sorted(set(actions) - set(self.agents), key=str)
        missing = [a for a in self.agents if a not in actions]
        if unknown:
            raise ActionError(f"unknown agent(s) {unknown}; agents are {self.agents}")
        if missing:
            raise ActionError(f"missing action(s) for {missing}; every live agent must act")
        return [actions[agent] for agent in self.possible_agents]

    def _observe(self, step: StepInfo, truncated: bool):
        world = self.world
        assert world is not None  # reset() and step() set it first
        self.mask = allowed_actions(world, self.scenario.masks)
        obs, self._global_state = self._builder.build(world, self.mask)
        self._agent_observations = obs
        mask_int = self.mask.T.astype(np.int8)  # [M, N+1]
        observations = {}
        trace = world.trace_pos_km2
        shared: dict[str, Any] = {
            "step": world.step,
            "time_s": world.time_s,
            "mean_trace_pos_km2": float(trace.sum()) / trace.size,  # = trace.mean()
            "median_trace_pos_km2": float(median(trace)),
            "custody_fraction": int(world.custody.sum()) / trace.size,
        }
        self._view = None
        if self._view_in_infos:
            shared["view"] = self.catalogue_view()
        for m, agent in enumerate(self.possible_agents):
            observations[agent] = {"observation": obs[m], "action_mask": mask_int[m]}
        return observations, sensor_infos(shared, step, truncated)

    def catalogue_view(self) -> CatalogueView:
        """The estimated catalogue now, as a decision maker may see it (never the truth): what
        the heuristics read (``info["view"]`` for them; in every info with
        ``catalogue_view=True``).

        Returns:
            A :class:`~ssa_marl.envs.view.CatalogueView` of the current step (one object per
            step; read-only arrays).

        Raises:
            RuntimeError: before ``reset()``.

        Example:
            >>> env = parallel_env(overrides={"targets.count": 5})
            >>> _ = env.reset(seed=0)
            >>> view = env.catalogue_view()
            >>> view.step, view.trace_pos_km2.shape, view is env.catalogue_view()
            (0, (5,), True)
        """
        if self.world is None:
            raise RuntimeError("call reset() first")
        if self._view is None:
            self._view = CatalogueView.from_world(self.world)
        return self._view

    def state(self) -> np.ndarray:
        """The global observation for centralised training (PettingZoo's ``state()``).

        Returns:
            ``[S]`` float32 (``state_space``): every catalogue feature, then each sensor's
            column in sensor order.

        Raises:
            RuntimeError: before ``reset()``.

        Example:
            >>> env = parallel_env("environment_encoding_study", overrides={"targets.count": 5})
            >>> _ = env.reset(seed=0)
            >>> env.state().shape, env.state().dtype
            ((51,), dtype('float32'))
        """
        if self._global_state is None:
            raise RuntimeError("call reset() first")
        return self._global_state

    def observation_layout(self, agent_id: bool = False) -> ObservationLayout:
        """Which positions of an agent's ``"observation"`` vector belong to which target, and
        which to none.

        Args:
            agent_id: of the vector followed by the one-hot sensor id (as the training vector
                envs give it).

        Returns:
            The :class:`~ssa_marl.envs.observations.ObservationLayout` (one view).
        """
        return self._builder.agent_layout(agent_id)

    def state_layout(self) -> ObservationLayout:
        """Which positions of :meth:`state` belong to which target, and which to none.

        Returns:
            The :class:`~ssa_marl.envs.observations.ObservationLayout` (one view per sensor).
        """
        return self._builder.state_layout()

    def agent_observations(self) -> np.ndarray:
        """Every agent's observation vector of the current step, stacked.

        Returns:
            ``[M, D]`` float32: row ``m`` is agent ``sensor_m``'s ``"observation"`` vector.

        Raises:
            RuntimeError: before ``reset()``.
        """
        if self._agent_observations is None:
            raise RuntimeError("call reset() first")
        return self._agent_observations

    # -- rendering ---------------------------------------------------------------------------

    def render(self):
        """Draw the world now as a longitude-latitude map (:mod:`ssa_marl.envs.render`; the
        ``plot`` extra).

        Returns:
            With ``render_mode="rgb_array"`` an ``[H, W, 3]`` uint8 image; with ``"human"``
            ``None`` (a window is updated); with no render mode ``None`` (and a warning).

        Raises:
            RuntimeError: before ``reset()``.
        """
        if self.render_mode is None:
            gymnasium.logger.warn("render() called without a render_mode; nothing to render")
            return None
        if self.world is None:
            raise RuntimeError("call reset() before render()")
        from ssa_marl.envs.render import Renderer

        if self._renderer is None:
            self._renderer = Renderer(self.scenario, human=self.render_mode == "human")
        return self._renderer.draw(self.world, self.last_events)

    def close(self) -> None:
        """Close the renderer's figure, if one was opened (the env may be reset and used
        again)."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


def parallel_env(
    scenario: str | Scenario | Mapping = DEFAULT_SCENARIO,
    render_mode: str | None = None,
    overrides: Mapping[str, Any] | None = None,
    *,
    catalogue_view: bool = False,
    **more_overrides: Any,
) -> SSAParallelEnv:
    """The PettingZoo parallel env of ``scenario``: one agent per sensor over one shared world
    (its card: the module docstring of :mod:`ssa_marl.envs.parallel`).

    Args:
        scenario: a bundled name, a YAML path, a mapping or a
            :class:`~ssa_marl.scenario.Scenario` (default: the corrected action masking study).
        render_mode: ``None``, ``"human"`` or ``"rgb_array"``.
        overrides: dotted scenario keys and values, e.g. ``{"targets.count": 40}``.
        catalogue_view: also put the :class:`~ssa_marl.envs.view.CatalogueView` in every
            info (``"view"``; not a number: off by default, :meth:`catalogue_view` gives it).

    Returns:
        An :class:`SSAParallelEnv`.

    Raises:
        ScenarioError: the scenario or an override is invalid.

    Example:
        >>> env = parallel_env("action_masking_study", overrides={"targets.count": 20})
        >>> observations, infos = env.reset(seed=0)
        >>> observations["sensor_0"]["action_mask"].shape
        (21,)
    """
    more = merged_overrides(None, more_overrides, "parallel_env") or {}
    return SSAParallelEnv(
        scenario, render_mode, {**(overrides or {}), **more}, catalogue_view=catalogue_view
    )


def env(
    scenario: str | Scenario | Mapping = DEFAULT_SCENARIO,
    render_mode: str | None = None,
    overrides: Mapping[str, Any] | None = None,
    *,
    catalogue_view: bool = False,
    **more_overrides: Any,
):
    """The AEC version of :func:`parallel_env` (PettingZoo's ``parallel_to_aec``): the agents
    act in turn, the world steps once all have acted.

    Args:
        scenario: a bundled name, a YAML path, a mapping or a
            :class:`~ssa_marl.scenario.Scenario` (default: the corrected action masking study).
        render_mode: ``None``, ``"human"`` or ``"rgb_array"``.
        overrides: dotted scenario keys and values, e.g. ``{"targets.count": 40}``.
        catalogue_view: also put the :class:`~ssa_marl.envs.view.CatalogueView` in every
            info (``"view"``; not a number: off by default, :meth:`catalogue_view` gives it).

    Returns:
        A PettingZoo ``AECEnv`` over a new :class:`SSAParallelEnv`.

    Raises:
        ScenarioError: the scenario or an override is invalid.

    Example:
        >>> aec = env(overrides={"targets.count": 5})
        >>> aec.reset(seed=0)
        >>> aec.agent_selection
        'sensor_0'
    """
    more = merged_overrides(None, more_overrides, "env") or {}
    penv = SSAParallelEnv(
        scenario, render_mode, {**(overrides or {}), **more}, catalogue_view=catalogue_view
    )
    return parallel_to_aec(penv)
