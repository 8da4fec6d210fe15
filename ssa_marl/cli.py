"""Command-line interface: ``ssa-marl <command> ...`` (``ssa-marl --help``).

Commands: ``simulate`` (one episode of the built-in max-trace rule), ``run`` (one episode of
one policy with a per-step trace), ``compare`` (a paired Monte Carlo comparison with its
report), ``calibrate-reward`` (the z-score coefficients of the reward components), ``train``
and ``sweep`` (Stable-Baselines3 training, the ``train`` extra). Every command taking a
SCENARIO accepts ``--seed`` and repeatable ``--set KEY=VALUE`` overrides.

Exit status: 0 on success; 2 for bad input (a usage or scenario error, one message line on
stderr); 1 when an episode of ``compare`` failed (finished episodes are kept); 130 when
interrupted.

>>> build_parser().parse_args(["simulate", "action_masking_study"]).every
1
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from ssa_marl.errors import SSAMarlError, UsageError
from ssa_marl.physics.kernels import KERNELS, set_kernel
from ssa_marl.scenario import load_scenario, parse_override
from ssa_marl.types import SCHEMES, check_scheme

if TYPE_CHECKING:
    from ssa_marl.experiments.training_runs import TrainResult


def _scenario_from_args(args: argparse.Namespace):
    overrides = dict(parse_override(text) for text in args.set or [])
    return load_scenario(args.scenario, overrides or None)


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


def _policy_list(text: str, trust: bool = False) -> list[str]:
    from ssa_marl.policies.registry import trusted

    names = [p.strip() for p in text.split(",") if p.strip()]
    if not names:
        raise UsageError("--policies needs at least one policy name")
    return [trusted(name) for name in names] if trust else names


def _schemes(text: str) -> list[str]:
    if text == "both":
        return list(SCHEMES)
    return [check_scheme(text, UsageError, "--scheme (or both)")]


def _backend_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--backend",
        default="local",
        choices=["local", "ray"],
        help="local: this machine's processes; ray: Ray tasks (the ray extra)",
    )
    parser.add_argument(
        "--address",
        metavar="ADDR",
        help="--backend ray: join the cluster at ADDR ('auto', 'ray://host:10001'); "
        "default: start a local Ray instance of --workers CPUs",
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
        >>> scenario = ["environment_encoding_study_corrected",
        ...             "--set", "targets.count=4", "--set", "horizon_steps=5"]
        >>> main(["compare", *scenario, "--policies", "greedy", "--scheme", "centralised",
        ...       "--episodes", "1", "--workers", "1", "--quiet", "--out", tempfile.mkdtemp()])
        ran 1 episodes (0 already finished)
        report: .../report.md
        0
    """
    from ssa_marl.experiments import EpisodeError, compare

    scenario = _scenario_from_args(args)
    try:
        result = compare(
            scenario,
            _policy_list(args.policies, args.trust_models),
            _schemes(args.scheme),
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


def cmd_run(args: argparse.Namespace) -> int:
    """``ssa-marl run``: play one episode of ``--policy`` in ``--scheme``
    (:func:`ssa_marl.experiments.run_episode`), printing a trace line every ``--every``
    steps (the actions, measurements, traces, custody and reward) and then every metric;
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

    scenario = _scenario_from_args(args)
    frames: list[np.ndarray] = []

    def trace(env, actions) -> None:
        w, ev = env.world, env.last_events
        tr = w.trace_pos_km2
        if args.every and (w.step % args.every == 0 or w.done):
            print(
                f"step {w.step:4d}  actions={actions.tolist()}  measured={int(ev.measured.sum())} "
                f"failed={int(ev.failed.sum())}  mean tr={tr.mean():.4g}  median tr="
                f"{np.median(tr):.4g} km^2  custody={w.custody.mean():.2f}  "
                f"reward={env.last_team_reward:+.4f}"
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

    scenario = _scenario_from_args(args)
    policies = _policy_list(args.policies)
    coefficients = calibrate_reward(scenario, policies, args.episodes, args.seed)
    print(
        f"reward coefficients of {scenario.name} from {args.episodes} episode(s) each of "
        f"{', '.join(policies)} (Sec. 5.5.5, Eq. 5.24):"
    )
    print(f"  {'component':24s} {'mean m_i':>12s} {'std s_i':>12s} {'samples':>8s}")
    for name, c in coefficients.items():
        print(f"  {name:24s} {c['mean']:12.4g} {c['std']:12.4g} {c['samples']:8d}")
    if args.write:
        from pathlib import Path

        out = Path(args.write)
        if out.exists() and not args.force:
            raise UsageError(f"{out} exists; use --force to overwrite")
        data = calibrated_scenario(scenario, coefficients)
        out.write_text(
            f"# {scenario.name} with reward coefficients from ssa-marl calibrate-reward\n"
            + yaml.safe_dump(data, sort_keys=False)
        )
        print(f"wrote {out}")
    return 0


def _key_values(items: list[str] | None, flag: str) -> dict:
    from ssa_marl.scenario.loader import read_key_value

    out = {}
    for text in items or []:
        try:
            key, value = read_key_value(text)
        except ValueError as exc:
            raise UsageError(f"{flag} {text!r}: {exc} (e.g. learning_rate=3e-4)") from None
        out[key] = value
    return out


FRAMEWORKS = ("sb3", "benchmarl")
"""``ssa-marl train --framework`` values."""
_SB3_ONLY = ("preset", "agent_id", "pretrain", "subprocess", "batched", "net", "critic")
"""``train`` options of the Stable-Baselines3 route only."""


def cmd_train(args: argparse.Namespace) -> int:
    """``ssa-marl train``: train with Stable-Baselines3 (``--framework sb3``, the default: PPO,
    MaskablePPO or recurrent MaskablePPO, the ``train`` extra;
    :func:`ssa_marl.training.train.train`) in ``--scheme``, or with BenchMARL (``--framework
    benchmarl``: MAPPO, IPPO, MASAC, ISAC, QMIX, VDN or IQL, the ``benchmarl`` extra;
    :func:`ssa_marl.torchrl.train.train`) into ``--out DIR``, for ``--timesteps`` environment
    steps (the preset's budget, else 100000); ``--resume`` continues the last checkpoint.

    Args:
        args: the parsed arguments of the ``train`` subcommand (see :func:`build_parser`).

    Returns:
        The exit status: 0; 130 when interrupted (resume with ``--resume``).

    Raises:
        UsageError: the extra is not installed, a bad ``--hyper``, a missing ``--scheme``
            (sb3), or an option of the other framework.
        TrainingError: a bad training argument, or an output directory of another run.
        ScenarioError: a ``--set`` override is invalid.

    Example:
        Training takes minutes, so this example only parses a command line:

        >>> args = build_parser().parse_args(
        ...     ["train", "action_masking_study", "--scheme", "centralised", "--out", "run"])
        >>> args.func is cmd_train, args.framework, args.algo, args.net, args.num_envs
        (True, 'sb3', None, None, None)
    """
    if args.framework not in FRAMEWORKS:
        raise UsageError(f"--framework must be one of {', '.join(FRAMEWORKS)}, "
                         f"got {args.framework!r}")  # fmt: skip
    from ssa_marl.experiments.training_runs import TrainingInterrupted

    train = _train_benchmarl if args.framework == "benchmarl" else _train_sb3
    try:
        result = train(args)
    except TrainingInterrupted as exc:
        print(f"{exc}\nresume with the same command and --resume", file=sys.stderr)
        return 130
    if result.already_finished:
        print(f"{args.out} already holds this finished run ({result.env_steps} steps)")
    else:
        print(
            f"trained {result.env_steps} environment steps in {result.wall_time_s:.0f} s"
            + (f" (resumed from {result.resumed_from})" if result.resumed_from else "")
        )
    print(f"model: {result.model}  (use it as --policies {args.framework}:{args.out})")
    return 0


def _train_sb3(args: argparse.Namespace) -> TrainResult:
    """``ssa-marl train --framework sb3`` (see :func:`cmd_train`)."""
    if args.scheme is None:
        raise UsageError("--scheme is required with --framework sb3: decentralised | centralised")
    try:
        from ssa_marl.training.config import PRESET_TIMESTEPS, TrainConfig
        from ssa_marl.training.train import train
    except ImportError as exc:
        raise UsageError(
            f"training needs the train extra ({exc}); pip install -e '.[train]' (install "
            "torch==2.13.0 first for the CPU build)"
        ) from None
    config = TrainConfig(
        scenario=args.scenario,
        scheme=args.scheme,
        algo=args.algo or "maskable_ppo",
        timesteps=args.timesteps or PRESET_TIMESTEPS.get(args.preset, 100_000),
        seed=args.seed,
        num_envs=args.num_envs or 1,
        overrides=dict(parse_override(text) for text in args.set or []),
        hyper=_key_values(args.hyper, "--hyper"),
        preset=args.preset,
        agent_id=args.agent_id,
        subprocess=args.subprocess,
        batched=args.batched,
        checkpoint_every=args.checkpoint_every,
        threads=args.threads,
        net=args.net,
        critic=args.critic or "local",
        pretrain=args.pretrain,
        pretrain_steps=args.pretrain_steps,
        pretrain_epochs=args.pretrain_epochs,
    )
    return train(config, args.out, resume=args.resume, progress=not args.quiet,
                 command=["ssa-marl", *sys.argv[1:]])  # fmt: skip


def _train_benchmarl(args: argparse.Namespace) -> TrainResult:
    """``ssa-marl train --framework benchmarl`` (see :func:`cmd_train`)."""
    given = [name for name in _SB3_ONLY if getattr(args, name) not in (None, False)]
    if given:
        flags = ", ".join("--" + name.replace("_", "-") for name in given)
        raise UsageError(f"{flags}: options of --framework sb3 (BenchMARL's algorithms have "
                         "their own networks and critics; set them with --hyper)")  # fmt: skip
    if args.scheme not in (None, "decentralised"):
        raise UsageError(
            "--framework benchmarl trains the decentralised scheme (one actor per sensor; "
            "MAPPO, MASAC and QMIX learn with the global state): drop --scheme or use --framework "
            "sb3 for the centralised tasker"
        )
    try:
        from ssa_marl.torchrl.train import BenchmarlConfig, train
    except ImportError as exc:
        raise UsageError(
            f"--framework benchmarl needs the benchmarl extra ({exc}); pip install "
            "torch==2.13.0, then pip install -e '.[benchmarl]'"
        ) from None
    config = BenchmarlConfig(
        scenario=args.scenario,
        algo=args.algo or "mappo",
        timesteps=args.timesteps or 100_000,
        seed=args.seed,
        num_envs=args.num_envs or 16,
        overrides=dict(parse_override(text) for text in args.set or []),
        hyper=_key_values(args.hyper, "--hyper"),
        checkpoint_every=args.checkpoint_every,
        threads=args.threads,
    )
    return train(config, args.out, resume=args.resume, command=["ssa-marl", *sys.argv[1:]])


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


def _non_negative_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 0, got {text!r}")
    return value


def _positive_int(text: str) -> int:
    value = _non_negative_int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {text!r}")
    return value


class _Help(argparse.HelpFormatter):
    """``--help`` states every default (where the help text does not already)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if (
            any(action.default is nothing for nothing in (None, False, argparse.SUPPRESS))
            or action.required
            or "default" in text
        ):
            return text
        return f"{text} (default: %(default)s)" if text else "default: %(default)s"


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
    parser = argparse.ArgumentParser(
        prog="ssa-marl",
        description="Multi-agent RL environments for SSA sensor tasking.",
        formatter_class=_Help,
    )
    parser.add_argument(
        "--kernel",
        choices=KERNELS,
        help="numpy (default: the reference results) or numba (compiled, the fast extra; equal "
        "to round-off, about three times faster per step); also SSA_MARL_KERNEL. Worker "
        "processes inherit it",
    )
    sub = parser.add_subparsers(dest="command", required=True)

    sim = sub.add_parser(
        "simulate",
        formatter_class=_Help,
        help="run one seeded episode with the built-in max-trace rule",
        description="Run one seeded episode of SCENARIO: every sensor tasks its estimated-"
        "visible target with the largest trace of positional covariance.",
    )
    _common(sim)
    sim.add_argument(
        "--every",
        type=_non_negative_int,
        default=1,
        metavar="K",
        help="print a progress line every K steps (0: summary only)",
    )
    sim.set_defaults(func=cmd_simulate)

    cmp_ = sub.add_parser(
        "compare",
        formatter_class=_Help,
        help="Monte Carlo comparison of policies and schemes, with report",
        description="Run every policy in the chosen schemes for --episodes episodes (episode k "
        "of every policy uses seed + k: a paired comparison), in --workers processes or as Ray "
        "tasks (--backend ray), writing "
        "DIR/episodes.jsonl, DIR/timeseries/, DIR/summary.csv, DIR/report.md and figures. "
        "Re-running the same command resumes.",
    )
    _common(cmp_)
    cmp_.add_argument(
        "--policies",
        default="random,greedy,coordinated_greedy,forecast_greedy",
        help="comma-separated policy specs: names, sb3:DIR, benchmarl:DIR, rllib:DIR or "
        "module:Class",
    )
    _trust_argument(cmp_)
    cmp_.add_argument("--scheme", default="both", help="decentralised | centralised | both")
    cmp_.add_argument(
        "--episodes", type=_positive_int, default=100, help="episodes per policy and scheme"
    )
    cmp_.add_argument(
        "--workers", type=_positive_int, default=2, help="processes (local) or Ray CPUs"
    )
    _backend_arguments(cmp_)
    cmp_.add_argument(
        "--batch",
        type=_positive_int,
        default=1,
        metavar="E",
        help="episodes of a policy stepped at once in one batched world (same results)",
    )
    cmp_.add_argument("--out", required=True, metavar="DIR", help="output directory")
    cmp_.add_argument("--quiet", action="store_true", help="no progress bar")
    cmp_.set_defaults(func=cmd_compare)

    run = sub.add_parser(
        "run",
        formatter_class=_Help,
        help="one episode of one policy with a per-step trace",
        description="Run one episode of --policy and print a per-step trace and its metrics.",
    )
    _common(run)
    run.add_argument("--policy", default="greedy", help="a policy spec (as compare's)")
    _trust_argument(run)
    run.add_argument("--scheme", default="decentralised", choices=list(SCHEMES),
                     help="decentralised | centralised")  # fmt: skip
    run.add_argument(
        "--every",
        type=_non_negative_int,
        default=1,
        metavar="K",
        help="print every K steps (0: metrics only)",
    )
    run.add_argument(
        "--render", metavar="OUT", help="render the episode to OUT.gif or to a folder of PNGs"
    )
    run.set_defaults(func=cmd_run)

    cal = sub.add_parser(
        "calibrate-reward",
        formatter_class=_Help,
        help="z-score coefficients of the reward components (Sec. 5.5.5)",
        description="Run greedy and random episodes and print the mean and std of each reward "
        "component of the scenario; --write saves a copy of the scenario using them.",
    )
    _common(cal)
    cal.add_argument("--policies", default="greedy,random", help="comma-separated policies")
    cal.add_argument("--episodes", type=_positive_int, default=1, help="episodes per policy")
    cal.add_argument("--write", metavar="PATH", help="write the calibrated scenario YAML here")
    cal.add_argument("--force", action="store_true", help="overwrite --write PATH")
    cal.set_defaults(func=cmd_calibrate_reward)

    tr = sub.add_parser(
        "train",
        formatter_class=_Help,
        help="train a policy with Stable-Baselines3 or BenchMARL",
        description="Train on SCENARIO with Stable-Baselines3 (PPO or MaskablePPO, in the "
        "centralised scheme, one joint action, or the decentralised one, a policy shared by "
        "every sensor agent; DIR/model.zip) or with BenchMARL (--framework benchmarl: MAPPO, "
        "IPPO, MASAC, ISAC, QMIX, VDN, IQL on the batched TorchRL env; DIR/policy.safetensors), "
        "writing train.yaml, progress.csv, tensorboard/, learning_curve.png and checkpoints/. "
        "Budgets count environment steps. See docs/training.md.",
    )
    _common(tr)
    tr.add_argument(
        "--framework",
        default="sb3",
        help="sb3 (the train extra) | benchmarl (the benchmarl extra)",
    )
    tr.add_argument(
        "--scheme",
        help="decentralised | centralised (required with sb3; benchmarl: decentralised)",
    )
    tr.add_argument(
        "--algo",
        help="sb3: ppo | maskable_ppo | maskable_recurrent_ppo (default: maskable_ppo); "
        "benchmarl: mappo | ippo | masac | isac | qmix | vdn | iql (default: mappo)",
    )
    tr.add_argument(
        "--timesteps",
        type=_positive_int,
        metavar="N",
        help="environment steps to train (default: the preset's budget, else 100000)",
    )
    tr.add_argument(
        "--num-envs",
        "--n-envs",
        dest="num_envs",
        metavar="N",
        type=_positive_int,
        help="copies of the world (default: 1 with sb3, 16 with benchmarl)",
    )
    tr.add_argument(
        "--net",
        help="sb3 policy network: mlp | target_scoring (default: target_scoring, which learns "
        "from scratch; mlp, the dissertation's, with --preset or maskable_recurrent_ppo)",
    )
    tr.add_argument(
        "--critic",
        help="sb3: what the value function sees: local | state (decentralised: env.state()) "
        "(default: local)",
    )
    tr.add_argument("--out", required=True, metavar="DIR", help="output directory")
    tr.add_argument(
        "--hyper",
        action="append",
        metavar="KEY=VALUE",
        help="a hyper-parameter, e.g. --hyper learning_rate=1e-4 --hyper net_arch=[128,128] "
        "(benchmarl: lr=3e-4, algorithm.entropy_coef=0.01, model.num_cells=[64,64])",
    )
    tr.add_argument(
        "--preset", help="dissertation_ch3 (Tables 3.4-3.5) | dissertation_ch5 (5.9-5.10)"
    )
    tr.add_argument("--agent-id", action="store_true", help="decentralised: one-hot sensor id")
    tr.add_argument(
        "--pretrain",
        metavar="POLICY",
        help="clone a teacher policy (e.g. forecast_greedy) before PPO (behaviour cloning)",
    )
    tr.add_argument("--pretrain-steps", type=_positive_int, default=20_000, metavar="N",
                    help="environment steps of the teacher's demonstrations")  # fmt: skip
    tr.add_argument("--pretrain-epochs", type=_positive_int, default=10, metavar="E",
                    help="passes of behaviour cloning over the demonstrations")  # fmt: skip
    tr.add_argument("--subprocess", action="store_true", help="copies in worker processes")
    tr.add_argument(
        "--batched", action="store_true", help="copies in one batched world (same results)"
    )
    tr.add_argument(
        "--checkpoint-every",
        type=_positive_int,
        metavar="K",
        help="environment steps between checkpoints (default: a tenth of the budget)",
    )
    tr.add_argument("--threads", type=_positive_int, default=1, help="torch threads")
    tr.add_argument("--resume", action="store_true", help="continue DIR's last checkpoint")
    tr.add_argument("--quiet", action="store_true", help="no progress bar")
    tr.set_defaults(func=cmd_train)

    sw = sub.add_parser(
        "sweep",
        formatter_class=_Help,
        help="grid / random search of training runs, the best per group validated",
        description="Train every trial of SWEEP (a YAML file or a bundled sweep: "
        "dissertation_ch6, tiny) into DIR/trials/<id>/, then run the best trial of each group "
        "in a paired compare against the baselines; DIR/report.md gathers both. Re-running "
        "resumes. Format: docs/scaling.md.",
    )
    sw.add_argument("sweep", help="sweep YAML file or bundled sweep name")
    sw.add_argument("--out", required=True, metavar="DIR", help="output directory")
    sw.add_argument(
        "--workers", type=_positive_int, default=1, help="trials at a time (local) or Ray CPUs"
    )
    _backend_arguments(sw)
    sw.add_argument("--no-validation", action="store_true", help="train only")
    sw.add_argument("--quiet", action="store_true", help="no progress bars")
    sw.set_defaults(func=cmd_sweep)
    return parser


def _trust_argument(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--trust-models",
        action="store_true",
        help="load pickled model files (an SB3 .zip without weights beside it, an RLlib "
        "checkpoint): they can run code, so only files you trust (docs/policies.md)",
    )


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help="bundled scenario name or path to a YAML file")
    p.add_argument("--seed", type=int, default=0, help="base random seed")
    p.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        help="override a scenario key, e.g. --set targets.count=40 (repeatable)",
    )


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``ssa-marl`` with the command line ``argv``.

    ``--kernel`` is set for the command and restored afterwards (so an in-process call
    leaves the choice as it was). A usage or scenario error is printed as one line,
    ``ssa-marl <command>: error: ...``, on stderr.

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


if __name__ == "__main__":
    sys.exit(main())
