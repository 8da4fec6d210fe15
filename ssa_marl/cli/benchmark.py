"""``ssa-marl benchmark``: the benchmark tasks as paired comparisons, and the leaderboard."""

from __future__ import annotations

import argparse
import sys

from ssa_marl.cli.arguments import (
    backend_arguments,
    command,
    policy_list,
    positive_int,
    trust_argument,
)
from ssa_marl.errors import UsageError

DEFAULT_POLICIES = "random,greedy,coordinated_greedy,forecast_greedy,assignment"
"""The policies ``benchmark`` compares unless told otherwise: the baselines and the planners."""


def cmd_benchmark(args: argparse.Namespace) -> int:
    """``ssa-marl benchmark``: every task of ``--tasks`` (:data:`ssa_marl.experiments.tasks.
    TASKS`; with ``--splits`` their held-out splits too) as a paired comparison of ``--policies``
    in both schemes into ``--out DIR/<task>``, then ``DIR/leaderboard.md``, ``.csv`` and ``.png``
    (:func:`ssa_marl.experiments.benchmark.benchmark`); re-running resumes. ``--list`` prints
    the tasks.

    Args:
        args: the parsed arguments (``tasks``, ``policies``, ``episodes``, ``splits``,
            ``workers``, ``backend``, ``address``, ``batch``, ``out``, ``quiet``, ``list``).

    Returns:
        The exit status: 0; 1 when an episode failed (the finished ones are kept); 130 when
        interrupted.

    Raises:
        UsageError: no ``--out`` without ``--list``, or an empty policy list.
        ExperimentError: an unknown task, a policy that cannot run, or an output directory of
            another run.

    Example:
        >>> from ssa_marl.cli import main
        >>> main(["benchmark", "--list"])  # doctest: +ELLIPSIS
        masking-v1 ...
        0
    """
    from ssa_marl.experiments import EpisodeError
    from ssa_marl.experiments.benchmark import benchmark
    from ssa_marl.experiments.tasks import TASKS, task_table

    if args.list:
        for row in task_table():
            print(
                f"{row['task']:34s} {row['scenario']:38s} {row['metric']:26s} {row['description']}"
            )
        return 0
    if args.out is None:
        raise UsageError("--out DIR is required (or --list)")
    try:
        tasks = [t.strip() for t in args.tasks.split(",") if t.strip()]
        result = benchmark(
            list(TASKS) if tasks == ["all"] else tasks,
            policy_list(args.policies, args.trust_models),
            args.episodes,
            args.out,
            splits=args.splits,
            workers=args.workers,
            backend=args.backend,
            address=args.address,
            batch=args.batch,
            progress=not args.quiet,
            command=["ssa-marl", *sys.argv[1:]],
        )
    except EpisodeError as exc:
        print(f"ssa-marl benchmark: error: {exc}\nfinished episodes are kept in {args.out}; "
              "re-run the same command to resume", file=sys.stderr)  # fmt: skip
        return 1
    except KeyboardInterrupt:
        print(f"interrupted: re-run the same command to resume {args.out}", file=sys.stderr)
        return 130
    print(f"ran {result['ran']} episodes ({result['skipped_finished']} already finished)")
    print(f"leaderboard: {result['leaderboard']}")
    return 0


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add the ``benchmark`` subcommand of ``ssa-marl``, run by :func:`cmd_benchmark`.

    Args:
        sub: the subcommands of the ``ssa-marl`` parser.
    """
    p = command(
        sub,
        "benchmark",
        help="the benchmark tasks, paired, with a leaderboard",
        description="Run every task of --tasks (with --splits its held-out variants too) as a "
        "paired comparison of --policies in both schemes into DIR/<task>/ (the reports of "
        "compare), then DIR/leaderboard.md, .csv and .png: a normalised score per task (0 "
        "random, 1 the best planner) and paired differences with bootstrap 95 % intervals. "
        "Re-running resumes. Tasks: docs/benchmark.md.",
    )
    p.add_argument("--tasks", default="all", help="comma-separated task names, or all")
    p.add_argument(
        "--policies", default=DEFAULT_POLICIES, help="comma-separated policy specs, as compare's"
    )
    trust_argument(p)
    p.add_argument("--episodes", type=positive_int, default=100,
                   help="paired episodes per task, policy and scheme")  # fmt: skip
    p.add_argument("--splits", action="store_true", help="also the held-out splits")
    p.add_argument("--workers", type=positive_int, default=2, help="processes (local) or Ray CPUs")
    backend_arguments(p)
    p.add_argument("--batch", type=positive_int, default=1, metavar="E",
                   help="episodes of a policy stepped at once in one batched world")  # fmt: skip
    p.add_argument("--out", metavar="DIR", help="output directory (required but with --list)")
    p.add_argument("--list", action="store_true", help="print the tasks and exit")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.set_defaults(func=cmd_benchmark)
