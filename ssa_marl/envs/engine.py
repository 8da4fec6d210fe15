"""Many copies of the environment in one batched world: the engine of the vector envs.

:class:`BatchedTaskers` runs ``num_envs`` copies of :class:`~ssa_marl.envs.tasker.CentralisedTasker`
(each over its own :class:`~ssa_marl.envs.parallel.SSAParallelEnv` world) as
:class:`~ssa_marl.sim.batch.WorldBatch` es: one transition, one mask, one observation and one
reward computation per step over every copy's targets. Copy ``i`` reproduces the tasker of
the same seed step for step, bit for bit (observations, masks, rewards, terminations; tested):
the same masked-action handling (``masks.enforce``, ``on_invalid_action``), the same reward,
the same end of episode (``truncated`` at the horizon; ``terminated`` when
``terminate_when_all_lost`` and no target is in custody) and, as SB3's vector envs do, an
automatic reset of a copy whose episode ended (its generator continues, as the tasker's reset
without a seed does).

Copies whose episodes end at the horizon together restart together, so a fixed-horizon
scenario runs in one batch throughout. A copy that ends earlier (termination) leaves its
batch and restarts in another, and batches at the same step are merged again; each step
costs one pass per distinct step among the copies.

Adapters over it: the Gymnasium ``VectorEnv`` of the centralised tasker in
:mod:`ssa_marl.envs.vector`, the Stable-Baselines3 ``VecEnv`` of both schemes in
:mod:`ssa_marl.training.batched` (``ssa_marl.vector_env``) and TorchRL's env in
:mod:`ssa_marl.torchrl.env`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from gymnasium.utils import seeding

from ssa_marl.envs.arguments import DEFAULT_SCENARIO
from ssa_marl.envs.infos import EPISODE_KEYS, StepInfo, sensor_infos, tasker_info
from ssa_marl.envs.masks import allowed_actions_batch, refuse_masked
from ssa_marl.envs.observations import ObservationBuilder
from ssa_marl.envs.rewards import StepOutcome, batch_rewards
from ssa_marl.scenario import Scenario, load_scenario
from ssa_marl.sim.actions import validate_assignment
from ssa_marl.sim.batch import WorldBatch, initial_batch, stack, transition_batch
from ssa_marl.sim.state import StepEvents, WorldState, median


@dataclass
class StepResult:
    """One step of every copy (arrays by copy ``[E, ...]``)."""

    team_rewards: np.ndarray  # [E] the network reward
    agent_rewards: np.ndarray  # [E, M] each sensor's reward
    terminated: np.ndarray  # [E] bool
    truncated: np.ndarray  # [E] bool (not terminated)
    final_states: np.ndarray  # [E, S] global states after the step (before any reset)
    final_agent_observations: np.ndarray  # [E, M, D]
    statistics: np.ndarray  # [E, 3] EPISODE_KEYS after the step (before any reset)
    invalid: np.ndarray  # [E, M] bool, requested action was masked


class BatchedTaskers:
    """``E = num_envs`` copies of the centralised tasker of one scenario, stepped together in
    batched worlds (:class:`~ssa_marl.sim.batch.WorldBatch` es): one transition, one mask,
    one observation and one reward computation per step over every copy's targets.

    Copy ``i`` reproduces the :class:`~ssa_marl.envs.tasker.CentralisedTasker` of the same
    seed step for step: the same masked-action handling, rewards and episode end. With
    ``autoreset`` a copy whose episode ended restarts in the same :meth:`step` (its generator
    continues, as a tasker's reset without a seed does); copies that end together restart
    together, and a copy that ends earlier (termination) runs in a batch of its own until
    batches at the same step merge again.

    Args:
        scenario: a bundled name, a YAML path, a mapping or a
            :class:`~ssa_marl.scenario.Scenario`.
        num_envs: ``E``, the number of copies (>= 1).
        overrides: dotted scenario keys and values, e.g. ``{"targets.count": 40}``.
        autoreset: restart a copy whose episode ended; without it the copy stops (its
            actions are validated but not executed, its last world is kept) until the next
            :meth:`reset`.

    Raises:
        ValueError: ``num_envs`` is not an integer >= 1.
        ScenarioError: the scenario or an override is invalid.

    Attributes:
        states: ``[E, S]`` float32 global states (after :meth:`reset` and every
            :meth:`step`; of the current, possibly reset, worlds).
        agent_observations: ``[E, M, D]`` float32 every agent's observation vector.
        masks: ``[E, N + 1, M]`` bool action masks.
        statistics: ``[E, 3]`` the catalogue statistics of
            :data:`~ssa_marl.envs.infos.EPISODE_KEYS`.
        invalid_actions: ``[E]`` masked actions requested over each copy's lifetime.

    Example:
        >>> import numpy as np
        >>> engine = BatchedTaskers("environment_encoding_study", 2, {"targets.count": 4})
        >>> engine.reset(seeds=[0, 1])
        >>> engine.states.shape, engine.masks.shape
        ((2, 41), (2, 5, 1))
        >>> result = engine.step(np.array([[1], [2]]))
        >>> result.team_rewards.shape, result.terminated.tolist(), engine.world(1).step
        ((2,), [False, False], 1)
    """

    def __init__(
        self,
        scenario: str | Scenario | Mapping = DEFAULT_SCENARIO,
        num_envs: int = 1,
        overrides: Mapping[str, Any] | None = None,
        *,
        autoreset: bool = True,
    ) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
            raise ValueError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        self.scenario = load_scenario(scenario, dict(overrides) if overrides else None)
        sc = self.scenario
        self.num_envs = num_envs
        self.num_targets, self.num_sensors = sc.num_targets, sc.num_sensors
        self.builder = ObservationBuilder(sc.observation, self.num_targets, self.num_sensors)
        self.rngs: list[np.random.Generator | None] = [None] * num_envs
        self.batches: list[tuple[WorldBatch, np.ndarray]] = []  # (batch, its copies)
        e, n, m = num_envs, self.num_targets, self.num_sensors
        self.states = np.zeros((e, self.builder.state_size), np.float32)
        self.agent_observations = np.zeros((e, m, self.builder.agent_size), np.float32)
        self.masks = np.zeros((e, n + 1, m), bool)
        self.statistics = np.zeros((e, len(EPISODE_KEYS)))
        self.invalid_actions = np.zeros(e, np.int64)
        self.autoreset = autoreset
        self.running = np.zeros(e, bool)  # copies in an episode (all, with autoreset)
        self.last_events: list[tuple[StepEvents, np.ndarray]] = []  # (batch events, copies)
        self.last_components = np.zeros((e, 0))  # [E, K] raw network value per component
        self._final: dict[int, WorldState] = {}  # last worlds of copies ended without autoreset
        self._worlds: dict[int, WorldState] = {}  # world(i) of the current step

    # -- episodes ------------------------------------------------------------------------

    def reset(
        self,
        seeds: Sequence[int | None] | None = None,
        copies: Sequence[int] | np.ndarray | None = None,
    ) -> None:
        """Start a new episode in every copy, or in some (and run them again).

        Args:
            seeds: one seed per copy reset, or ``None`` for all: copy ``i`` gets a new
                generator seeded with its seed (as ``tasker.reset(seed=...)``); a ``None``
                seed continues the copy's generator (seeded by the OS on the first reset).
            copies: the copies to reset (distinct indices in ``0..E-1``), or ``None`` for all;
                the others go on with their episodes.

        Raises:
            ValueError: not one seed per copy reset, or a copy index out of range or repeated.
        """
        if copies is None:
            chosen = np.arange(self.num_envs)
        else:
            chosen = np.asarray(copies, np.int64).reshape(-1)
            if (
                len(np.unique(chosen)) != len(chosen)
                or not ((chosen >= 0) & (chosen < self.num_envs)).all()
            ):
                raise ValueError(
                    f"copies must be distinct indices in 0..{self.num_envs - 1}, got {copies!r}"
                )
        seeds = [None] * len(chosen) if seeds is None else list(seeds)
        if len(seeds) != len(chosen):
            raise ValueError(f"one seed per copy reset: {len(chosen)}, got {len(seeds)}")
        for i, seed in zip(chosen, seeds, strict=True):
            if seed is not None or self.rngs[i] is None:
                self.rngs[i] = seeding.np_random(seed)[0]
        kept = []
        for batch, members in self.batches:  # the chosen copies leave their batches
            stay = ~np.isin(members, chosen)
            if stay.all():
                kept.append((batch, members))
            elif stay.any():
                kept.append((batch.take(np.flatnonzero(stay)), members[stay]))
        self.batches = kept
        for i in chosen:
            self._final.pop(int(i), None)
        self.running[chosen] = True
        if len(chosen):
            self._start(chosen)

    def _start(self, copies: np.ndarray) -> None:
        """New episodes for ``copies`` (one batch at step 0, merged with any batch there)."""
        self._worlds = {}
        batch = initial_batch(self.scenario, self._generators(copies))
        self._observe(batch, copies)
        self.batches.append((batch, copies))
        self._merge()

    def _generators(self, copies: np.ndarray) -> list[np.random.Generator]:
        rngs = [rng for i in copies if (rng := self.rngs[i]) is not None]
        if len(rngs) != len(copies):
            raise RuntimeError("BatchedTaskers: call reset() before step()")
        return rngs

    def _merge(self) -> None:
        by_step: dict[int, list[tuple[WorldBatch, np.ndarray]]] = {}
        for batch, copies in self.batches:
            by_step.setdefault(batch.step, []).append((batch, copies))
        self.batches = [
            group[0]
            if len(group) == 1
            else (stack([b for b, _ in group]), np.concatenate([c for _, c in group]))
            for group in by_step.values()
        ]

    def _observe(self, batch: WorldBatch, copies: np.ndarray) -> None:
        state, episodes = batch.state, batch.episodes
        masks = allowed_actions_batch(state, self.scenario.masks, episodes)
        obs, global_states = self.builder.build_batch(state, masks)
        self.masks[copies] = masks
        self.agent_observations[copies] = obs
        self.states[copies] = global_states
        trace = state.trace_pos_km2.reshape(episodes, -1)
        custody = state.custody.reshape(episodes, -1)
        self.statistics[copies] = np.stack(
            [trace.mean(axis=1), median(trace), custody.mean(axis=1)], axis=1
        )

    def observe(self, builder: ObservationBuilder) -> tuple[np.ndarray, np.ndarray]:
        """Every running copy's observations in other observation settings (``builder``'s),
        from the same worlds and masks: what a policy that brings its own settings reads
        (:mod:`ssa_marl.experiments.episodes`).

        Args:
            builder: an :class:`~ssa_marl.envs.observations.ObservationBuilder` of this
                scenario's ``N`` and ``M``.

        Returns:
            ``(agent_observations [E, M, D'], states [E, S'])`` float32; zeros for a copy that
            has stopped (without autoreset).

        Example:
            >>> from ssa_marl.envs.observations import ObservationBuilder
            >>> engine = BatchedTaskers("environment_encoding_study", 2, {"targets.count": 4})
            >>> engine.reset(seeds=[0, 1])
            >>> same = ObservationBuilder(engine.scenario.observation, 4, 1)
            >>> observations, states = engine.observe(same)
            >>> bool((observations == engine.agent_observations).all())
            True
        """
        e = self.num_envs
        observations = np.zeros((e, self.num_sensors, builder.agent_size), np.float32)
        states = np.zeros((e, builder.state_size), np.float32)
        for batch, copies in self.batches:
            built = builder.build_batch(batch.state, self.masks[copies])
            observations[copies], states[copies] = built
        return observations, states

    def world(self, i: int) -> WorldState:
        """One copy's world now, as a single world.

        Args:
            i: the copy's index in ``0..E-1``.

        Returns:
            A copy of copy ``i``'s part of its batch (made once per step); for a copy that
            ended without autoreset, its last world.
        """
        if i in self._final:
            return self._final[i]
        if i not in self._worlds:  # one copy of copy i's part of its batch per step
            batch, copies = next((b, c) for b, c in self.batches if i in c)
            self._worlds[i] = batch.episode(int(np.flatnonzero(copies == i)[0]))
        return self._worlds[i]

    def agent_infos(
        self, i: int, result: StepResult | None = None, catalogue_view: bool = True
    ) -> dict[str, dict]:
        """One copy's infos, agent by agent, equal to those of the parallel env created with the
        same ``catalogue_view``.

        Args:
            i: the copy's index.
            result: the :class:`StepResult` of the last step, or ``None`` for the infos after
                a reset.
            catalogue_view: add the copy's :class:`~ssa_marl.envs.view.CatalogueView`
                (``"view"``, what the heuristics read).

        Returns:
            ``{"sensor_m": info}`` as :func:`~ssa_marl.envs.infos.sensor_infos` builds them.
        """
        from ssa_marl.envs.view import CatalogueView

        world = self.world(i)
        stats = self.statistics[i] if result is None else result.statistics[i]
        shared: dict[str, Any] = {"step": world.step, "time_s": world.time_s}
        shared.update({key: float(stats[k]) for k, key in enumerate(EPISODE_KEYS)})
        if catalogue_view:
            shared["view"] = CatalogueView.from_world(world)
        if result is None:
            return sensor_infos(shared, StepInfo.neutral(self.num_sensors), False)
        events = self.events(i)
        step = StepInfo(events.assignment, result.invalid[i], events.failed, events.duplicate,
                        events.slewing, float(result.team_rewards[i]))  # fmt: skip
        return sensor_infos(shared, step, bool(result.truncated[i]))

    def reward_components(self, i: int) -> dict[str, float]:
        """One copy's raw network value of each reward component in the last step, by name (as
        the parallel env's ``last_reward_components``).

        Args:
            i: the copy's index.
        """
        names = [c.name for c in self.scenario.reward.components]
        return dict(zip(names, self.last_components[i].tolist(), strict=True))

    def events(self, i: int) -> StepEvents:
        """One copy's :class:`~ssa_marl.sim.state.StepEvents` of the last step, as a single
        world's (:func:`episode_events`).

        Args:
            i: the copy's index.
        """
        events, copies = next((ev, c) for ev, c in self.last_events if i in c)
        return episode_events(events, int(np.flatnonzero(copies == i)[0]), self.num_targets)

    def tasker_info(self, i: int, infos: dict[str, dict]) -> dict[str, Any]:
        """One copy's info as the centralised tasker's.

        Args:
            i: the copy's index.
            infos: its :meth:`agent_infos` of the same step.

        Returns:
            The tasker's info (:func:`~ssa_marl.envs.infos.tasker_info`).
        """
        return tasker_info(self.flat_masks()[i], infos, self.agent_observations[i].copy())

    def flat_masks(self) -> np.ndarray:
        """Every copy's mask in the tasker's flat layout.

        Returns:
            ``[E, M * (N + 1)]`` bool: per copy, sensor 0's ``N + 1`` actions, then sensor
            1's, ...
        """
        return self.masks.transpose(0, 2, 1).reshape(self.num_envs, -1)

    # -- stepping ------------------------------------------------------------------------

    def step(self, actions: np.ndarray) -> StepResult:
        """Advance every running copy by one step, then (with ``autoreset``) restart the copies
        whose episodes ended.

        Args:
            actions: ``[E, M]`` each copy's joint action (0 the null action, ``n + 1``
                target ``n``); a stopped copy's are ignored.

        Returns:
            The :class:`StepResult`: rewards, terminations and truncations of the step and the
            final states of the step (before any restart); ``states``, ``masks``, ... are
            then those of the current, possibly restarted, worlds.

        Raises:
            ActionError: not one integer in ``0..N`` per copy and sensor, or (with
                ``on_invalid_action: raise``) a masked action (naming the copy).
        """
        requested = validate_assignment(
            actions, self.num_sensors, self.num_targets, self.num_envs, lead="copy"
        )
        requested = np.where(self.running[:, None], requested, 0)
        executed, invalid = refuse_masked(
            requested, self.masks, self.scenario.masks, self.world, "copy", self.running
        )
        shape = requested.shape
        self._worlds = {}
        self.invalid_actions += invalid.sum(axis=1)
        e, m = shape
        team, agents = np.zeros(e), np.zeros((e, m))
        terminated, truncated = np.zeros(e, bool), np.zeros(e, bool)
        running, ended = [], []
        self.last_events = []
        names = [c.name for c in self.scenario.reward.components]
        self.last_components = np.zeros((e, len(names)))
        for batch, copies in self.batches:
            rngs = self._generators(copies)
            new, events = transition_batch(batch, executed[copies], rngs)
            self.last_events.append((events, copies))
            outcome = StepOutcome(new.state, events, executed[copies], invalid[copies])
            agents[copies], team[copies], values = batch_rewards(self.scenario.reward, outcome)
            self.last_components[copies] = np.stack([values[k] for k in names], axis=1)
            if self.scenario.terminate_when_all_lost:
                lost = ~new.state.custody.reshape(new.episodes, -1).any(axis=1)
            else:
                lost = np.zeros(new.episodes, bool)
            terminated[copies] = lost
            truncated[copies] = new.done & ~lost
            self._observe(new, copies)
            done = lost | new.done
            if not self.autoreset:
                self._final.update(
                    {int(copies[j]): new.episode(int(j)) for j in np.flatnonzero(done)}
                )
            if done.all():
                ended.append(copies)
            elif done.any():
                running.append((new.take(np.flatnonzero(~done)), copies[~done]))
                ended.append(copies[done])
            else:
                running.append((new, copies))
        result = StepResult(team, agents, terminated, truncated, self.states.copy(),
                            self.agent_observations.copy(), self.statistics.copy(),
                            invalid)  # fmt: skip
        self.batches = running
        if ended and self.autoreset:
            self._start(np.concatenate(ended))
        elif ended:
            self.running[np.concatenate(ended)] = False
        else:
            self._merge()
        return result


def episode_events(events: StepEvents, e: int, num_targets: int) -> StepEvents:
    """One episode's part of a batch's events, shaped as a single world's.

    Args:
        events: the batch's :class:`~ssa_marl.sim.state.StepEvents` (sensor arrays
            ``[E, M]``, target arrays ``[E * N, ...]``).
        e: the episode's index in the batch.
        num_targets: ``N``, targets per episode.

    Returns:
        The episode's events: sensor arrays ``[M]``, target arrays ``[N, ...]`` and
        ``degenerate_propagations`` an int.

    Example:
        >>> import numpy as np
        >>> from ssa_marl.scenario import load_scenario
        >>> from ssa_marl.sim.batch import initial_batch, transition_batch
        >>> scenario = load_scenario("environment_encoding_study", {"targets.count": 4})
        >>> rngs = [np.random.default_rng(s) for s in (0, 1)]
        >>> _, events = transition_batch(initial_batch(scenario, rngs), np.array([[1], [3]]), rngs)
        >>> one = episode_events(events, 1, 4)
        >>> one.assignment.tolist(), one.measured.tolist(), one.degenerate_propagations
        ([3], [False, False, True, False], 0)
    """
    rows = slice(e * num_targets, (e + 1) * num_targets)
    per_target = ("measured", "est_visibility", "true_visibility", "prior_covariance",
                  "posterior_covariance", "information_gain_nats")  # fmt: skip
    return dataclasses.replace(
        events,
        assignment=events.assignment[e],
        active=events.active[e],
        failed=events.failed[e],
        duplicate=events.duplicate[e],
        slewing=events.slewing[e],
        degenerate_propagations=int(np.asarray(events.degenerate_propagations)[e]),
        **{name: getattr(events, name)[rows] for name in per_target},
    )
