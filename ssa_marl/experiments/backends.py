"""Where independent jobs run: this machine's process pool (``local``) or a Ray cluster (``ray``).

:func:`run_jobs` calls ``fn(*args)`` for each item of ``jobs`` and yields the results as they
finish (in completion order), so a caller can write each one at once and lose nothing when a
later job fails or the run is interrupted.

* ``local``: one process, or a ``ProcessPoolExecutor`` of ``workers`` processes.
* ``ray``: each job is a Ray task (one CPU). With no ``address`` a local Ray instance of
  ``workers`` CPUs is started and stopped; ``address="auto"`` or ``"ray://host:10001"`` joins a
  running cluster (and leaves it running). A task whose worker process dies is run again (up to
  :data:`RAY_RETRIES` times; Ray's own task retry), so a lost worker costs one job, not the run.
  An exception raised by ``fn`` is not retried: it is re-raised here as itself.

Only this module and the Ray adapters (:mod:`ssa_marl.rllib`, the sweep's Tune runner) import
``ray``, which comes with the ``ray`` extra (``pip install -e '.[ray]'``).
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
from collections.abc import Callable, Iterable, Iterator, Sequence
from typing import Any

from ssa_marl.errors import BackendError
from ssa_marl.physics.kernels import kernel

BACKENDS = ("local", "ray")
RAY_RETRIES = 3
"""Times a Ray task is run again after its worker process died."""


def check_backend(backend: str, address: str | None = None) -> None:
    """:class:`BackendError` unless ``backend`` can run (Ray installed for ``ray``)."""
    if backend not in BACKENDS:
        raise BackendError(f"--backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    if address is not None and backend != "ray":
        raise BackendError("--address applies to --backend ray only")
    if backend == "ray":
        import_ray()


def import_ray() -> Any:
    try:
        import ray
    except ImportError:
        raise BackendError(
            "--backend ray needs Ray: pip install -e '.[ray]' (the ray extra)"
        ) from None
    return ray


@contextlib.contextmanager
def ray_session(address: str | None = None, workers: int | None = None) -> Iterator[Any]:
    """Ray, initialised for the block: joins ``address``, or starts a local instance of
    ``workers`` CPUs; an instance already initialised by the caller is used as it is."""
    ray = import_ray()
    if ray.is_initialized():
        yield ray
        return
    options: dict[str, Any] = {
        "log_to_driver": False,
        "include_dashboard": False,
        # The workers use the driver's kernels, on this machine or on a cluster's other nodes.
        "runtime_env": {"env_vars": {"SSA_MARL_KERNEL": kernel()}},
    }
    if address is None:
        options["num_cpus"] = workers
    else:
        options["address"] = address
    ray.init(**options)
    try:
        yield ray
    finally:
        ray.shutdown()


def run_jobs(
    fn: Callable[..., Any],
    jobs: Sequence[tuple],
    *,
    backend: str = "local",
    workers: int = 1,
    address: str | None = None,
) -> Iterator[Any]:
    """Yield ``fn(*args)`` for every ``args`` in ``jobs``, in completion order (module doc).
    The first exception of a job is raised after the jobs already running have finished and
    been yielded; jobs not yet started are cancelled."""
    check_backend(backend, address)
    if not jobs:
        return
    if backend == "ray":
        yield from _run_ray(fn, jobs, address, workers)
    elif workers == 1 or len(jobs) == 1:
        for args in jobs:
            yield fn(*args)
    else:
        yield from _run_pool(fn, jobs, workers)


def _run_pool(fn: Callable[..., Any], jobs: Iterable[tuple], workers: int) -> Iterator[Any]:
    with cf.ProcessPoolExecutor(max_workers=workers) as pool:
        futures = [pool.submit(fn, *args) for args in jobs]
        failure: BaseException | None = None
        try:
            for future in cf.as_completed(futures):
                try:
                    result = future.result()
                except cf.CancelledError:
                    continue
                except Exception as exc:  # keep what the running ones finish
                    failure = failure or exc
                    for f in futures:
                        f.cancel()
                    continue
                yield result
        except BaseException:
            for f in futures:
                f.cancel()
            raise
        if failure is not None:
            raise failure


def _run_ray(
    fn: Callable[..., Any], jobs: Sequence[tuple], address: str | None, workers: int
) -> Iterator[Any]:
    with ray_session(address, workers) as ray:
        task = ray.remote(num_cpus=1, max_retries=RAY_RETRIES, retry_exceptions=False)(fn)
        pending = [task.remote(*args) for args in jobs]
        failure: BaseException | None = None
        try:
            while pending:
                done, pending = ray.wait(pending, num_returns=1)
                try:
                    result = ray.get(done[0])
                except ray.exceptions.TaskCancelledError:
                    continue
                except ray.exceptions.RayTaskError as exc:  # fn raised: re-raise its exception
                    failure = failure or exc.as_instanceof_cause()
                    for ref in pending:
                        ray.cancel(ref)
                    continue
                yield result
        except BaseException:
            for ref in pending:
                ray.cancel(ref, force=True)
            raise
        if failure is not None:
            raise failure
