"""Episodes per second of the episode runners ``compare`` uses, trained model against heuristics,
in one run.

Run: ``.venv/bin/python benchmarks/compare_speed.py [--episodes K] [--repeats R] [--quick]``
(needs the train extra). One thread, one process, the best of ``R`` repeats. On the corrected
masking study at N = 20 (M = 3, 288 steps), each policy plays ``K`` episodes in each scheme:

* ``batch 1``: one episode at a time (``compare --batch 1``, :func:`run_episode`);
* ``batch K``: the ``K`` episodes as one batched world (``compare --batch K``,
  :func:`run_episodes`).

The zoo model (``sb3:zoo/masking100_bc``, trained on four observation features where the
scenario has two) is timed twice: as it runs now, every sensor of every episode of a step in one
forward pass with its own observations built from the world (``one pass``), and with
:meth:`~ssa_marl.policies.base.Policy.act_each` / ``act_joint_each`` replaced by the base class's
one call per instance (``per instance``, the forward pass per sensor that ``compare`` made
before), which decides the same actions.
"""

from __future__ import annotations

import argparse
import time

import torch

from ssa_marl.experiments.episodes import run_episode, run_episodes
from ssa_marl.policies.base import Policy
from ssa_marl.scenario import load_scenario
from ssa_marl.training.policy import SB3Policy

MODEL = "sb3:zoo/masking100_bc"


ONE_PASS = {
    name: SB3Policy.__dict__[name] for name in ("act_each", "act_joint_each", "act", "act_joint")
}


def _act(self, observation, mask, info):  # one instance, one row: its own forward pass
    return int(
        ONE_PASS["act_each"].__func__(SB3Policy, [self], observation[None], mask[None], [info])[0]
    )


def _act_joint(self, observations, masks, info):
    return ONE_PASS["act_joint_each"].__func__(
        SB3Policy, [self], observations[None], masks[None], [info]
    )[0]


def per_instance(enabled: bool) -> None:
    """SB3Policy asks each instance alone, as before (one forward pass per sensor, or per
    episode centralised), or (not ``enabled``) all at once, as it does."""
    if not enabled:
        for name, method in ONE_PASS.items():
            setattr(SB3Policy, name, method)
        return
    SB3Policy.act_each = classmethod(Policy.act_each.__func__)  # type: ignore[method-assign]
    SB3Policy.act_joint_each = classmethod(Policy.act_joint_each.__func__)  # type: ignore[method-assign]
    SB3Policy.act, SB3Policy.act_joint = _act, _act_joint  # type: ignore[method-assign]


def episodes_per_second(scenario, policy: str, scheme: str, episodes: int, batch: int) -> float:
    seeds = list(range(episodes))
    t0 = time.perf_counter()
    if batch == 1:
        for seed in seeds:
            run_episode(scenario, policy, scheme, seed)
    else:
        for start in range(0, episodes, batch):
            run_episodes(scenario, policy, scheme, seeds[start : start + batch])
    return episodes / (time.perf_counter() - t0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=16)
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--quick", action="store_true", help="4 episodes, a 48-step horizon")
    args = parser.parse_args()
    torch.set_num_threads(1)
    overrides = {"targets.count": 20}
    episodes = args.episodes
    if args.quick:
        overrides["horizon_steps"], episodes = 48, 4
    scenario = load_scenario("action_masking_study_corrected", overrides)
    run_episode(scenario, MODEL, "decentralised", 0)  # load the model once, untimed
    rows = [(p, p) for p in ("random", "greedy", "forecast_greedy")]
    rows += [(f"{MODEL} (one pass)", MODEL), (f"{MODEL} (per instance)", MODEL)]
    print(f"N = 20, M = 3, {scenario.horizon_steps} steps, {episodes} episodes per cell")
    print(f"| policy | scheme | batch 1 (episodes/s) | batch {episodes} (episodes/s) |")
    print("| --- | --- | --- | --- |")
    for label, policy in rows:
        per_instance(label.endswith("(per instance)"))
        for scheme in ("decentralised", "centralised"):
            single, batched = (
                max(episodes_per_second(scenario, policy, scheme, episodes, batch)
                    for _ in range(args.repeats))
                for batch in (1, episodes)
            )  # fmt: skip
            print(f"| {label} | {scheme} | {single:.2f} | {batched:.2f} |", flush=True)
    per_instance(False)


if __name__ == "__main__":
    main()
