"""Monte Carlo comparisons of tasking policies in the decentralised and centralised schemes
(``ssa-marl compare``).

:func:`compare` runs ``policies x schemes x episodes`` in worker processes or on Ray. Episode
``k`` of every policy uses the environment seed ``seed + k``, so all policies face the same
initial catalogues (a paired comparison). Each finished episode is appended at once to
``DIR/episodes.jsonl`` (its time series first, atomically, to ``DIR/timeseries/``); re-running
the same command skips finished episodes and redoes a corrupt trailing line.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ssa_marl.errors import BackendError, EpisodeError, ExperimentError
from ssa_marl.experiments import rundir
from ssa_marl.experiments.backends import check_backend, run_jobs
from ssa_marl.experiments.episodes import run_episode, run_episodes
from ssa_marl.policies import PolicyError, check_policy, make_policy
from ssa_marl.scenario import Scenario, load_scenario
from ssa_marl.scenario.sampling import catalogue_pool
from ssa_marl.types import check_scheme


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
        "unsupported": [[p, s] for p, s in unsupported],  # centralised-only policies
    }
    if scenario.targets.tle_file is not None:  # what the catalogue could not serve, by name
        _, left_out = catalogue_pool(scenario)
        config["left_out_element_sets"] = [
            f"{t.name} ({t.catalogue_number}), line {t.line}" for t in left_out
        ]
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
