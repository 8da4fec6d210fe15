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
    policy: str
    scheme: str
    episode: int
    seed: int  # environment seed: base seed + episode (paired across policies)

    @property
    def key(self) -> tuple[str, str, int]:
        return (self.policy, self.scheme, self.episode)


def policy_seed(seed: int, policy: str, scheme: str) -> np.random.SeedSequence:
    """Seed of a policy's own randomness: independent of the environment's, fixed per job."""
    return np.random.SeedSequence([seed, zlib.crc32(f"{policy}/{scheme}".encode())])


def seeded_policies(
    policy: str, scenario: Scenario, scheme: str, seed: int, num_sensors: int, check: bool = True
):
    """The policy instances of one episode, each reset with its own stream of
    :func:`policy_seed`: one per sensor (decentralised, a list) or one (centralised).
    ``check``: :func:`~policies.check_policy` first (:class:`~policies.PolicyError`)."""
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
    """Play one episode of the policy spec ``policy``; returns ``(metrics, time series)``.
    ``on_step(env, actions)`` is called after every step (for traces and rendering).
    :class:`~policies.PolicyError` if the policy cannot run ``scenario`` in ``scheme``."""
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
    recorder.start(penv.world)
    while penv.agents:
        mask = penv.mask  # rebuilt (a new array) by every step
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
    observations, masks and infos, so the same results, episode by episode (tested)."""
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
        live = np.flatnonzero(engine.running)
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
    """All jobs, and the (policy, scheme) pairs skipped because the policy is centralised only
    (with both schemes asked for). Every policy is built once here, so a bad spec, a scheme it
    cannot run alone, or a model that does not fit ``scenario`` fails before any episode."""
    jobs, skipped = [], []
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
    """Run the comparison into ``out_dir`` (resuming), then write the report. ``backend``:
    ``local`` (``workers`` processes) or ``ray`` (episodes as Ray tasks on a local instance of
    ``workers`` CPUs, or on the cluster at ``address``; :mod:`ssa_marl.experiments.backends`). The
    episodes and their rows are the same whatever the backend and the number of workers.
    ``batch > 1`` plays up to that many episodes of a policy at once in one batched world
    (:func:`run_episodes`): the same rows again, fewer numpy calls.

    Returns ``{"report": path, "ran": n, "skipped_finished": n, "unsupported": [...]}``.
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
    def update(self, n: int) -> None:
        pass

    def close(self) -> None:
        pass


def progress_bar(
    total: int, initial: int, enabled: bool, desc: str = "compare", unit: str = "episode"
):
    """A tqdm bar (or one that shows nothing)."""
    if not enabled:
        return _NoBar()
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, unit=unit, desc=desc, dynamic_ncols=True)


# -- reward calibration (Sec. 5.5.5) ----------------------------------------------------------


def calibrate_reward(
    scenario: Scenario,
    policies: Sequence[str] = ("greedy", "random"),
    episodes: int = 1,
    seed: int = 0,
) -> dict[str, dict[str, float]]:
    """Mean and standard deviation of each reward component's raw network value over the steps
    of ``episodes`` episodes of each policy (decentralised), pooled (Sec. 5.5.5, Table 5.6)."""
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
    """A copy of ``scenario`` (as a mapping) with ``combine: zscore`` and the coefficients."""
    data = scenario.to_dict()
    for comp in data["reward"]["components"]:
        c = coefficients[comp["name"]]
        comp["mean"] = c["mean"]
        comp["std"] = c["std"] if c["std"] > 0 else 1.0
    data["reward"]["combine"] = "zscore"
    return data
