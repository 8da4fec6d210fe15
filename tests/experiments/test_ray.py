"""The Ray backend on a local cluster: the same rows as the local backend, worker loss, errors.

Skipped without the ``ray`` extra. All Ray tests share one xdist group (one Ray instance at a
time on the 2 cores).
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

ray = pytest.importorskip("ray")

from ssa_marl.cli import main  # noqa: E402
from ssa_marl.errors import BackendError  # noqa: E402
from ssa_marl.experiments import EpisodeError, ExperimentError, compare  # noqa: E402
from ssa_marl.experiments.backends import run_jobs  # noqa: E402
from ssa_marl.scenario import load_scenario  # noqa: E402

pytestmark = pytest.mark.xdist_group("ray")
HELPERS = Path(__file__).parents[1] / "helpers"
TINY = {"targets.count": 8, "horizon_steps": 12}


@pytest.fixture(scope="module")
def marker(tmp_path_factory) -> Path:
    """A local Ray instance of 2 CPUs for the module; returns the crash marker its workers see."""
    path = tmp_path_factory.mktemp("ray") / "crashed"
    env = {"PYTHONPATH": str(HELPERS), "SSA_MARL_TEST_CRASH_MARKER": str(path)}
    ray.init(
        num_cpus=2, include_dashboard=False, log_to_driver=False, runtime_env={"env_vars": env}
    )
    yield path
    ray.shutdown()


def test_ray_workers_use_the_drivers_kernels(monkeypatch):
    """Ray started here (before the module's instance) passes the kernel choice to its workers,
    as on a cluster, where they do not inherit the driver's environment."""
    pytest.importorskip("numba")
    from ssa_marl.physics import kernels

    monkeypatch.setenv("SSA_MARL_KERNEL", kernels.kernel())  # as it was, after the test
    previous = kernels.set_kernel("numba")
    monkeypatch.delenv("SSA_MARL_KERNEL")  # only Ray's runtime environment can carry it
    try:
        assert list(run_jobs(kernels.kernel, [(), ()], backend="ray", workers=1)) == ["numba"] * 2
    finally:
        kernels.set_kernel(previous)


def rows(out: Path) -> dict:
    table = {}
    for line in (out / "episodes.jsonl").read_text().splitlines():
        row = json.loads(line)
        row.pop("wall_time_s")
        table[(row["policy"], row["scheme"], row["episode"])] = row
    return table


def test_ray_gives_the_local_rows_whatever_the_workers(marker, tmp_path):
    scenario = load_scenario("action_masking_study_corrected", TINY)
    kwargs = dict(episodes=3, seed=5, progress=False)
    policies, schemes = ["random", "greedy", "coordinated_greedy"], ["decentralised", "centralised"]
    compare(scenario, policies, schemes, out_dir=tmp_path / "local", **kwargs)
    compare(scenario, policies, schemes, out_dir=tmp_path / "ray", backend="ray", **kwargs)
    compare(
        scenario, policies, schemes, out_dir=tmp_path / "ray1", backend="ray", workers=1, **kwargs
    )
    local = rows(tmp_path / "local")
    assert len(local) == 15  # coordinated_greedy is centralised only
    assert rows(tmp_path / "ray") == local == rows(tmp_path / "ray1")
    assert (tmp_path / "ray" / "report.md").exists()


def test_a_worker_killed_mid_episode_costs_one_retry(marker, tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(HELPERS))  # the driver builds the policy too
    scenario = load_scenario("action_masking_study_corrected", TINY)
    kwargs = dict(episodes=4, seed=3, progress=False)
    policies = ["crashing:CrashOnceGreedy", "greedy"]
    assert not marker.exists()
    compare(
        scenario, policies, ["decentralised"], out_dir=tmp_path / "ray", backend="ray", **kwargs
    )
    assert marker.exists()  # a worker did die
    monkeypatch.setenv("SSA_MARL_TEST_CRASH_MARKER", str(marker))  # exists: no crash here
    compare(scenario, policies, ["decentralised"], out_dir=tmp_path / "local", **kwargs)
    assert rows(tmp_path / "ray") == rows(tmp_path / "local")
    assert len(rows(tmp_path / "ray")) == 8


def test_an_error_in_a_task_is_raised_as_itself_after_the_others(marker, monkeypatch):
    monkeypatch.syspath_prepend(str(HELPERS))
    from crashing import fail_on_two

    seen = []
    with pytest.raises(EpisodeError, match="episode 2 failed"):
        for value in run_jobs(fail_on_two, [(i,) for i in range(4)], backend="ray", workers=2):
            seen.append(value)
    assert 2 not in seen and set(seen) <= {0, 1, 3}


def test_after_an_error_the_running_jobs_finish_and_no_other_starts(marker, monkeypatch):
    """Job 1 is running when job 0 fails: it is yielded, not interrupted; jobs 2 and 3 never
    start (the module's instance has 2 CPUs: two tasks in flight). Without ``ray.cancel``:
    Ray 2.60's cancel races with a task that is finishing and can abort the driver."""
    monkeypatch.syspath_prepend(str(HELPERS))
    from crashing import fail_first

    cancelled = []
    monkeypatch.setattr(ray, "cancel", lambda *args, **kwargs: cancelled.append(args))
    flag = str(marker.parent / "failed")
    seen = []
    with pytest.raises(EpisodeError, match="episode 0 failed"):
        for value in run_jobs(fail_first, [(i, flag) for i in range(4)], backend="ray"):
            seen.append(value)
    assert seen == [1] and cancelled == []


def test_the_cli_runs_on_ray_and_refuses_bad_backends(marker, tmp_path, capsys):
    out = tmp_path / "cli"
    args = ["compare", "action_masking_study_corrected", "--policies", "greedy", "--episodes",
            "2", "--set", "targets.count=6", "--set", "horizon_steps=5", "--scheme",
            "decentralised", "--out", str(out), "--quiet"]  # fmt: skip
    assert main([*args, "--backend", "ray"]) == 0
    assert len(rows(out)) == 2
    assert main([*args, "--backend", "ray"]) == 0  # resumes: nothing left to run
    assert "ran 0 episodes (2 already finished)" in capsys.readouterr().out
    with pytest.raises(ExperimentError, match="--address applies to --backend ray only"):
        compare(load_scenario("action_masking_study_corrected", TINY), ["greedy"],
                ["decentralised"], 1, 0, tmp_path / "x", address="auto")  # fmt: skip
    with pytest.raises(BackendError, match="--backend must be one of local, ray"):
        list(run_jobs(print, [(0,)], backend="dask"))
