"""``ssa-marl sweep``: a grid or random search of training runs, the best per group
validated (the ``train`` extra)."""

from __future__ import annotations

import argparse
import sys

from ssa_marl.cli.arguments import backend_arguments, command, positive_int
from ssa_marl.errors import UsageError


def cmd_sweep(args: argparse.Namespace) -> int:
    """``ssa-marl sweep``: train every trial of a sweep (a YAML file or a bundled sweep) into
    ``--out DIR/trials/<id>/``, then validate the best trial of each group in a paired
    comparison against the baselines (the ``train`` extra;
    :func:`ssa_marl.training.sweep.sweep`); re-running resumes.

    Args:
        args: the parsed arguments (``sweep``, ``out``, ``workers``, ``backend``, ``address``,
            ``no_validation``, ``quiet``).

    Returns:
        The exit status: 0; 130 when interrupted.

    Raises:
        UsageError: the ``train`` extra is not installed.
        SweepError: a bad sweep file, or an output directory of another sweep.

    Example:
        A sweep trains many models, so this example only parses a command line:

        >>> from ssa_marl.cli import build_parser
        >>> args = build_parser().parse_args(["sweep", "tiny", "--out", "sweep"])
        >>> args.func is cmd_sweep, args.backend, args.workers, args.no_validation
        (True, 'local', 1, False)
    """
    try:
        from ssa_marl.training.sweep import sweep
    except ImportError as exc:
        raise UsageError(
            f"sweeps need the train extra ({exc}); pip install -e '.[train]'"
        ) from None
    try:
        result = sweep(
            args.sweep,
            args.out,
            backend=args.backend,
            workers=args.workers,
            address=args.address,
            validate=not args.no_validation,
            progress=not args.quiet,
            command=["ssa-marl", *sys.argv[1:]],
        )
    except KeyboardInterrupt:
        print(f"interrupted: re-run the same command to resume {args.out}", file=sys.stderr)
        return 130
    print(
        f"trained {result['trained']} trials ({result['skipped_finished']} already finished, "
        f"{result['trials']} in all); best per group: "
        + (", ".join(f"{g or 'all'}: {t}" for g, t in result["best"].items()) or "none")
    )
    print(f"report: {result['report']}")
    return 0


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``sweep`` subcommand of ``ssa-marl``, run by :func:`cmd_sweep`.

    Args:
        sub: the subcommands of the ``ssa-marl`` parser.
    """
    sw = command(
        sub,
        "sweep",
        help="grid / random search of training runs, the best per group validated",
        description="Train every trial of SWEEP (a YAML file or a bundled sweep: "
        "dissertation_ch6, tiny) into DIR/trials/<id>/, then run the best trial of each group "
        "in a paired compare against the baselines; DIR/report.md gathers both. Re-running "
        "resumes. Format: docs/scaling.md.",
    )
    sw.add_argument("sweep", help="sweep YAML file or bundled sweep name")
    sw.add_argument("--out", required=True, metavar="DIR", help="output directory")
    sw.add_argument(
        "--workers", type=positive_int, default=1, help="trials at a time (local) or Ray CPUs"
    )
    backend_arguments(sw)
    sw.add_argument("--no-validation", action="store_true", help="train only")
    sw.add_argument("--quiet", action="store_true", help="no progress bars")
    sw.set_defaults(func=cmd_sweep)
