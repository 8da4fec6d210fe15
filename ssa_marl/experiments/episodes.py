"""Episodes of named policies: one episode of one policy in one scheme (:func:`run_episode`),
or many at once in one batched world (:func:`run_episodes`), with their metrics and time series.

Decentralised: one policy instance per sensor, each seeing its own observation and mask (the
parallel env). Centralised: one instance choosing the joint action (the tasker). Each instance
has its own random stream (:func:`policy_seed`), independent of the environment's.

Every instance of a step is asked at once (:meth:`~ssa_marl.policies.base.Policy.act_each`,
:meth:`~ssa_marl.policies.base.Policy.act_joint_each`): a trained model decides every sensor of
every episode of a batch in one forward pass. A policy with its own observation settings (a
trained model's) reads observations built from the world with them, so it runs on a scenario
that observes other features.
"""

from __future__ import annotations

import zlib
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ssa_marl.envs.observations import ObservationBuilder
from ssa_marl.envs.parallel import SSAParallelEnv
from ssa_marl.envs.tasker import CentralisedTasker
from ssa_marl.errors import ExperimentError
from ssa_marl.experiments.metrics import EpisodeRecorder
from ssa_marl.policies import Policy, check_policy, make_policy
from ssa_marl.policies.base import observed_scenario
from ssa_marl.scenario import Scenario
from ssa_marl.types import agent_names, check_scheme


def policy_seed(seed: int, policy: str, scheme: str) -> np.random.SeedSequence:
    """The seed of a policy's own randomness in one episode (its random choices and ties).

    It mixes the environment seed with a checksum (CRC-32) of ``"policy/scheme"``, so it is
    fixed for a job, independent of the environment's stream and different per policy.

    Args:
        seed: the episode's environment seed.
        policy: the policy spec.
        scheme: ``"decentralised"`` or ``"centralised"``.

    Returns:
        A ``numpy.random.SeedSequence`` of entropy ``[seed, crc32("policy/scheme")]``.

    Example:
        >>> sequence = policy_seed(3, "random", "decentralised")
        >>> sequence.entropy == [3, zlib.crc32(b"random/decentralised")]
        True
        >>> sequence.entropy == policy_seed(3, "random", "centralised").entropy
        False
    """
    return np.random.SeedSequence([seed, zlib.crc32(f"{policy}/{scheme}".encode())])


def seeded_policies(
    policy: str, scenario: Scenario, scheme: str, seed: int, num_sensors: int, check: bool = True
):
    """The policy instances of one episode, each reset with its own stream of
    :func:`policy_seed`.

    Args:
        policy: the policy spec (``"greedy"``, ``"module:Class?key=value"``, ``"sb3:DIR"``).
        scenario: the scenario the episode runs (what ``check`` tests the policy against).
        scheme: ``"decentralised"`` or ``"centralised"``.
        seed: the episode's environment seed (see :func:`policy_seed`).
        num_sensors: M, the number of sensors (instances in the decentralised scheme).
        check: first check that the policy can run ``scenario`` in ``scheme``
            (:func:`~ssa_marl.policies.check_policy`).

    Returns:
        Decentralised: a list of ``num_sensors`` instances, sensor ``m``'s at ``m``, reset with
        the children of the job's seed sequence. Centralised: one instance.

    Raises:
        PolicyError: a spec that cannot be built, or (with ``check``) a policy that cannot run
            ``scenario`` in ``scheme``.

    Example:
        >>> from ssa_marl.scenario import load_scenario
        >>> scenario = load_scenario("environment_encoding_study_corrected",
        ...                          {"targets.count": 4, "horizon_steps": 5})
        >>> len(seeded_policies("random", scenario, "decentralised", 0, 3))
        3
        >>> type(seeded_policies("greedy", scenario, "centralised", 0, 1)).__name__
        'GreedyPolicy'
    """
    sequence = policy_seed(seed, policy, scheme)
    if scheme == "decentralised":
        instances = [make_policy(policy) for _ in range(num_sensors)]
        if check:
            check_policy(instances[0], policy, scenario, scheme)
        for instance, child in zip(instances, sequence.spawn(num_sensors), strict=True):
            instance.reset(child)
        return instances
    instance = make_policy(policy)
    if check:
        check_policy(instance, policy, scenario, scheme)
    instance.reset(sequence)
    return instance


class Team:
    """The policy instances of one or more episodes of one spec and scheme, and what they
    observe.

    Args:
        policy: the policy spec.
        scenario: the scenario the episodes run.
        scheme: ``"decentralised"`` or ``"centralised"``.
        seeds: the episodes' environment seeds ``[E]`` (:func:`seeded_policies` of each).

    Attributes:
        instances: per episode, :func:`seeded_policies`'s instances (a list of ``M``
            decentralised, one instance centralised).
        builder: the :class:`~ssa_marl.envs.observations.ObservationBuilder` of the policy's own
            observation settings, or ``None`` when it reads the scenario's observations.
        reads_catalogue: whether the policy reads the infos' catalogue view.

    Raises:
        PolicyError: the spec cannot be built, or cannot run ``scenario`` in ``scheme``
            (checked once, for the first episode).

    Example:
        >>> from ssa_marl.scenario import load_scenario
        >>> scenario = load_scenario("environment_encoding_study_corrected", {"targets.count": 4})
        >>> team = Team("greedy", scenario, "decentralised", [0, 1])
        >>> len(team.instances), len(team.instances[0]), team.builder, team.reads_catalogue
        (2, 1, None, True)
    """

    def __init__(self, policy: str, scenario: Scenario, scheme: str, seeds: Sequence[int]):
        m = scenario.num_sensors
        self.scheme = scheme
        self.instances = [seeded_policies(policy, scenario, scheme, seed, m, check=k == 0)
                          for k, seed in enumerate(seeds)]  # fmt: skip
        first = self.instances[0][0] if scheme == "decentralised" else self.instances[0]
        self._kind = type(first) if isinstance(first, Policy) else Policy  # duck-typed: Policy's
        self.reads_catalogue = bool(getattr(first, "reads_catalogue", True))
        observed = observed_scenario(first, scenario, policy)
        self.builder = None
        if observed is not scenario:
            self.builder = ObservationBuilder(observed.observation, scenario.num_targets, m)
        self._agents = agent_names(m)

    def decide(
        self,
        episodes: Sequence[int],
        observations: np.ndarray,
        states: np.ndarray,
        masks: np.ndarray,
        infos: Sequence[dict[str, Any]],
    ) -> np.ndarray:
        """Every sensor's action in the episodes ``episodes [L]``, every instance asked at once.

        Args:
            episodes: which episodes (indices into :attr:`instances`).
            observations: ``[L, M, D]`` every agent's observation vector, in the policy's own
                settings where it has them.
            states: ``[L, S]`` the global states, likewise.
            masks: ``[L, M, N + 1]`` bool, each sensor's allowed actions.
            infos: per episode, its agents' infos ``{"sensor_m": info}`` (decentralised) or
                the tasker's info (centralised).

        Returns:
            ``[L, M]`` int64 actions.
        """
        count, m = masks.shape[:2]
        if self.scheme == "decentralised":
            policies = [p for i in episodes for p in self.instances[i]]
            rows = [info[agent] for info in infos for agent in self._agents]
            actions = self._kind.act_each(
                policies, observations.reshape(count * m, -1), masks.reshape(count * m, -1), rows
            )
            return np.asarray(actions, np.int64).reshape(count, m)
        if self.builder is not None:  # the agents' vectors in the policy's own settings
            infos = [
                {**info, "agent_observations": observations[k]} for k, info in enumerate(infos)
            ]
        joint = self._kind.act_joint_each(
            [self.instances[i] for i in episodes], states, masks, infos
        )
        return np.asarray(joint, np.int64).reshape(count, m)


def run_episode(
    scenario: Scenario,
    policy: str,
    scheme: str,
    seed: int,
    on_step: Callable[[SSAParallelEnv, np.ndarray], None] | None = None,
    render_mode: str | None = None,
) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """Play one episode of the policy spec ``policy`` and measure it.

    Decentralised: one policy instance per sensor, each acting on its own observation, mask
    and info of the parallel env. Centralised: one instance choosing the joint action of the
    :class:`~ssa_marl.envs.tasker.CentralisedTasker`. The policies' randomness is seeded by
    :func:`policy_seed`, the environment's by ``seed``. A policy with its own observation
    settings reads observations built from the world with them (:class:`Team`).

    Args:
        scenario: the validated scenario.
        policy: the policy spec (``"greedy"``, ``"module:Class?key=value"``, ``"sb3:DIR"``).
        scheme: ``"decentralised"`` or ``"centralised"``.
        seed: the environment seed (the initial catalogue and every random draw of the world).
        on_step: called as ``on_step(env, actions)`` after every step, with the parallel env
            and the joint action the policies chose ``[M]`` (for traces and rendering).
        render_mode: the env's render mode (``None``, ``"human"``, ``"rgb_array"``).

    Returns:
        ``(metrics, series)``: the episode metrics, keyed by the names of
        :data:`~ssa_marl.experiments.metrics.METRICS` (``None`` where undefined), and the
        per-step time series of :meth:`~ssa_marl.experiments.metrics.EpisodeRecorder.timeseries`
        (``[T + 1]`` arrays, ``reward`` ``[T]``).

    Raises:
        ExperimentError: ``scheme`` is not a scheme.
        PolicyError: the spec cannot be built, or the policy cannot run ``scenario`` in
            ``scheme`` (e.g. a centralised-only policy asked to decentralise).
        ActionError: the policy chose an action the environment cannot take.

    Example:
        >>> from ssa_marl.scenario import load_scenario
        >>> scenario = load_scenario("environment_encoding_study_corrected",
        ...                          {"targets.count": 4, "horizon_steps": 5})
        >>> metrics, series = run_episode(scenario, "greedy", "decentralised", seed=0)
        >>> metrics["steps"], series["mean_trace_pos_km2"].shape, series["reward"].shape
        (5, (6,), (5,))
        >>> sorted(series)
        ['custody_fraction', 'mean_trace_pos_km2', 'median_trace_pos_km2', 'reward', 'step']
    """
    check_scheme(scheme, ExperimentError)
    team = Team(policy, scenario, scheme, [seed])
    penv = SSAParallelEnv(scenario, render_mode=render_mode, catalogue_view=team.reads_catalogue)
    recorder = EpisodeRecorder(scenario.custody_threshold_km2 is not None)
    agents = penv.possible_agents
    if scheme == "decentralised":
        observations, infos = penv.reset(seed=seed)
    else:
        tasker = CentralisedTasker(penv)
        state, tinfo = tasker.reset(seed=seed)
    assert penv.world is not None  # built by reset()
    recorder.start(penv.world)
    while penv.agents:
        mask = penv.mask  # rebuilt (a new array) by every step
        assert mask is not None and penv.world is not None  # built by reset() and every step
        if team.builder is not None:
            own, own_state = team.builder.build(penv.world, mask)
        if scheme == "decentralised":
            vectors = (own if team.builder is not None
                       else np.stack([observations[a]["observation"] for a in agents]))  # fmt: skip
            joint = team.decide([0], vectors[None], np.zeros((1, 0)), mask.T[None], [infos])[0]
            observations, _, _, _, infos = penv.step(dict(zip(agents, joint.tolist(), strict=True)))
            invalid = np.array([infos[a]["invalid_action"] for a in agents])
        else:
            if team.builder is not None:
                vectors, state = own, own_state
            else:
                vectors = tinfo["agent_observations"]
            joint = team.decide([0], vectors[None], np.asarray(state)[None], mask.T[None], [tinfo])[
                0
            ]
            state, _, _, _, tinfo = tasker.step(joint)
            invalid = tinfo["invalid_action"]
        assert penv.last_events is not None and penv.world is not None  # set by the step
        recorder.record(mask, penv.last_events, invalid, penv.world, penv.last_team_reward)
        if on_step is not None:
            on_step(penv, joint)
    penv.close()
    return recorder.metrics(), recorder.timeseries()


def run_episodes(
    scenario: Scenario, policy: str, scheme: str, seeds: Sequence[int]
) -> list[tuple[dict[str, Any], dict[str, np.ndarray]]]:
    """:func:`run_episode` of every seed at once, the worlds stepped as one batch
    (:class:`~ssa_marl.envs.vector.BatchedTaskers`): the same policy calls with the same
    observations, masks and infos, so the same results, episode by episode (tested), in
    fewer numpy calls; a trained model decides every sensor of every running episode in one
    forward pass.

    Args:
        scenario: the validated scenario.
        policy: the policy spec.
        scheme: ``"decentralised"`` or ``"centralised"``.
        seeds: the environment seeds, one episode each ``[E]``.

    Returns:
        One ``(metrics, series)`` pair per seed, in ``seeds`` order, as :func:`run_episode`
        returns them.

    Raises:
        ExperimentError: ``scheme`` is not a scheme.
        PolicyError: the spec cannot be built, or the policy cannot run ``scenario`` in
            ``scheme`` (checked once, for the first episode).
        ActionError: a policy chose an action the environment cannot take.

    Example:
        >>> from ssa_marl.scenario import load_scenario
        >>> scenario = load_scenario("environment_encoding_study_corrected",
        ...                          {"targets.count": 4, "horizon_steps": 5})
        >>> batch = run_episodes(scenario, "greedy", "decentralised", [0, 1])
        >>> [metrics["steps"] for metrics, _ in batch]
        [5, 5]
        >>> one = [run_episode(scenario, "greedy", "decentralised", s)[0] for s in (0, 1)]
        >>> [m["measurements"] for m, _ in batch] == [m["measurements"] for m in one]
        True
    """
    from ssa_marl.envs.engine import BatchedTaskers

    check_scheme(scheme, ExperimentError)
    team = Team(policy, scenario, scheme, seeds)
    engine = BatchedTaskers(scenario, len(seeds), autoreset=False)
    engine.reset(list(seeds))
    recorders = [EpisodeRecorder(scenario.custody_threshold_km2 is not None) for _ in seeds]
    for i, recorder in enumerate(recorders):
        recorder.start(engine.world(i))
    result = None
    while engine.running.any():
        live: list[int] = np.flatnonzero(engine.running).tolist()  # copies still running
        masks = engine.masks.copy()  # [E, N + 1, M] the masks acted under
        if team.builder is not None:
            vectors, states = engine.observe(team.builder)
        else:
            vectors, states = engine.agent_observations, engine.states
        infos = [engine.agent_infos(i, result, team.reads_catalogue) for i in live]
        if scheme == "centralised":
            infos = [engine.tasker_info(i, info) for i, info in zip(live, infos, strict=True)]
        actions = np.zeros((len(seeds), engine.num_sensors), dtype=np.int64)
        actions[live] = team.decide(
            live, vectors[live], states[live], masks[live].transpose(0, 2, 1), infos
        )
        result = engine.step(actions)
        for i in live:
            recorders[i].record(masks[i], engine.events(i), result.invalid[i], engine.world(i),
                                float(result.team_rewards[i]))  # fmt: skip
    return [(r.metrics(), r.timeseries()) for r in recorders]
