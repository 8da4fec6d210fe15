"""Every error ssa_marl raises on purpose: one base class, one subclass per kind.

Catch :class:`SSAMarlError` for all of them, or a kind for one. The kinds of bad input also
derive from ``ValueError`` (as before 0.5), and the command line reports each of them as one
line on stderr with exit status 2; :class:`EpisodeError` (a policy or the environment failed
in an episode) exits with status 1.

>>> import ssa_marl
>>> try:
...     ssa_marl.load_scenario("no_such_scenario")
... except ssa_marl.SSAMarlError as exc:
...     print(type(exc).__name__, isinstance(exc, ValueError))
ScenarioError True
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple


class SSAMarlError(Exception):
    """The base class of every error ssa_marl raises on purpose: catch it to handle them all
    (an error of a library underneath, e.g. numpy's, is not one)."""


class Problem(NamedTuple):
    """One problem in a scenario: where it came from, the YAML path and what is wrong."""

    source: str  # e.g. "scenario 'x.yaml'" or "overrides"
    path: str  # dotted YAML path with list indices, e.g. "sensors.sites[1].lat_deg"; may be ""
    message: str  # "got ...; allowed: ..."

    def __str__(self) -> str:
        if self.path:
            return f"{self.source}: {self.path}: {self.message}"
        return f"{self.source}: {self.message}"


class ScenarioError(SSAMarlError, ValueError):
    """An invalid scenario file, mapping or override; one line per problem.

    Args:
        problems: the :class:`Problem` s, or one message (then a single problem of source
            ``"scenario"`` with no path).

    Attributes:
        problems: the list of :class:`Problem` s.
        path: the first problem's YAML path (``""`` if it has none).
    """

    def __init__(self, problems: Sequence[Problem] | str):
        if isinstance(problems, str):
            problems = [Problem("scenario", "", problems)]
        self.problems: list[Problem] = list(problems)
        super().__init__("\n".join(str(p) for p in self.problems))

    @property
    def path(self) -> str:
        """The dotted YAML path of the first problem (``"sensors.sites[1].lat_deg"``), or
        ``""`` when it names none (a problem with the whole file or mapping)."""
        return self.problems[0].path if self.problems else ""

    def __reduce__(self) -> tuple:  # keep the problems across pickling (subprocess envs)
        return (type(self), (self.problems,))


class ActionError(SSAMarlError, ValueError):
    """An action an environment cannot take: not an integer in ``0..N``, a missing or unknown
    agent, or (``masks.on_invalid_action: raise``) a masked action. The message names the agent
    (or copy and sensor) and the allowed values."""


class PolicyError(SSAMarlError, ValueError):
    """A policy spec that cannot be built, or a policy that cannot run a scenario or scheme."""


class TrainingError(SSAMarlError, ValueError):
    """Bad training arguments, or an output directory of another run."""


class SweepError(TrainingError):
    """A bad sweep file, or an output directory of another sweep."""


class RunDirError(SSAMarlError, ValueError):
    """A run directory that belongs to another run, or that cannot be read."""


class ExperimentError(SSAMarlError, ValueError):
    """Bad experiment arguments (schemes, counts, backend) or an output directory of another
    run."""


class BackendError(ExperimentError):
    """A backend that cannot run here: unknown, or Ray asked for without the ``ray`` extra."""


class EpisodeError(SSAMarlError, RuntimeError):
    """An episode failed (a policy or the environment raised); names the policy, scheme,
    episode and seed."""


class UsageError(SSAMarlError, ValueError):
    """Bad command-line input."""


def exception_line(exc: BaseException, limit: int = 200) -> str:
    """An exception as a part of a one-line message: its type and the start of its text.

    Args:
        exc: the exception.
        limit: the characters of its text kept.

    Returns:
        ``"Type: text"``, the text's whitespace (line breaks included) collapsed.

    Example:
        >>> exception_line(KeyError("scheme")), exception_line(ValueError("a\\n  b"), limit=3)
        ("KeyError: 'scheme'", 'ValueError: a b')
    """
    return f"{type(exc).__name__}: {' '.join(str(exc).split())[:limit]}"


__all__ = [
    "ActionError",
    "BackendError",
    "EpisodeError",
    "ExperimentError",
    "PolicyError",
    "Problem",
    "RunDirError",
    "SSAMarlError",
    "ScenarioError",
    "SweepError",
    "TrainingError",
    "UsageError",
    "exception_line",
]
