"""Monte Carlo comparisons of tasking policies in the decentralised and centralised schemes.

* :func:`run_episode` plays one episode of one policy in one scheme and returns its metrics and
  time series. Decentralised: one policy instance per sensor, each seeing its own observation and
  mask (the parallel env). Centralised: one instance choosing the joint action (the tasker).
* :func:`compare` runs ``policies x schemes x episodes`` in worker processes or on Ray. Episode
  ``k`` of every policy uses the environment seed ``seed + k``, so all policies face the same
  initial catalogues (a paired comparison). Each finished episode is appended at once to
  ``DIR/episodes.jsonl`` (its time series first, atomically, to ``DIR/timeseries/``); re-running
  the same command skips finished episodes and redoes a corrupt trailing line.
"""

from __future__ import annotations

import time
import zlib
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ssa_marl.envs.parallel import SSAParallelEnv
from ssa_marl.envs.tasker import CentralisedTasker
from ssa_marl.errors import EpisodeError, ExperimentError
from ssa_marl.experiments import rundir
from ssa_marl.experiments.backends import BackendError, check_backend, run_jobs
from ssa_marl.experiments.metrics import EpisodeRecorder
from ssa_marl.policies import PolicyError, check_policy, make_policy
from ssa_marl.scenario import Scenario, load_scenario
from ssa_marl.types import agent_names, check_scheme


@dataclass(frozen=True)
class Job:
    """One episode of a comparison: which policy plays it, in which scheme, and its seed.

    Attributes:
        policy: the policy spec (``"greedy"``, ``"sb3:DIR"``, ...).
        scheme: ``"decentralised"`` or ``"centralised"``.
        episode: the episode number ``k`` (``0..episodes-1``).
        seed: the environment seed, the base seed plus ``episode``: the same for every policy,
            so that episode ``k`` of every policy starts from the same initial catalogue.
    """

    policy: str
    scheme: str
    episode: int
    seed: int  # environment seed: base seed + episode (paired across policies)

    @property
    def key(self) -> tuple[str, str, int]:
        """``(policy, scheme, episode)``: the job's identity in ``episodes.jsonl``."""
        return (self.policy, self.scheme, self.episode)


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
    :func:`policy_seed`, the environment's by ``seed``.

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
        >>> scenario = load_scenario("environment_encoding_study_corrected",
        ...                          {"targets.count": 4, "horizon_steps": 5})
        >>> metrics, series = run_episode(scenario, "greedy", "decentralised", seed=0)
        >>> metrics["steps"], series["mean_trace_pos_km2"].shape, series["reward"].shape
        (5, (6,), (5,))
        >>> sorted(series)
        ['custody_fraction', 'mean_trace_pos_km2', 'median_trace_pos_km2', 'reward', 'step']
    """
    check_scheme(scheme, ExperimentError)
    penv = SSAParallelEnv(scenario, render_mode=render_mode)
    recorder = EpisodeRecorder(scenario.custody_threshold_km2 is not None)
    instances = seeded_policies(policy, scenario, scheme, seed, penv.num_sensors)
    if scheme == "decentralised":
        observations, infos = penv.reset(seed=seed)
    else:
        instance = instances
        tasker = CentralisedTasker(penv)
        observation, tinfo = tasker.reset(seed=seed)
    assert penv.world is not None  # built by reset()
    recorder.start(penv.world)
    while penv.agents:
        mask = penv.mask  # rebuilt (a new array) by every step
        assert mask is not None  # built by reset() and by every step
        if scheme == "decentralised":
            actions = {}
            for m, agent in enumerate(penv.possible_agents):
                obs = observations[agent]
                mask_m = obs["action_mask"] > 0
                actions[agent] = int(instances[m].act(obs["observation"], mask_m, infos[agent]))
            observations, _, _, _, infos = penv.step(actions)
            invalid = np.array([infos[a]["invalid_action"] for a in penv.possible_agents])
            joint = np.array([actions[a] for a in penv.possible_agents])
        else:
            masks = mask.T  # [M, N+1]
            joint = np.asarray(instance.act_joint(observation, masks, tinfo))
            observation, _, _, _, tinfo = tasker.step(joint)
            invalid = np.array([tinfo["agents"][a]["invalid_action"] for a in penv.possible_agents])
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
    fewer numpy calls.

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
        >>> scenario = load_scenario("environment_encoding_study_corrected",
        ...                          {"targets.count": 4, "horizon_steps": 5})
        >>> batch = run_episodes(scenario, "greedy", "decentralised", [0, 1])
        >>> [metrics["steps"] for metrics, _ in batch]
        [5, 5]
        >>> one = [run_episode(scenario, "greedy", "decentralised", s)[0] for s in (0, 1)]
        >>> [m["measurements"] for m, _ in batch] == [m["measurements"] for m in one]
        True
    """
    from ssa_marl.envs.vector import BatchedTaskers

    check_scheme(scheme, ExperimentError)
    engine = BatchedTaskers(scenario, len(seeds), autoreset=False)
    engine.reset(list(seeds))
    m_count = engine.num_sensors
    instances = [seeded_policies(policy, scenario, scheme, seed, m_count, check=k == 0)
                 for k, seed in enumerate(seeds)]  # fmt: skip
    recorders = [EpisodeRecorder(scenario.custody_threshold_km2 is not None) for _ in seeds]
    for i, recorder in enumerate(recorders):
        recorder.start(engine.world(i))
    result = None
    agents = agent_names(m_count)
    while engine.running.any():
        live: list[int] = np.flatnonzero(engine.running).tolist()  # copies still running
        masks = engine.masks.copy()  # [E, N + 1, M] the masks acted under
        actions = np.zeros((len(seeds), m_count), dtype=np.int64)
        for i in live:
            infos = engine.agent_infos(i, result)
            if scheme == "decentralised":
                for m, agent in enumerate(agents):
                    obs = engine.agent_observations[i, m]
                    actions[i, m] = int(instances[i][m].act(obs, masks[i, :, m], infos[agent]))
            else:
                tinfo = engine.tasker_info(i, infos)
                actions[i] = np.asarray(instances[i].act_joint(engine.states[i], masks[i].T,
                                                               tinfo))  # fmt: skip
        result = engine.step(actions)
        for i in live:
            recorders[i].record(masks[i], engine.events(i), result.invalid[i], engine.world(i),
                                float(result.team_rewards[i]))  # fmt: skip
    return [(r.metrics(), r.timeseries()) for r in recorders]


# -- the comparison -------------------------------------------------------------------------


def plan(
    scenario: Scenario, policies: Sequence[str], schemes: Sequence[str], episodes: int, seed: int
) -> tuple[list[Job], list[tuple[str, str]]]:
    """The jobs of a comparison, and the (policy, scheme) pairs it leaves out.

    Every policy is built once here, so a bad spec, a scheme it cannot run alone, or a model
    that does not fit ``scenario`` fails before any episode. A centralised-only policy is
    skipped in the decentralised scheme when both schemes are asked for (and refused when
    only the decentralised one is).

    Args:
        scenario: the validated scenario.
        policies: the policy specs, in order.
        schemes: the schemes to run, ``"decentralised"`` and/or ``"centralised"``.
        episodes: episodes per policy and scheme.
        seed: the base seed; episode ``k`` uses the environment seed ``seed + k``.

    Returns:
        ``(jobs, skipped)``: every :class:`Job` (policy by policy, scheme by scheme, episode
        by episode), and the ``(policy, scheme)`` pairs skipped.

    Raises:
        ExperimentError: a spec that cannot be built, or a policy that cannot run
            ``scenario`` in a scheme.

    Example:
        >>> scenario = load_scenario("environment_encoding_study_corrected",
        ...                          {"targets.count": 4, "horizon_steps": 5})
        >>> jobs, skipped = plan(scenario, ["greedy", "coordinated_greedy"],
        ...                      ["decentralised", "centralised"], episodes=2, seed=10)
        >>> len(jobs), jobs[1], skipped
        (6, Job(policy='greedy', scheme='decentralised', episode=1, seed=11),
         [('coordinated_greedy', 'decentralised')])
    """
    jobs: list[Job] = []
    skipped: list[tuple[str, str]] = []
    for policy in policies:
        try:
            instance = make_policy(policy)
            for scheme in schemes:
                if (
                    len(schemes) > 1
                    and scheme == "decentralised"
                    and getattr(instance, "centralised_only", False)
                ):
                    skipped.append((policy, scheme))
                    continue
                check_policy(instance, policy, scenario, scheme)
                jobs.extend(Job(policy, scheme, k, seed + k) for k in range(episodes))
        except PolicyError as exc:
            raise ExperimentError(str(exc)) from None
    return jobs, skipped


def _episode_job(scenario_dict: dict, job: Job) -> tuple[Job, dict, dict]:
    t0 = time.perf_counter()
    scenario = load_scenario(scenario_dict)
    try:
        metrics, series = run_episode(scenario, job.policy, job.scheme, job.seed)
    except Exception as exc:
        raise EpisodeError(
            f"policy {job.policy!r} ({job.scheme}) failed in episode {job.episode} "
            f"(environment seed {job.seed}): {type(exc).__name__}: {exc}"
        ) from exc
    metrics["wall_time_s"] = time.perf_counter() - t0
    return job, metrics, series


def _batch_job(scenario_dict: dict, jobs: list[Job]) -> list[tuple[Job, dict, dict]]:
    """Episodes of one policy and scheme as one batch (:func:`run_episodes`)."""
    t0 = time.perf_counter()
    scenario = load_scenario(scenario_dict)
    first = jobs[0]
    try:
        results = run_episodes(scenario, first.policy, first.scheme, [j.seed for j in jobs])
    except Exception as exc:
        raise EpisodeError(
            f"policy {first.policy!r} ({first.scheme}) failed in the batch of episodes "
            f"{jobs[0].episode}..{jobs[-1].episode}: {type(exc).__name__}: {exc}"
        ) from exc
    per_episode = (time.perf_counter() - t0) / len(jobs)
    out = []
    for job, (metrics, series) in zip(jobs, results, strict=True):
        metrics["wall_time_s"] = per_episode
        out.append((job, metrics, series))
    return out


def _batches(jobs: list[Job], size: int) -> list[list[Job]]:
    """``jobs`` in runs of at most ``size`` of one policy and scheme (in order)."""
    out: list[list[Job]] = []
    for job in jobs:
        if (
            out
            and len(out[-1]) < size
            and out[-1][0].policy == job.policy
            and (out[-1][0].scheme == job.scheme)
        ):
            out[-1].append(job)
        else:
            out.append([job])
    return out


def _write(writer: rundir.EpisodeWriter, job: Job, metrics: dict, series: dict) -> None:
    writer.write(job.policy, job.scheme, job.episode, job.seed, metrics, series)


def compare(
    scenario: Scenario,
    policies: Sequence[str],
    schemes: Sequence[str],
    episodes: int,
    seed: int,
    out_dir: str | Path,
    workers: int = 1,
    command: Iterable[str] = (),
    progress: bool = True,
    backend: str = "local",
    address: str | None = None,
    batch: int = 1,
) -> dict[str, Any]:
    """Run a paired Monte Carlo comparison into ``out_dir``, then write its report.

    Every policy plays ``episodes`` episodes in every scheme; episode ``k`` of every policy
    uses the environment seed ``seed + k`` (the same initial catalogue: a paired comparison).
    Each finished episode is written at once to ``out_dir/episodes.jsonl`` (its time series
    first, to ``out_dir/timeseries/``), so running the same call again resumes: finished
    episodes are skipped and a corrupt trailing line is run again. At the end
    :func:`~ssa_marl.experiments.report.write_report` writes ``summary.csv``, the figures and
    ``report.md``. The episodes and their rows are the same whatever the backend, the number
    of workers and ``batch``.

    Args:
        scenario: the validated scenario.
        policies: the policy specs.
        schemes: the schemes to run, ``"decentralised"`` and/or ``"centralised"``.
        episodes: episodes per policy and scheme (>= 1).
        seed: the base environment seed.
        out_dir: the run directory (created if missing; a directory of another run, with a
            different scenario or seed, is refused).
        workers: processes (``local``) or CPUs of the local Ray instance (``ray``), >= 1.
        command: the command line to record in ``config.yaml``.
        progress: show a tqdm progress bar.
        backend: ``"local"`` (this machine's processes) or ``"ray"`` (episodes as Ray tasks;
            :mod:`ssa_marl.experiments.backends`).
        address: ``ray`` only: the cluster to join (``"auto"``, ``"ray://host:10001"``);
            ``None`` starts a local Ray instance of ``workers`` CPUs.
        batch: up to this many episodes of a policy and scheme played at once in one batched
            world (:func:`run_episodes`): the same rows again, fewer numpy calls (>= 1).

    Returns:
        ``{"report": Path of report.md, "ran": episodes run now, "skipped_finished":
        episodes already in the directory, "unsupported": [(policy, scheme) skipped]}``.

    Raises:
        ExperimentError: a bad scheme, count or backend, a policy that cannot run, or an
            ``out_dir`` holding another run.
        EpisodeError: a policy or the environment failed in an episode (the episodes
            finished before it are kept).

    Example:
        >>> import tempfile
        >>> scenario = load_scenario("environment_encoding_study_corrected",
        ...                          {"targets.count": 4, "horizon_steps": 5})
        >>> out = tempfile.mkdtemp()
        >>> result = compare(scenario, ["greedy"], ["decentralised"], episodes=2, seed=0,
        ...                  out_dir=out, progress=False)
        >>> result["ran"], result["skipped_finished"], result["unsupported"], result["report"].name
        (2, 0, [], 'report.md')
        >>> sorted(p.name for p in Path(out).iterdir())
        ['config.yaml', 'episodes.jsonl', 'figures', 'report.md', 'summary.csv', 'timeseries']
    """
    for s in schemes:
        check_scheme(s, ExperimentError)
    if episodes < 1 or workers < 1 or batch < 1:
        raise ExperimentError("--episodes, --workers and --batch must be >= 1")
    try:
        check_backend(backend, address)
    except BackendError as exc:
        raise ExperimentError(str(exc)) from None
    jobs, unsupported = plan(scenario, policies, schemes, episodes, seed)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    scenario_dict = scenario.to_dict()
    config = {
        "command": list(command),
        "scenario": scenario_dict,
        "policies": list(policies),
        "scheme": "both" if len(schemes) == 2 else schemes[0],
        "schemes": list(schemes),
        "episodes": episodes,
        "seed": seed,
    }
    try:
        rundir.write_config(out, config)
    except rundir.RunDirError as exc:
        raise ExperimentError(str(exc)) from None
    finished = rundir.finished_episodes(out)
    todo = [j for j in jobs if j.key not in finished]
    bar = progress_bar(len(jobs), len(jobs) - len(todo), progress)
    try:
        with rundir.EpisodeWriter(out) as writer:
            fn: Callable[..., Any]
            units: list[tuple[dict, Job]] | list[tuple[dict, list[Job]]]
            if batch == 1:
                fn, units = _episode_job, [(scenario_dict, job) for job in todo]
            else:
                fn, units = _batch_job, [(scenario_dict, chunk) for chunk in _batches(todo, batch)]
            for result in run_jobs(fn, units, backend=backend, workers=workers, address=address):
                for done in result if batch > 1 else [result]:
                    _write(writer, *done)
                    bar.update(1)
    finally:
        bar.close()
    from ssa_marl.experiments.report import write_report

    report = write_report(out)
    return {
        "report": report,
        "ran": len(todo),
        "skipped_finished": len(jobs) - len(todo),
        "unsupported": unsupported,
    }


class _NoBar:
    """A progress bar that shows nothing."""

    def update(self, n: int) -> None:
        pass

    def close(self) -> None:
        pass


def progress_bar(
    total: int, initial: int, enabled: bool, desc: str = "compare", unit: str = "episode"
):
    """A progress bar of ``total`` units, ``initial`` of them already done.

    Args:
        total: units of the whole run.
        initial: units already done (finished episodes of a resumed run).
        enabled: ``False`` gives a bar that shows nothing.
        desc: the bar's label.
        unit: the name of one unit.

    Returns:
        A ``tqdm`` bar, or (not ``enabled``) an object with the same ``update(n)`` and
        ``close()`` that shows nothing.

    Example:
        >>> bar = progress_bar(total=3, initial=1, enabled=False)
        >>> bar.update(2)
        >>> bar.close()
    """
    if not enabled:
        return _NoBar()
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, unit=unit, desc=desc, dynamic_ncols=True)


# -- reward calibration (Sec. 5.5.5: the z-score coefficients of the reward components) -------


def calibrate_reward(
    scenario: Scenario,
    policies: Sequence[str] = ("greedy", "random"),
    episodes: int = 1,
    seed: int = 0,
) -> dict[str, dict[str, float]]:
    """The z-score coefficients of the reward components: the mean and standard deviation of
    each component's raw network value over the steps of ``episodes`` episodes of each
    policy (decentralised), pooled.

    This is the dissertation's calibration (Sec. 5.5.5, from a greedy and a random episode)
    that gave the coefficients of its Table 5.6 (those of the encoding study); the combined
    reward is then the sum of ``(r_i - mean_i) / std_i`` (Eq. 5.24).

    Args:
        scenario: the validated scenario whose reward components are measured.
        policies: the policy specs to play.
        episodes: episodes per policy; episode ``k`` uses the environment seed ``seed + k``.
        seed: the base environment seed.

    Returns:
        ``{component: {"mean": m, "std": s, "samples": count}}``, one entry per reward
        component of ``scenario``, in its order; ``std`` is the population one (``ddof=0``).

    Raises:
        PolicyError: a policy spec that cannot be built or cannot decentralise.

    Example:
        >>> scenario = load_scenario("environment_encoding_study_corrected",
        ...                          {"targets.count": 4, "horizon_steps": 5})
        >>> coefficients = calibrate_reward(scenario, ["greedy", "random"], episodes=1)
        >>> list(coefficients)
        ['median_trace_sigmoid', 'custody_fraction', 'information_gain']
        >>> coefficients["custody_fraction"]["samples"]
        10
    """
    samples: dict[str, list[float]] = {c.name: [] for c in scenario.reward.components}

    def collect(env: SSAParallelEnv, _actions) -> None:
        for name, value in env.last_reward_components.items():
            samples[name].append(value)

    for policy in policies:
        for k in range(episodes):
            run_episode(scenario, policy, "decentralised", seed + k, on_step=collect)
    return {
        name: {"mean": float(np.mean(v)), "std": float(np.std(v)), "samples": len(v)}
        for name, v in samples.items()
    }


def calibrated_scenario(scenario: Scenario, coefficients: dict[str, dict[str, float]]) -> dict:
    """A copy of ``scenario`` (as a mapping) whose reward z-scores its components with the
    given coefficients (``combine: zscore``); a standard deviation of 0 becomes 1.

    Args:
        scenario: the validated scenario.
        coefficients: ``{component: {"mean": m, "std": s, ...}}`` for every reward component
            (what :func:`calibrate_reward` returns).

    Returns:
        The scenario mapping (:meth:`~ssa_marl.scenario.Scenario.to_dict`) with the ``mean``
        and ``std`` of each reward component set and ``reward.combine`` ``"zscore"``; it loads
        with :func:`~ssa_marl.scenario.load_scenario` and writes as YAML.

    Example:
        >>> scenario = load_scenario("environment_encoding_study_corrected",
        ...                          {"targets.count": 4, "horizon_steps": 5})
        >>> coefficients = {c.name: {"mean": 0.5, "std": 0.0} for c in scenario.reward.components}
        >>> data = calibrated_scenario(scenario, coefficients)
        >>> data["reward"]["combine"], data["reward"]["components"][0]["std"]
        ('zscore', 1.0)
        >>> load_scenario(data).reward.components[1].mean
        0.5
    """
    data = scenario.to_dict()
    for comp in data["reward"]["components"]:
        c = coefficients[comp["name"]]
        comp["mean"] = c["mean"]
        comp["std"] = c["std"] if c["std"] > 0 else 1.0
    data["reward"]["combine"] = "zscore"
    return data
