"""``ssa-marl train``: training with Stable-Baselines3 (the ``train`` extra) or BenchMARL (the
``benchmarl`` extra)."""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING

from ssa_marl.cli.arguments import command, common, key_values, positive_int
from ssa_marl.errors import UsageError
from ssa_marl.scenario import parse_override

if TYPE_CHECKING:
    from ssa_marl.experiments.training_runs import TrainResult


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

        >>> from ssa_marl.cli import build_parser
        >>> args = build_parser().parse_args(
        ...     ["train", "action_masking_study", "--scheme", "centralised", "--out", "run"])
        >>> args.func is cmd_train, args.framework, args.algo, args.net, args.num_envs
        (True, 'sb3', None, None, None)
    """
    if args.framework not in FRAMEWORKS:
        raise UsageError(
            f"--framework must be one of {', '.join(FRAMEWORKS)}, got {args.framework!r}"
        )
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
        hyper=key_values(args.hyper, "--hyper"),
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
        hyper=key_values(args.hyper, "--hyper"),
        checkpoint_every=args.checkpoint_every,
        threads=args.threads,
    )
    return train(config, args.out, resume=args.resume, command=["ssa-marl", *sys.argv[1:]])


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``train`` subcommand of ``ssa-marl``, run by :func:`cmd_train`.

    Args:
        sub: the subcommands of the ``ssa-marl`` parser.
    """
    tr = command(
        sub,
        "train",
        help="train a policy with Stable-Baselines3 or BenchMARL",
        description="Train on SCENARIO with Stable-Baselines3 (PPO or MaskablePPO, in the "
        "centralised scheme, one joint action, or the decentralised one, a policy shared by "
        "every sensor agent; DIR/model.zip) or with BenchMARL (--framework benchmarl: MAPPO, "
        "IPPO, MASAC, ISAC, QMIX, VDN, IQL on the batched TorchRL env; DIR/policy.safetensors), "
        "writing train.yaml, progress.csv, tensorboard/, learning_curve.png and checkpoints/. "
        "Budgets count environment steps. See docs/training.md.",
    )
    common(tr)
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
        type=positive_int,
        metavar="N",
        help="environment steps to train (default: the preset's budget, else 100000)",
    )
    tr.add_argument(
        "--num-envs",
        "--n-envs",
        dest="num_envs",
        metavar="N",
        type=positive_int,
        help="copies of the world (default: 1 with sb3, 16 with benchmarl)",
    )
    tr.add_argument(
        "--net",
        help="sb3 policy network: mlp | target_scoring | autoregressive (centralised: "
        "target_scoring with the conflict-free joint action) (default: target_scoring, which "
        "learns from scratch; mlp, the dissertation's, with --preset or maskable_recurrent_ppo)",
    )
    tr.add_argument(
        "--critic",
        help="sb3: what the value function sees: local | state (decentralised: env.state()) | "
        "pooled_state (target_scoring: env.state() pooled over the sensors, M times cheaper) "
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
    tr.add_argument("--pretrain-steps", type=positive_int, default=20_000, metavar="N",
                    help="environment steps of the teacher's demonstrations")  # fmt: skip
    tr.add_argument("--pretrain-epochs", type=positive_int, default=10, metavar="E",
                    help="passes of behaviour cloning over the demonstrations")  # fmt: skip
    tr.add_argument("--subprocess", action="store_true", help="copies in worker processes")
    tr.add_argument(
        "--batched", action="store_true", help="copies in one batched world (same results)"
    )
    tr.add_argument(
        "--checkpoint-every",
        type=positive_int,
        metavar="K",
        help="environment steps between checkpoints (default: a tenth of the budget)",
    )
    tr.add_argument("--threads", type=positive_int, default=1, help="torch threads")
    tr.add_argument("--resume", action="store_true", help="continue DIR's last checkpoint")
    tr.add_argument("--quiet", action="store_true", help="no progress bar")
    tr.set_defaults(func=cmd_train)
