"""Command-line interface: ``ssa-marl <command> ...`` (``ssa-marl --help``).

Commands: ``simulate`` (one episode of the built-in max-trace rule), ``run`` (one episode of
one policy with a per-step trace), ``compare`` (a paired Monte Carlo comparison with its
report), ``calibrate-reward`` (the z-score coefficients of the reward components), ``train``
and ``sweep`` (Stable-Baselines3 training, the ``train`` extra), ``benchmark`` (the benchmark
tasks and their leaderboard). Every command taking a
SCENARIO accepts ``--seed`` and repeatable ``--set KEY=VALUE`` overrides.

Exit status: 0 on success; 2 for bad input (a usage or scenario error, one message line on
stderr); 1 when an episode of ``compare`` failed (finished episodes are kept); 130 when
interrupted.

>>> build_parser().parse_args(["simulate", "action_masking_study"]).every
1
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

from ssa_marl.cli import benchmark, calibrate, compare, run, simulate, sweep, train
from ssa_marl.cli.arguments import Help, Parser
from ssa_marl.cli.benchmark import cmd_benchmark
from ssa_marl.cli.calibrate import cmd_calibrate_reward
from ssa_marl.cli.compare import cmd_compare
from ssa_marl.cli.run import cmd_run
from ssa_marl.cli.simulate import cmd_simulate, max_trace_visible_assignment
from ssa_marl.cli.sweep import cmd_sweep
from ssa_marl.cli.train import FRAMEWORKS, cmd_train
from ssa_marl.errors import SSAMarlError, UsageError
from ssa_marl.physics.kernels import KERNELS, set_kernel

__all__ = [
    "FRAMEWORKS",
    "build_parser",
    "cmd_benchmark",
    "cmd_calibrate_reward",
    "cmd_compare",
    "cmd_run",
    "cmd_simulate",
    "cmd_sweep",
    "cmd_train",
    "main",
    "max_trace_visible_assignment",
]


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``ssa-marl``: the global ``--kernel`` and one subcommand per
    command, each with its ``func`` default (the ``cmd_*`` function that runs it); every
    ``--help`` states the defaults.

    Returns:
        The ``argparse.ArgumentParser``.

    Example:
        >>> parser = build_parser()
        >>> args = parser.parse_args(["compare", "action_masking_study", "--out", "runs/a"])
        >>> args.func is cmd_compare, args.scheme, args.episodes, args.workers, args.kernel
        (True, 'both', 100, 2, None)
        >>> args.policies
        'random,greedy,coordinated_greedy,forecast_greedy'
    """
    parser = Parser(
        prog="ssa-marl",
        description="Multi-agent RL environments for SSA sensor tasking.",
        formatter_class=Help,
    )
    parser.add_argument(
        "--kernel",
        choices=KERNELS,
        help="numpy (default: the reference results) or numba (compiled, the fast extra; equal "
        "to round-off, about three times faster per step); also SSA_MARL_KERNEL. Worker "
        "processes inherit it",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    for command in (simulate, compare, run, calibrate, train, sweep, benchmark):  # --help order
        command.add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``ssa-marl`` with the command line ``argv``.

    ``--kernel`` is set for the command and restored afterwards (so an in-process call
    leaves the choice as it was); so is the working directory on ``sys.path`` (appended, as
    ``python -m`` puts it first), for a ``module:Class`` policy spec of a file there. A usage
    or scenario error is printed as one line, ``ssa-marl <command>: error: ...``, on stderr.

    Args:
        argv: the arguments after the program name; ``None``: ``sys.argv[1:]``.

    Returns:
        The exit status: 0 on success, 2 for a usage or scenario error, or the command's
        own (1 for a failed ``compare`` episode, 130 when interrupted).

    Raises:
        SystemExit: ``argparse`` rejected the arguments (status 2) or printed ``--help``
            (status 0).

    Example:
        >>> main(["simulate", "no_such_scenario"])  # the message goes to stderr
        2
        >>> main(["simulate", "action_masking_study", "--set", "targets.count=3",
        ...       "--set", "horizon_steps=2", "--every", "0"])
        simulate action_masking_study: N=3 targets, M=3 sensors, T=2 steps of 100 s, ...
        0
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    previous_kernel = None
    here = os.getcwd()
    importable = here not in sys.path and "" not in sys.path
    if importable:  # a `module:Class` spec of the working directory loads, as `python -m` has it
        sys.path.append(here)
    try:
        if args.kernel is not None:
            try:
                previous_kernel = set_kernel(args.kernel)
            except ImportError as exc:
                raise UsageError(str(exc)) from None
        return args.func(args)
    except SSAMarlError as exc:  # bad input of any kind: one line, exit status 2
        print(f"ssa-marl {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # e.g. piped into `head`
        return 0
    finally:
        if previous_kernel is not None:  # main() called in-process leaves the choice as it was
            set_kernel(previous_kernel)
        if importable and here in sys.path:
            sys.path.remove(here)
