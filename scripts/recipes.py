"""Run the reference training recipes of ``docs/training.md`` and measure them.

For each recipe: ``ssa-marl train`` (through :func:`ssa_marl.training.train.train`) into
``OUT/<name>/model``, then a paired ``compare`` of the trained model — deterministic and
stochastic — against ``random`` and ``greedy`` on ``--episodes`` episodes whose seeds start at
``--eval-seed`` (never used in training, whose copies start from seeds 0, 1, ...), into
``OUT/<name>/compare``. Prints a Markdown table (also ``OUT/recipes.md``) and copies each
learning curve to ``docs/figures/recipe_<name>.png``. Both steps resume, so re-running is cheap.

    .venv/bin/python scripts/recipes.py                  # every recipe (hours on 2 cores)
    .venv/bin/python scripts/recipes.py --only masking20_decentralised --episodes 20
"""

from __future__ import annotations

import argparse
import json
import shlex
import shutil
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ssa_marl.experiments import compare
from ssa_marl.experiments.rundir import read_episodes
from ssa_marl.experiments.training_runs import CURVE_FILE
from ssa_marl.scenario import load_scenario
from ssa_marl.training.config import TrainConfig
from ssa_marl.training.train import train

REPO = Path(__file__).resolve().parents[1]
MASKING, ENCODING = "action_masking_study_corrected", "environment_encoding_study_corrected"


@dataclass(frozen=True)
class Recipe:
    name: str
    scenario: str
    scheme: str
    timesteps: int
    overrides: dict = field(default_factory=dict)
    hyper: dict = field(default_factory=lambda: {"net_arch": [64, 64]})
    net: str = "target_scoring"
    num_envs: int = 2
    metric: str = "mean_trace_pos_final_km2"  # lower is better
    better: str = "lower"

    def config(self) -> TrainConfig:
        return TrainConfig(
            self.scenario,
            self.scheme,
            algo="maskable_ppo",
            timesteps=self.timesteps,
            seed=0,
            num_envs=self.num_envs,
            overrides=dict(self.overrides),
            hyper=dict(self.hyper),
            net=self.net,
        )

    def command(self, out: Path) -> str:
        sets = "".join(f" --set {k}={v}" for k, v in self.overrides.items())
        hyper = "".join(f" --hyper {k}={v}".replace(" ", "") for k, v in self.hyper.items())
        hyper = hyper.replace("--hyper", " --hyper ")
        return (
            f"ssa-marl train {self.scenario} --scheme {self.scheme} --net {self.net} --timesteps "
            f"{self.timesteps} --num-envs {self.num_envs}{sets}{hyper} --out {out}"
        )


RECIPES = [
    Recipe("masking20_decentralised", MASKING, "decentralised", 300_000, {"targets.count": 20}),
    Recipe("masking20_centralised", MASKING, "centralised", 300_000, {"targets.count": 20}),
    Recipe("masking100_decentralised", MASKING, "decentralised", 300_000),
    Recipe("masking100_centralised", MASKING, "centralised", 300_000),
    Recipe(
        "encoding10_decentralised",
        ENCODING,
        "decentralised",
        200_000,
        {},
        metric="custody_fraction_final",
        better="higher",
    ),
    Recipe(
        "encoding10_centralised",
        ENCODING,
        "centralised",
        200_000,
        {},
        metric="custody_fraction_final",
        better="higher",
    ),
]


def paired(episodes: list[dict], a: str, b: str, metric: str, better: str) -> tuple[int, int]:
    """(episodes where policy a is strictly better than b, episodes compared)."""
    by = {(e["policy"], e["episode"]): e[metric] for e in episodes}
    keys = sorted(k for (p, k) in by if p == a and (b, k) in by)
    sign = -1 if better == "lower" else 1
    wins = sum(sign * (by[(a, k)] - by[(b, k)]) > 0 for k in keys)
    return wins, len(keys)


def run(recipe: Recipe, out: Path, episodes: int, eval_seed: int, workers: int) -> dict:
    model_dir = out / recipe.name / "model"
    result = train(recipe.config(), model_dir, resume=model_dir.exists(), progress=True,
                   command=shlex.split(recipe.command(model_dir)))  # fmt: skip
    wall = None if result.already_finished or result.resumed_from else result.wall_time_s
    shutil.copy(model_dir / CURVE_FILE, REPO / "docs" / "figures" / f"recipe_{recipe.name}.png")
    scenario = load_scenario(recipe.scenario, recipe.overrides or None)
    deterministic, stochastic = f"sb3:{model_dir}", f"sb3:{model_dir}?deterministic=false"
    policies = ["random", "greedy", deterministic, stochastic]
    compare_dir = out / recipe.name / "compare"
    compare(scenario, policies, [recipe.scheme], episodes, eval_seed, compare_dir,
            workers=workers, progress=True)  # fmt: skip
    rows, _ = read_episodes(compare_dir)
    medians = {
        p: float(np.median([r[recipe.metric] for r in rows if r["policy"] == p])) for p in policies
    }
    summary = {
        "recipe": recipe.name,
        "command": recipe.command(model_dir),
        "train_wall_s": wall,
        "env_steps": result.env_steps,
        "metric": recipe.metric,
        "median": medians,
    }
    for label, spec in (("deterministic", deterministic), ("stochastic", stochastic)):
        for rival in ("random", "greedy"):
            summary[f"{label}_beats_{rival}"] = paired(
                rows, spec, rival, recipe.metric, recipe.better
            )
    (out / recipe.name / "summary.json").write_text(json.dumps(summary, indent=2))
    return summary


def table(summaries: list[dict]) -> str:
    lines = [
        "| recipe | metric | random | greedy | trained, deterministic | trained, stochastic |"
        " det. beats random | sto. beats random | sto. beats greedy | train wall |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for s in summaries:
        med = list(s["median"].values())
        wall = f"{s['train_wall_s'] / 60:.0f} min" if s["train_wall_s"] else "(resumed)"
        lines.append(
            f"| {s['recipe']} | {s['metric']} | {med[0]:.4g} | {med[1]:.4g} | {med[2]:.4g} | "
            f"{med[3]:.4g} | {s['deterministic_beats_random'][0]}/"
            f"{s['deterministic_beats_random'][1]} | {s['stochastic_beats_random'][0]}/"
            f"{s['stochastic_beats_random'][1]} | {s['stochastic_beats_greedy'][0]}/"
            f"{s['stochastic_beats_greedy'][1]} | {wall} |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=REPO / "runs" / "recipes")
    parser.add_argument("--only", help="comma-separated recipe names")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--eval-seed", type=int, default=1000)
    parser.add_argument("--workers", type=int, default=1)
    args = parser.parse_args()
    wanted = set(args.only.split(",")) if args.only else None
    summaries = [
        run(r, args.out, args.episodes, args.eval_seed, args.workers)
        for r in RECIPES
        if wanted is None or r.name in wanted
    ]
    text = table(summaries)
    (args.out / "recipes.md").write_text(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
