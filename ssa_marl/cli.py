"""Command-line interface: ``ssa-marl <command> ...`` (``ssa-marl --help``)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

import numpy as np

from ssa_marl.scenario import ScenarioError, load_scenario, parse_override


class UsageError(Exception):
    """Bad command-line input: reported on stderr with exit code 2."""


def _scenario_from_args(args: argparse.Namespace):
    overrides = dict(parse_override(text) for text in args.set or [])
    return load_scenario(args.scenario, overrides or None)


def max_trace_visible_assignment(state) -> np.ndarray:
    """Built-in rule of ``simulate``: each sensor tasks its estimated-visible target with the
    largest ``tr(P_pos)`` (null when none is visible; sensors may pick the same target)."""
    visible = state.est_visibility > 0  # [N, M]
    score = np.where(visible, state.trace_pos_km2[:, None], -np.inf)
    best = np.argmax(score, axis=0)
    return np.where(visible.any(axis=0), best + 1, 0)


def cmd_simulate(args: argparse.Namespace) -> int:
    from ssa_marl.world import initial_world, transition

    scenario = _scenario_from_args(args)
    rng = np.random.default_rng(args.seed)
    state = initial_world(scenario, rng)
    n, m, horizon = state.num_targets, state.config.num_sensors, state.config.horizon_steps
    print(
        f"simulate {scenario.name}: N={n} targets, M={m} sensors, T={horizon} steps of "
        f"{state.config.dt_s:g} s, filter={scenario.filter.square_root}, seed={args.seed}"
    )
    measured = failed = duplicates = 0
    for _ in range(horizon):
        state, events = transition(state, max_trace_visible_assignment(state), rng)
        measured += int(events.measured.sum())
        failed += int(events.failed.sum())
        duplicates += int(events.duplicate.sum())
        if args.every and (state.step % args.every == 0 or state.step == horizon):
            tr = state.trace_pos_km2
            print(
                f"step {state.step:4d}/{horizon}  t={state.time_s:8.0f} s  "
                f"mean tr(P_pos)={tr.mean():10.4g} km^2  median={np.median(tr):10.4g}  "
                f"tasked={int(events.active.sum())} measured={int(events.measured.sum())} "
                f"failed={int(events.failed.sum())}"
            )
    tr = state.trace_pos_km2
    bank = state.bank
    print("summary")
    print(f"  mean   tr(P_pos) at T : {tr.mean():.6g} km^2")
    print(f"  median tr(P_pos) at T : {np.median(tr):.6g} km^2")
    print(f"  measurements made     : {measured}")
    print(f"  failed observations   : {failed}")
    print(f"  duplicate taskings    : {duplicates}")
    if scenario.custody_threshold_km2 is not None:
        print(f"  custody fraction at T : {state.custody.mean():.3f}")
    print(
        f"  square-root fallbacks : {int(bank.sqrt_fallbacks.sum())} "
        f"(PSD repairs {int(bank.psd_repairs.sum())}, "
        f"re-initialisations {int(bank.reinitialisations.sum())}, "
        f"degenerate propagations {int(bank.degenerate_propagations.sum())})"
    )
    return 0


def _non_negative_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 0, got {text!r}")
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="ssa-marl", description="Multi-agent RL environments for SSA sensor tasking."
    )
    sub = parser.add_subparsers(dest="command", required=True)

    sim = sub.add_parser(
        "simulate",
        help="run one seeded episode with the built-in max-trace rule",
        description="Run one seeded episode of SCENARIO: every sensor tasks its estimated-"
        "visible target with the largest trace of positional covariance.",
    )
    sim.add_argument("scenario", help="bundled scenario name or path to a YAML file")
    sim.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    sim.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        help="override a scenario key, e.g. --set targets.count=40 (repeatable)",
    )
    sim.add_argument(
        "--every",
        type=_non_negative_int,
        default=1,
        metavar="K",
        help="print a progress line every K steps (0: summary only; default 1)",
    )
    sim.set_defaults(func=cmd_simulate)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (ScenarioError, UsageError) as exc:
        print(f"ssa-marl {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # e.g. piped into `head`
        return 0


if __name__ == "__main__":
    sys.exit(main())
