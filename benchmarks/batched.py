"""Batched worlds against the single environment, in one run: environment steps per second,
MaskablePPO training throughput and a slice of the Chapter 6 grid.

Run: ``.venv/bin/python benchmarks/batched.py [--quick]`` (needs the train extra; the numba
rows need the fast extra). One thread, one core. Prints the tables of ``docs/performance.md``:

* environment steps per second over whole episodes of the centralised tasker (the single env,
  random allowed actions) and of :class:`~ssa_marl.envs.vector.BatchedTaskers` with ``E`` copies
  (one episode each, 4 for E = 1), for the corrected
  encoding study at N in {5, 10, 20, 40} (M = 1) and the corrected masking study at N = 100
  (M = 3), with the numpy and the numba kernels (``ssa_marl.physics.kernels``), as ratios to
  the single env of the same kernels. Both step the world, build every observation, mask and
  reward and start every episode (forecasts included);
* the single env's step time at N = 100, M = 3;
* MaskablePPO (our default hyper-parameters, centralised, the encoding study at N = 10):
  environment steps per second of ``model.learn`` on ``make_vec_env(num_envs=8)`` (today's
  copies) and on ``vector_env(64)`` (batched), updates included;
* a slice of the Chapter 6 grid (``sweeps/dissertation_ch6.yaml``: masked recurrent PPO,
  N = 10, T = 200) trained on 1 copy and on 16 batched copies, extrapolated to the 1,440 trials
  x 80,000 steps of the grid.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

import ssa_marl
from ssa_marl.envs.engine import BatchedTaskers
from ssa_marl.physics import kepler, kernels

CASES = [("environment_encoding_study_corrected", n) for n in (5, 10, 20, 40)] + [
    ("action_masking_study_corrected", 100)
]


def _actions(masks: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A random allowed action per copy and sensor: ``masks [E, N + 1, M]`` -> ``[E, M]``."""
    scores = np.where(masks, rng.random(masks.shape), -1.0)
    return scores.argmax(axis=1)


def single_rate(name: str, n: int, episodes: int) -> float:
    """Whole episodes of one tasker, resets included."""
    tasker = ssa_marl.CentralisedTasker(
        ssa_marl.parallel_env(name, overrides={"targets.count": n}, catalogue_view=False)
    )
    rng = np.random.default_rng(0)
    m = tasker.parallel_env.num_sensors
    steps = 0
    t0 = time.perf_counter()
    for k in range(episodes):
        tasker.reset(seed=k)
        done = False
        while not done:
            masks = tasker.action_masks().reshape(1, m, -1).transpose(0, 2, 1)
            _, _, terminated, truncated, _ = tasker.step(_actions(masks, rng)[0])
            done, steps = terminated or truncated, steps + 1
    return steps / (time.perf_counter() - t0)


def batched_rate(name: str, n: int, copies: int, episodes: int) -> float:
    """``episodes`` whole episodes of every copy (one horizon each), resets included."""
    engine = BatchedTaskers(name, copies, {"targets.count": n})
    rng = np.random.default_rng(0)
    rounds = episodes * engine.scenario.horizon_steps
    t0 = time.perf_counter()
    engine.reset(list(range(copies)))
    for _ in range(rounds):
        engine.step(_actions(engine.masks, rng))
    return rounds * copies / (time.perf_counter() - t0)


def env_table(sizes: tuple[int, ...]) -> None:
    names = ["numpy"] + (["numba"] if _has_numba() else [])
    header = "| scenario | N | M | kernel | single env | " + " | ".join(f"E = {e}" for e in sizes)
    print(header + " |")
    print("|---|---:|---:|---|---:|" + "---:|" * len(sizes))
    for kernel in names:
        kernels.set_kernel(kernel)
        kepler.propagate_counted(np.array([7000.0, 0, 0, 0, 7.5, 0]), 1.0)  # load/compile first
        for name, n in CASES:
            m = 3 if "masking" in name else 1
            single = single_rate(name, n, 8)
            cells = []
            for copies in sizes:
                rate = batched_rate(name, n, copies, 1 if copies >= 8 else 4)
                cells.append(f"{rate:,.0f} ({rate / single:.1f}x)")
            short = "masking" if "masking" in name else "encoding"
            print(f"| {short} | {n} | {m} | {kernel} | {single:,.0f} | " + " | ".join(cells) + " |")
        if name.startswith("action"):
            print(f"single env step at N = 100, M = 3 ({kernel}): {1e3 / single:.2f} ms")
    kernels.set_kernel("numpy")


def _has_numba() -> bool:
    try:
        import numba  # noqa: F401
    except ImportError:
        return False
    return True


def training_rate(batched: bool, copies: int, steps: int) -> float:
    from ssa_marl.training import make_vec_env
    from ssa_marl.training.config import TrainConfig
    from ssa_marl.training.models import build_model

    name = "environment_encoding_study_corrected"
    overrides = {"targets.count": 10}
    config = TrainConfig(name, "centralised", num_envs=copies, timesteps=steps, overrides=overrides)
    vec = make_vec_env(
        name, scheme="centralised", num_envs=copies, overrides=overrides, batched=batched
    )
    model = build_model(config, vec, 0, ssa_marl.load_scenario(name, overrides))
    t0 = time.perf_counter()
    model.learn(total_timesteps=steps)
    rate = model.num_timesteps / (time.perf_counter() - t0)
    vec.close()
    return rate


def chapter6_slice(batched: bool, copies: int, steps: int) -> float:
    from ssa_marl.training.sweep_runner import run_trial
    from ssa_marl.training.sweep_spec import read_sweep, trials

    spec = read_sweep("dissertation_ch6")
    trial = next(t for t in trials(spec) if t.params["set.targets.count"] == 10
                 and t.params["set.horizon_steps"] == 200)  # fmt: skip
    fields = {**trial.fields, "timesteps": steps, "num_envs": copies, "batched": batched}
    with tempfile.TemporaryDirectory() as out:
        result = run_trial(fields, str(Path(out) / "t"))
    return result["env_steps"] / result["wall_time_s"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer steps (a smoke run)")
    args = parser.parse_args()
    torch.set_num_threads(1)
    env_table((1, 8, 64) if args.quick else (1, 8, 64, 256))
    learn = 2048 if args.quick else 16384
    today = training_rate(False, 8, learn)
    batched = training_rate(True, 64, learn)
    print(f"MaskablePPO, encoding N = 10, centralised: 8 copies {today:,.0f} env steps/s, "
          f"64 batched copies {batched:,.0f} ({batched / today:.1f}x)")  # fmt: skip
    slice_steps = 4000 if args.quick else 8000
    one = chapter6_slice(False, 1, slice_steps)
    many = chapter6_slice(True, 16, slice_steps)
    total = 1440 * 80_000
    print(
        f"Chapter 6 slice (masked recurrent PPO, N = 10, T = 200, {slice_steps} steps): "
        f"1 copy {one:.0f} env steps/s ({total / one / 3600:.0f} core-hours for the grid), "
        f"16 batched copies {many:.0f} ({total / many / 3600:.0f} core-hours)"
    )


if __name__ == "__main__":
    main()
