"""``ssa-marl calibrate-reward``: the z-score coefficients of the reward components."""

from __future__ import annotations

import argparse
from pathlib import Path

from ssa_marl.cli.arguments import (
    command,
    common,
    policy_list,
    positive_int,
    scenario_from_args,
)
from ssa_marl.errors import UsageError


def cmd_calibrate_reward(args: argparse.Namespace) -> int:
    """``ssa-marl calibrate-reward``: the z-score coefficients of the scenario's reward
    components (Sec. 5.5.5, the dissertation's calibration from greedy and random episodes;
    :func:`ssa_marl.experiments.calibrate_reward`), printed as a table; ``--write PATH``
    saves a copy of the scenario that uses them (``reward.combine: zscore``).

    Args:
        args: the parsed arguments (``scenario``, ``seed``, ``set``, ``policies``,
            ``episodes``, ``write``, ``force``).

    Returns:
        0, the exit status.

    Raises:
        UsageError: an empty policy list, or ``--write PATH`` exists without ``--force``.
        ScenarioError: the scenario or a ``--set`` override is invalid.

    Example:
        >>> from ssa_marl.cli import main
        >>> scenario = ["environment_encoding_study_corrected",
        ...             "--set", "targets.count=4", "--set", "horizon_steps=5"]
        >>> main(["calibrate-reward", *scenario, "--episodes", "1"])
        reward coefficients of environment_encoding_study_corrected from 1 episode(s) each of
        greedy, random (Sec. 5.5.5, Eq. 5.24):
          component                    mean m_i      std s_i  samples
          median_trace_sigmoid ... 10
          custody_fraction ... 10
          information_gain ... 10
        0
    """
    import yaml

    from ssa_marl.experiments import calibrate_reward, calibrated_scenario

    scenario = scenario_from_args(args)
    policies = policy_list(args.policies)
    out = None if args.write is None else Path(args.write)
    if out is not None and out.exists() and not args.force:  # before the episodes, not after
        raise UsageError(f"{out} exists; use --force to overwrite")
    coefficients = calibrate_reward(scenario, policies, args.episodes, args.seed)
    print(
        f"reward coefficients of {scenario.name} from {args.episodes} episode(s) each of "
        f"{', '.join(policies)} (Sec. 5.5.5, Eq. 5.24):"
    )
    print(f"  {'component':24s} {'mean m_i':>12s} {'std s_i':>12s} {'samples':>8s}")
    for name, c in coefficients.items():
        print(f"  {name:24s} {c['mean']:12.4g} {c['std']:12.4g} {c['samples']:8d}")
    if out is not None:
        data = calibrated_scenario(scenario, coefficients)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(
            f"# {scenario.name} with reward coefficients from ssa-marl calibrate-reward\n"
            + yaml.safe_dump(data, sort_keys=False)
        )
        print(f"wrote {out}")
    return 0


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``calibrate-reward`` subcommand of ``ssa-marl``, run by :func:`cmd_calibrate_reward`.

    Args:
        sub: the subcommands of the ``ssa-marl`` parser.
    """
    cal = command(
        sub,
        "calibrate-reward",
        help="z-score coefficients of the reward components (Sec. 5.5.5)",
        description="Run greedy and random episodes and print the mean and std of each reward "
        "component of the scenario; --write saves a copy of the scenario using them.",
    )
    common(cal)
    cal.add_argument("--policies", default="greedy,random", help="comma-separated policies")
    cal.add_argument("--episodes", type=positive_int, default=1, help="episodes per policy")
    cal.add_argument("--write", metavar="PATH", help="write the calibrated scenario YAML here")
    cal.add_argument("--force", action="store_true", help="overwrite --write PATH")
    cal.set_defaults(func=cmd_calibrate_reward)
