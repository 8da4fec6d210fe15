"""What several commands of ``ssa-marl`` share: the ``--help`` formatter, the arguments common
to the commands taking a SCENARIO, the argument types and the readings of their values."""

from __future__ import annotations

import argparse
from typing import NoReturn

from ssa_marl.errors import UsageError
from ssa_marl.scenario import load_scenario, parse_override
from ssa_marl.types import SCHEMES, check_scheme


class Help(argparse.HelpFormatter):
    """``--help`` states every default (where the help text does not already).

    Example:
        >>> parser = argparse.ArgumentParser(prog="demo", formatter_class=Help)
        >>> _ = parser.add_argument("--seed", type=int, default=0, help="base random seed")
        >>> "base random seed (default: 0)" in parser.format_help()
        True
    """

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if (
            any(action.default is nothing for nothing in (None, False, argparse.SUPPRESS))
            or action.required
            or "default" in text
        ):
            return text
        return f"{text} (default: %(default)s)" if text else "default: %(default)s"


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line, as every other bad input's: ``PROG: error:
    MESSAGE (PROG --help lists the options)`` on stderr and exit status 2, without the usage
    block argparse prints first. Its subcommands' parsers are of the same class.

    Example:
        >>> import contextlib, io
        >>> parser = Parser(prog="demo")
        >>> _ = parser.add_argument("--episodes", type=positive_int)
        >>> err = io.StringIO()
        >>> with contextlib.redirect_stderr(err):
        ...     try:
        ...         parser.parse_args(["--episodes", "-5"])
        ...     except SystemExit as exit:
        ...         print(exit.code)
        2
        >>> print(err.getvalue(), end="")
        demo: error: argument --episodes: expected a whole number >= 1, got '-5' (demo --help lists the options)
    """  # noqa: E501

    def error(self, message: str) -> NoReturn:
        """Print ``message`` as one line and exit with status 2 (argparse's hook)."""
        self.exit(2, f"{self.prog}: error: {message} ({self.prog} --help lists the options)\n")


def command(sub: argparse._SubParsersAction, name: str, *, help: str, description: str):
    """A command's parser: ``sub.add_parser`` with the ``--help`` formatter that states every
    default (:class:`Help`), as every ``ssa-marl`` command has it.

    Args:
        sub: the subcommands of the ``ssa-marl`` parser.
        name: the command (``"run"``).
        help: its line in ``ssa-marl --help``.
        description: its ``--help`` text.

    Returns:
        The command's ``argparse.ArgumentParser``.

    Example:
        >>> sub = Parser(prog="ssa-marl").add_subparsers(dest="command")
        >>> run = command(sub, "run", help="one episode", description="Run one episode.")
        >>> run.prog, run.formatter_class is Help
        ('ssa-marl run', True)
    """
    return sub.add_parser(name, formatter_class=Help, help=help, description=description)


def common(p: argparse.ArgumentParser) -> None:
    """Add the arguments of every command taking a SCENARIO: ``scenario``, ``--seed``, ``--set``.

    Args:
        p: the command's parser.

    Example:
        >>> parser = argparse.ArgumentParser()
        >>> common(parser)
        >>> args = parser.parse_args(["tiny", "--set", "targets.count=4"])
        >>> args.scenario, args.seed, args.set
        ('tiny', 0, ['targets.count=4'])
    """
    p.add_argument("scenario", help="bundled scenario name or path to a YAML file")
    p.add_argument("--seed", type=int, default=0, help="base random seed")
    p.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        help="override a scenario key, e.g. --set targets.count=40 (repeatable)",
    )


def trust_argument(p: argparse.ArgumentParser) -> None:
    """Add ``--trust-models`` (load pickled model files) to a command running policies.

    Args:
        p: the command's parser.

    Example:
        >>> parser = argparse.ArgumentParser()
        >>> trust_argument(parser)
        >>> parser.parse_args([]).trust_models, parser.parse_args(["--trust-models"]).trust_models
        (False, True)
    """
    p.add_argument(
        "--trust-models",
        action="store_true",
        help="load pickled model files (an SB3 .zip without weights beside it, an RLlib "
        "checkpoint): they can run code, so only files you trust (docs/policies.md)",
    )


def backend_arguments(parser: argparse.ArgumentParser) -> None:
    """Add ``--backend`` (local or ray) and ``--address`` (the Ray cluster) to a command.

    Args:
        parser: the command's parser.

    Example:
        >>> parser = argparse.ArgumentParser()
        >>> backend_arguments(parser)
        >>> args = parser.parse_args(["--backend", "ray"])
        >>> args.backend, args.address
        ('ray', None)
    """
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


def non_negative_int(text: str) -> int:
    """The argument type of a whole number >= 0.

    Args:
        text: the argument as written.

    Returns:
        The number.

    Raises:
        argparse.ArgumentTypeError: not a whole number >= 0.

    Example:
        >>> non_negative_int("0")
        0
        >>> non_negative_int("-1")
        Traceback (most recent call last):
        ...
        argparse.ArgumentTypeError: expected a whole number >= 0, got '-1'
    """
    return _whole_number(text, 0)


def _whole_number(text: str, minimum: int) -> int:
    try:
        value = int(text)
    except ValueError:
        value = minimum - 1
    if value < minimum:
        raise argparse.ArgumentTypeError(f"expected a whole number >= {minimum}, got {text!r}")
    return value


def positive_int(text: str) -> int:
    """The argument type of a whole number >= 1.

    Args:
        text: the argument as written.

    Returns:
        The number.

    Raises:
        argparse.ArgumentTypeError: not a whole number >= 1.

    Example:
        >>> positive_int("100")
        100
        >>> positive_int("0")
        Traceback (most recent call last):
        ...
        argparse.ArgumentTypeError: expected a whole number >= 1, got '0'
    """
    return _whole_number(text, 1)


def scenario_from_args(args: argparse.Namespace):
    """The scenario of the parsed arguments: ``scenario`` with the ``--set`` overrides.

    Args:
        args: the parsed arguments (``scenario``, ``set``).

    Returns:
        The validated :class:`~ssa_marl.scenario.Scenario`.

    Raises:
        ScenarioError: the scenario or a ``--set`` override is invalid.

    Example:
        >>> args = argparse.Namespace(scenario="action_masking_study", set=["targets.count=3"])
        >>> scenario_from_args(args).targets.count
        3
    """
    overrides = dict(parse_override(text) for text in args.set or [])
    return load_scenario(args.scenario, overrides or None)


def policy_list(text: str, trust: bool = False) -> list[str]:
    """The policy specs of a comma-separated ``--policies``, trusted with ``--trust-models``.

    Args:
        text: the comma-separated policy specs.
        trust: add ``trust=true`` to the specs of pickled model files.

    Returns:
        The policy specs.

    Raises:
        UsageError: no policy name.

    Example:
        >>> policy_list("greedy, random,")
        ['greedy', 'random']
        >>> policy_list("greedy,sb3:run", trust=True)
        ['greedy', 'sb3:run?trust=true']
    """
    from ssa_marl.policies.registry import trusted

    names = [p.strip() for p in text.split(",") if p.strip()]
    if not names:
        raise UsageError("--policies needs at least one policy name")
    return [trusted(name) for name in names] if trust else names


def schemes(text: str) -> list[str]:
    """The schemes of ``--scheme``: one scheme, or ``both``.

    Args:
        text: a scheme name or ``both``.

    Returns:
        The scheme names.

    Raises:
        UsageError: not a scheme nor ``both``.

    Example:
        >>> schemes("both"), schemes("centralised")
        (['decentralised', 'centralised'], ['centralised'])
    """
    if text == "both":
        return list(SCHEMES)
    return [check_scheme(text, UsageError, "--scheme (or both)")]


def key_values(items: list[str] | None, flag: str) -> dict:
    """The ``KEY=VALUE`` arguments of a repeatable flag (``--hyper``) as a dict.

    Args:
        items: the arguments as written (``None``: none given).
        flag: the flag, for the message.

    Returns:
        ``{key: value}``, each value read as YAML.

    Raises:
        UsageError: an argument that is not ``KEY=VALUE``.

    Example:
        >>> key_values(["learning_rate=1e-4", "net_arch=[64,64]"], "--hyper")
        {'learning_rate': 0.0001, 'net_arch': [64, 64]}
    """
    from ssa_marl.scenario.reading import read_key_value

    out = {}
    for text in items or []:
        try:
            key, value = read_key_value(text)
        except ValueError as exc:
            raise UsageError(f"{flag} {text!r}: {exc} (e.g. learning_rate=3e-4)") from None
        out[key] = value
    return out
