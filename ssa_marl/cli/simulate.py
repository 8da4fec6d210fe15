"""``ssa-marl simulate``: one seeded episode of the built-in max-trace rule."""

from __future__ import annotations

import argparse

import numpy as np

from ssa_marl.cli.arguments import command, common, non_negative_int, scenario_from_args


def max_trace_visible_assignment(state) -> np.ndarray:
    """The built-in rule of ``simulate``: each sensor tasks its estimated-visible target with
    the largest ``tr(P_pos)``, the positional covariance trace (null when none is visible;
    sensors may pick the same target).

    Args:
        state: a :class:`~ssa_marl.sim.state.WorldState` (any object with
            ``est_visibility [N, M]``, positive where target ``n`` is estimated visible to
            sensor ``m``, and ``trace_pos_km2 [N]``).

    Returns:
        ``[M]`` the joint action: ``n + 1`` for target ``n``, 0 for the null action.

    Example:
        >>> from types import SimpleNamespace
        >>> state = SimpleNamespace(est_visibility=np.array([[1.0, 0], [0.5, 0], [0, 0]]),
        ...                         trace_pos_km2=np.array([2.0, 9.0, 50.0]))
        >>> max_trace_visible_assignment(state).tolist()  # sensor 1 sees nothing
        [2, 0]
    """
    visible = state.est_visibility > 0  # [N, M]
    score = np.where(visible, state.trace_pos_km2[:, None], -np.inf)
    best = np.argmax(score, axis=0)
    return np.where(visible.any(axis=0), best + 1, 0)


def cmd_simulate(args: argparse.Namespace) -> int:
    """``ssa-marl simulate``: run one seeded episode of the scenario with the built-in
    max-trace rule (:func:`max_trace_visible_assignment`), printing a progress line every
    ``--every`` steps and a summary: the final mean and median ``tr(P_pos)``, the
    measurements, failed observations and duplicate taskings, the custody fraction (when
    tracked) and the filter's square-root fallbacks and repairs.

    Args:
        args: the parsed arguments (``scenario``, ``seed``, ``set``, ``every``).

    Returns:
        0, the exit status.

    Raises:
        ScenarioError: the scenario or a ``--set`` override is invalid.

    Example:
        >>> from ssa_marl.cli import main
        >>> scenario = ["environment_encoding_study_corrected",
        ...             "--set", "targets.count=4", "--set", "horizon_steps=5"]
        >>> main(["simulate", *scenario, "--every", "0"])
        simulate environment_encoding_study_corrected: N=4 targets, M=1 sensors, T=5 steps of
        100 s, filter=cholesky, seed=0
        summary
          mean   tr(P_pos) at T : ... km^2
          median tr(P_pos) at T : ... km^2
          measurements made     : 4
        ...
        0
    """
    from ssa_marl.sim.world import initial_world, transition

    scenario = scenario_from_args(args)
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


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``simulate`` subcommand of ``ssa-marl``, run by :func:`cmd_simulate`.

    Args:
        sub: the subcommands of the ``ssa-marl`` parser.
    """
    sim = command(
        sub,
        "simulate",
        help="run one seeded episode with the built-in max-trace rule",
        description="Run one seeded episode of SCENARIO: every sensor tasks its estimated-"
        "visible target with the largest trace of positional covariance.",
    )
    common(sim)
    sim.add_argument(
        "--every",
        type=non_negative_int,
        default=1,
        metavar="K",
        help="print a progress line every K steps (0: summary only)",
    )
    sim.set_defaults(func=cmd_simulate)
