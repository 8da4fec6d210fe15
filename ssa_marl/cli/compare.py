"""``ssa-marl compare``: the paired Monte Carlo comparison of policies, with its report."""

from __future__ import annotations

import argparse
import sys

from ssa_marl.cli.arguments import (
    backend_arguments,
    command,
    common,
    policy_list,
    positive_int,
    scenario_from_args,
    schemes,
    trust_argument,
)


def cmd_compare(args: argparse.Namespace) -> int:
    """``ssa-marl compare``: the paired Monte Carlo comparison of ``--policies`` in
    ``--scheme`` (:func:`ssa_marl.experiments.compare`) into ``--out DIR``, then its report;
    re-running the same command resumes.

    Args:
        args: the parsed arguments (``scenario``, ``seed``, ``set``, ``policies``, ``scheme``,
            ``episodes``, ``workers``, ``backend``, ``address``, ``batch``, ``out``, ``quiet``).

    Returns:
        The exit status: 0; 1 when an episode failed (the message on stderr; the finished
        episodes are kept); 130 when interrupted.

    Raises:
        UsageError: an empty policy list or a bad scheme.
        ExperimentError: a bad count or backend, a policy that cannot run, or an output
            directory of another run.
        ScenarioError: the scenario or a ``--set`` override is invalid.

    Example:
        >>> import tempfile
        >>> from ssa_marl.cli import main
        >>> scenario = ["environment_encoding_study_corrected",
        ...             "--set", "targets.count=4", "--set", "horizon_steps=5"]
        >>> main(["compare", *scenario, "--policies", "greedy", "--scheme", "centralised",
        ...       "--episodes", "1", "--workers", "1", "--quiet", "--out", tempfile.mkdtemp()])
        ran 1 episodes (0 already finished)
        report: .../report.md
        0
    """
    from ssa_marl.experiments import EpisodeError, compare

    scenario = scenario_from_args(args)
    try:
        result = compare(
            scenario,
            policy_list(args.policies, args.trust_models),
            schemes(args.scheme),
            args.episodes,
            args.seed,
            args.out,
            workers=args.workers,
            command=["ssa-marl", *sys.argv[1:]],
            progress=not args.quiet,
            backend=args.backend,
            address=args.address,
            batch=args.batch,
        )
    except EpisodeError as exc:
        print(
            f"ssa-marl compare: error: {exc}\nfinished episodes are kept in "
            f"{args.out}/episodes.jsonl; re-run the same command to resume",
            file=sys.stderr,
        )
        return 1
    except KeyboardInterrupt:
        print(
            f"interrupted: finished episodes are in {args.out}/episodes.jsonl; "
            "re-run the same command to resume",
            file=sys.stderr,
        )
        return 130
    for policy, scheme in result["unsupported"]:
        print(f"note: {policy} is centralised only; skipped in the {scheme} scheme")
    print(f"ran {result['ran']} episodes ({result['skipped_finished']} already finished)")
    print(f"report: {result['report']}")
    return 0


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``compare`` subcommand of ``ssa-marl``, run by :func:`cmd_compare`.

    Args:
        sub: the subcommands of the ``ssa-marl`` parser.
    """
    cmp_ = command(
        sub,
        "compare",
        help="Monte Carlo comparison of policies and schemes, with report",
        description="Run every policy in the chosen schemes for --episodes episodes (episode k "
        "of every policy uses seed + k: a paired comparison), in --workers processes or as Ray "
        "tasks (--backend ray), writing "
        "DIR/episodes.jsonl, DIR/timeseries/, DIR/summary.csv, DIR/report.md and figures. "
        "Re-running the same command resumes.",
    )
    common(cmp_)
    cmp_.add_argument(
        "--policies",
        default="random,greedy,coordinated_greedy,forecast_greedy",
        help="comma-separated policy specs: names, sb3:DIR, benchmarl:DIR, rllib:DIR or "
        "module:Class",
    )
    trust_argument(cmp_)
    cmp_.add_argument("--scheme", default="both", help="decentralised | centralised | both")
    cmp_.add_argument(
        "--episodes", type=positive_int, default=100, help="episodes per policy and scheme"
    )
    cmp_.add_argument(
        "--workers", type=positive_int, default=2, help="processes (local) or Ray CPUs"
    )
    backend_arguments(cmp_)
    cmp_.add_argument(
        "--batch",
        type=positive_int,
        default=1,
        metavar="E",
        help="episodes of a policy stepped at once in one batched world (same results)",
    )
    cmp_.add_argument("--out", required=True, metavar="DIR", help="output directory")
    cmp_.add_argument("--quiet", action="store_true", help="no progress bar")
    cmp_.set_defaults(func=cmd_compare)
