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
import itertools
from collections.abc import Callable, Iterable, Iterator, Sequence
from typing import Any

from ssa_marl.errors import BackendError
from ssa_marl.physics.kernels import kernel

BACKENDS = ("local", "ray")
RAY_RETRIES = 3
"""Times a Ray task is run again after its worker process died."""


def check_backend(backend: str, address: str | None = None) -> None:
    """Check that ``backend`` can run here, before any job starts.

    Args:
        backend: ``"local"`` or ``"ray"`` (:data:`BACKENDS`).
        address: the Ray cluster to join (``"auto"``, ``"ray://host:10001"``), or ``None``;
            only meaningful with ``backend="ray"``.

    Raises:
        BackendError: an unknown ``backend``, an ``address`` without ``backend="ray"``, or
            ``"ray"`` without Ray installed (the ``ray`` extra).

    Example:
        >>> check_backend("local")
        >>> check_backend("gpu")
        Traceback (most recent call last):
        ...
        ssa_marl.errors.BackendError: --backend must be one of local, ray, got 'gpu'
        >>> check_backend("local", address="auto")
        Traceback (most recent call last):
        ...
        ssa_marl.errors.BackendError: --address applies to --backend ray only
    """
    if backend not in BACKENDS:
        raise BackendError(f"--backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    if address is not None and backend != "ray":
        raise BackendError("--address applies to --backend ray only")
    if backend == "ray":
        import_ray()


def import_ray() -> Any:
    """Import Ray, or say how to install it.

    Returns:
        The ``ray`` module.

    Raises:
        BackendError: Ray is not installed (it comes with the ``ray`` extra,
            ``pip install -e '.[ray]'``).

    Example:
        >>> try:
        ...     name = import_ray().__name__
        ... except BackendError as exc:  # without the ray extra: the way to install it
        ...     name = "ray" if "pip install -e '.[ray]'" in str(exc) else str(exc)
        >>> name
        'ray'
    """
    try:
        import ray
    except ImportError:
        raise BackendError(
            "--backend ray needs Ray: pip install -e '.[ray]' (the ray extra)"
        ) from None
    return ray


@contextlib.contextmanager
def ray_session(address: str | None = None, workers: int | None = None) -> Iterator[Any]:
    """A context manager giving Ray, initialised for the ``with`` block.

    On entry it joins the cluster at ``address``, or (no ``address``) starts a local Ray
    instance of ``workers`` CPUs, and on exit shuts that instance or connection down. A Ray
    already initialised by the caller is used as it is and left running. The workers get the
    driver's physics kernel (``SSA_MARL_KERNEL``), so every node computes the same way.

    Args:
        address: the cluster to join (``"auto"``, ``"ray://host:10001"``), or ``None`` for a
            local instance.
        workers: CPUs of the local instance (ignored with ``address``); ``None``: Ray's
            default, every CPU of the machine.

    Yields:
        The initialised ``ray`` module.

    Raises:
        BackendError: Ray is not installed (raised on entering the block).

    Example:
        Building the context manager starts nothing; entering it starts Ray (seconds), so
        this example only builds it:

        >>> session = ray_session(workers=2)
        >>> hasattr(session, "__enter__") and hasattr(session, "__exit__")
        True
    """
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
    """Run ``fn(*args)`` for every ``args`` in ``jobs`` and yield the results as they finish.

    ``local`` with one worker (or one job) runs the jobs in this process, in order; with more
    it uses a ``ProcessPoolExecutor`` of ``workers`` processes (``fn`` and its arguments must
    pickle). ``ray`` runs each job as a one-CPU Ray task, on a local instance of ``workers``
    CPUs or on the cluster at ``address``; a task whose worker process died is run again up
    to :data:`RAY_RETRIES` times. The first exception raised by ``fn`` is re-raised (as
    itself) after the jobs already running have finished and been yielded; jobs not yet
    started never start (``ray`` keeps as many tasks in flight as the cluster has CPUs).

    Args:
        fn: the job function (a module-level function, to be picklable).
        jobs: the argument tuples, one per job.
        backend: ``"local"`` or ``"ray"``.
        workers: processes (``local``) or CPUs of the local Ray instance (``ray``).
        address: the Ray cluster to join (``ray`` only), or ``None``.

    Yields:
        ``fn(*args)`` of each job, in completion order (``jobs`` order in one process).

    Raises:
        BackendError: ``backend`` or ``address`` cannot run here (:func:`check_backend`);
            raised when the iteration starts.
        Exception: whatever ``fn`` raised first.

    Example:
        >>> list(run_jobs(pow, [(2, 3), (3, 2)]))
        [8, 9]
        >>> sorted(run_jobs(divmod, [(7, 2), (9, 4)], workers=1))
        [(2, 1), (3, 1)]
    """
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
        # As many tasks in flight as the cluster has CPUs: each submitted task runs at once, so
        # after a failure the ones running finish and nothing else starts. No ray.cancel on
        # that path: it races with a finishing task and can abort the driver (Ray's "Tried to
        # complete task that was not pending", seen here with 2.60).
        window = max(1, int(ray.cluster_resources().get("CPU", 1)))
        queue = iter(jobs)
        pending = [task.remote(*args) for args in itertools.islice(queue, window)]
        failure: BaseException | None = None
        try:
            while pending:
                done, pending = ray.wait(pending, num_returns=1)
                try:
                    result = ray.get(done[0])
                except ray.exceptions.RayTaskError as exc:  # fn raised: re-raise its exception
                    failure = failure or exc.as_instanceof_cause()
                    continue
                if failure is None:
                    pending += [task.remote(*args) for args in itertools.islice(queue, 1)]
                yield result
        except BaseException:  # interrupted, or the caller stopped iterating
            for ref in pending:
                ray.cancel(ref, force=True)
            raise
        if failure is not None:
            raise failure
