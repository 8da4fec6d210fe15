"""A policy whose process dies once, mid-episode (tests of worker loss on the Ray backend).

``SSA_MARL_TEST_CRASH_MARKER`` names a file: the first process to create it exits at once at
its third step (``os._exit``, as a killed worker would); every later episode plays greedy.
"""

from __future__ import annotations

import os

from ssa_marl.policies.heuristics import GreedyPolicy


class CrashOnceGreedy(GreedyPolicy):
    name = "crash_once_greedy"

    def reset(self, seed=None) -> None:
        super().reset(seed)
        self.steps = 0

    def act(self, observation, mask, info) -> int:
        self.steps += 1
        marker = os.environ.get("SSA_MARL_TEST_CRASH_MARKER")
        if self.steps == 3 and marker:
            try:
                os.close(os.open(marker, os.O_CREAT | os.O_EXCL))
            except FileExistsError:
                pass
            else:
                os._exit(1)
        return super().act(observation, mask, info)


def fail_on_two(x: int) -> int:
    """A job that raises for ``x == 2`` (an exception, not a dead worker: never retried)."""
    if x == 2:
        from ssa_marl.experiments import EpisodeError

        raise EpisodeError("episode 2 failed")
    return x


def fail_first(x: int, flag: str) -> int:
    """Job 0 writes ``flag`` and raises; every other job waits for ``flag`` (up to 30 s), then
    half a second more, and returns ``x``: a job still running when another fails."""
    import time
    from pathlib import Path

    if x == 0:
        from ssa_marl.experiments import EpisodeError

        Path(flag).touch()
        raise EpisodeError("episode 0 failed")
    deadline = time.monotonic() + 30.0
    while not Path(flag).exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.5)
    return x
