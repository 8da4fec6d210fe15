"""``ssa-marl run``: one episode of one policy with a per-step trace."""

from __future__ import annotations

import argparse

import numpy as np

from ssa_marl.cli.arguments import (
    command,
    common,
    non_negative_int,
    scenario_from_args,
    trust_argument,
)
from ssa_marl.types import SCHEMES


def cmd_run(args: argparse.Namespace) -> int:
    """``ssa-marl run``: play one episode of ``--policy`` in ``--scheme``
    (:func:`ssa_marl.experiments.run_episode`), printing a trace line every ``--every``
    steps (the actions, measurements, traces, custody where the scenario tracks it, and the
    reward) and then every metric;
    ``--render OUT`` also saves the frames as ``OUT.gif`` or a folder of PNGs.

    Args:
        args: the parsed arguments (``scenario``, ``seed``, ``set``, ``policy``, ``scheme``,
            ``every``, ``render``).

    Returns:
        0, the exit status.

    Raises:
        PolicyError: a bad policy spec, or a policy that cannot run the scenario.
        ActionError: the policy chose an action that is not one.
        ScenarioError: the scenario or a ``--set`` override is invalid.

    Example:
        >>> from ssa_marl.cli import main
        >>> scenario = ["environment_encoding_study_corrected",
        ...             "--set", "targets.count=4", "--set", "horizon_steps=5"]
        >>> main(["run", *scenario, "--policy", "greedy", "--every", "0"])
        greedy (decentralised) on environment_encoding_study_corrected, seed 0:
          mean_trace_pos_final_km2 ...
          steps                            5
        0
    """
    from ssa_marl.experiments import run_episode
    from ssa_marl.policies.registry import trusted

    scenario = scenario_from_args(args)
    frames: list[np.ndarray] = []
    tracked = scenario.custody_threshold_km2 is not None  # custody only where the scenario has it

    def trace(env, actions) -> None:
        w, ev = env.world, env.last_events
        tr = w.trace_pos_km2
        if args.every and (w.step % args.every == 0 or w.done):
            custody = f"custody={w.custody.mean():.2f}  " if tracked else ""
            print(
                f"step {w.step:4d}  actions={actions.tolist()}  measured={int(ev.measured.sum())} "
                f"failed={int(ev.failed.sum())}  mean tr={tr.mean():.4g}  median tr="
                f"{np.median(tr):.4g} km^2  {custody}reward={env.last_team_reward:+.4f}"
            )
        if args.render:
            frames.append(env.render())

    metrics, _ = run_episode(
        scenario,
        trusted(args.policy) if args.trust_models else args.policy,
        args.scheme,
        args.seed,
        on_step=trace,
        render_mode="rgb_array" if args.render else None,
    )
    print(f"{args.policy} ({args.scheme}) on {scenario.name}, seed {args.seed}:")
    for key, value in metrics.items():
        print(f"  {key:32s} {value if value is None or isinstance(value, int) else f'{value:.6g}'}")
    if args.render:
        print(f"rendered {len(frames)} frames to {_save_frames(frames, args.render)}")
    return 0


def _save_frames(frames: list[np.ndarray], target: str) -> str:
    from pathlib import Path

    from PIL import Image

    path = Path(target)
    if path.suffix.lower() == ".gif":
        path.parent.mkdir(parents=True, exist_ok=True)
        images = [Image.fromarray(f) for f in frames]
        images[0].save(path, save_all=True, append_images=images[1:], duration=250, loop=0)
    else:
        path.mkdir(parents=True, exist_ok=True)
        for k, frame in enumerate(frames, start=1):
            Image.fromarray(frame).save(path / f"frame_{k:04d}.png")
    return str(path)


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``run`` subcommand of ``ssa-marl``, run by :func:`cmd_run`.

    Args:
        sub: the subcommands of the ``ssa-marl`` parser.
    """
    run = command(
        sub,
        "run",
        help="one episode of one policy with a per-step trace",
        description="Run one episode of --policy and print a per-step trace and its metrics.",
    )
    common(run)
    run.add_argument("--policy", default="greedy", help="a policy spec (as compare's)")
    trust_argument(run)
    run.add_argument("--scheme", default="decentralised", choices=list(SCHEMES),
                     help="decentralised | centralised")  # fmt: skip
    run.add_argument(
        "--every",
        type=non_negative_int,
        default=1,
        metavar="K",
        help="print every K steps (0: metrics only)",
    )
    run.add_argument(
        "--render", metavar="OUT", help="render the episode to OUT.gif or to a folder of PNGs"
    )
    run.set_defaults(func=cmd_run)
