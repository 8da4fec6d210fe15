"""The dissertation's training experiments, reproduced with ``ssa-marl train`` and ``compare``.

* Chapter 4 (Tables 4.1-4.2): the masking policy (MaskablePPO, masks enforced) and the eight
  penalty policies (PPO, ``masks.enforce: false``, ``invalid_action_penalty`` epsilon_nv of
  Table 3.3), all with ``--preset dissertation_ch3`` in the centralised scheme (the
  dissertation's single agent), on the action masking study in the dissertation's filter mode
  (``docs/reproduction.md`` variant (a)) and on the corrected study; then a 100-episode paired
  Monte Carlo of every trained policy against greedy and random, per variant.
* Chapter 6 (Tables 6.1, 6.5, 6.6, C.5): ``--algo maskable_recurrent_ppo --preset
  dissertation_ch5`` (FC [250, 100] -> LSTM 64 -> mask, learning rate 1e-5: one point of the
  Table 5.9 grid) on the environment encoding study (T = 200, episodes ending once every target
  is lost, Sec. 6.2.1) for a reduced set of catalogue sizes, in the dissertation's filter mode
  and corrected; then a 50-episode validation against greedy and random (Sec. 5.8).

Budgets are a ``--fraction`` of the dissertation's (Ch. 4: 200 x 4000 steps, default 0.1;
Ch. 6: 20 x 4000, default 1); ``--fraction 1`` runs the full budget. Everything resumes.
Markdown tables are printed and written to ``OUT/tables.md``.

    .venv/bin/python scripts/dissertation_training.py                 # both chapters
    .venv/bin/python scripts/dissertation_training.py --chapter 6 --sizes 5,10
"""

from __future__ import annotations

import argparse
import csv
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from ssa_marl.experiments import compare
from ssa_marl.experiments.rundir import read_episodes
from ssa_marl.experiments.training_runs import PROGRESS_FILE
from ssa_marl.scenario import load_scenario
from ssa_marl.training.config import PRESET_TIMESTEPS, TrainConfig
from ssa_marl.training.train import train

REPO = Path(__file__).resolve().parents[1]
TABLES = yaml.safe_load((REPO / "scripts" / "data" / "dissertation_training.yaml").read_text())
PENALTIES = (0.001, 0.01, 0.1, 0.2, 0.4, 0.6, 0.8, 1.0)
CH4_VARIANTS = {
    "dissertation": ("action_masking_study", {"filter.square_root": "dissertation",
                                              "sensors.measurement_requires_visibility": False}),
    "corrected": ("action_masking_study_corrected", {}),
}  # fmt: skip
CH6_VARIANTS = {
    "dissertation": ("environment_encoding_study", {"filter.square_root": "dissertation"}),
    "corrected": ("environment_encoding_study_corrected", {}),
}


@dataclass(frozen=True)
class Trained:
    name: str
    scenario: str
    overrides: dict  # the scenario of the experiment (evaluation)
    algo: str
    preset: str
    timesteps: int
    train_overrides: dict = field(default_factory=dict)  # on top, for training only

    def train(self, out: Path) -> Path:
        config = TrainConfig(
            self.scenario, "centralised", algo=self.algo, preset=self.preset,
            timesteps=self.timesteps, overrides={**self.overrides, **self.train_overrides},
        )  # fmt: skip
        target = out / "models" / self.name
        train(config, target, resume=target.exists(), progress=True)
        return target


def chapter4(out: Path, fraction: float, episodes: int, workers: int) -> str:
    steps = round(PRESET_TIMESTEPS["dissertation_ch3"] * fraction)
    sections = []
    for variant, (scenario, base) in CH4_VARIANTS.items():
        runs = [Trained(f"ch4_{variant}_masking", scenario, base, "maskable_ppo",
                        "dissertation_ch3", steps)]  # fmt: skip
        for eps in PENALTIES:
            penalty = {**base, "masks.enforce": False, "reward.components[2].epsilon": eps}
            runs.append(Trained(f"ch4_{variant}_penalty_{eps:g}", scenario, penalty, "ppo",
                                "dissertation_ch3", steps))  # fmt: skip
        rows = []
        for run in runs:
            model = run.train(out)
            # Penalty policies act in the penalty scheme, so each needs its own comparison.
            label = run.name.split(f"ch4_{variant}_")[1]
            benchmarks = label == "masking"  # greedy and random once per variant
            spec = f"sb3:{model}" if benchmarks else f"sb3:{model}?masked=false"  # as trained
            target = out / "compare" / run.name
            records = evaluate(target, run, spec, episodes, workers, benchmarks)
            rows.append((label, records[spec]))
            if benchmarks:
                rows += [(p, records[p]) for p in ("greedy", "random")]
        sections.append(table_4_2(variant, steps, rows, episodes))
    return "\n\n".join(sections)


def evaluate(target: Path, run: Trained, spec: str, episodes: int, workers: int,
             benchmarks: bool = True, eval_seed: int = 1000) -> dict[str, list[dict]]:  # fmt: skip
    """Paired episodes (seeds from ``eval_seed``, unseen in training) of the trained policy
    ``spec``, with greedy and random if ``benchmarks``; records per policy."""
    scenario = load_scenario(run.scenario, run.overrides or None)
    policies = [*(("greedy", "random") if benchmarks else ()), spec]
    compare(scenario, policies, ["centralised"], episodes, eval_seed, target, workers=workers)
    out: dict[str, list[dict]] = {p: [] for p in policies}
    for record in read_episodes(target)[0]:
        out[record["policy"]].append(record)
    return out


def med(records: list[dict], key: str, scale: float = 1.0) -> float:
    values = [r[key] for r in records if r[key] is not None]
    return float(np.median(values)) * scale if values else float("nan")


def table_4_2(variant: str, steps: int, rows: list[tuple[str, list[dict]]], episodes: int) -> str:
    ref = TABLES["table_4_2"]
    lines = [
        f"#### Chapter 4, {variant} filter mode: medians over {episodes} episodes, trained "
        f"{steps} steps ({steps / 800_000:.0%} of the dissertation's budget)",
        "",
        "| policy | P̄(T) km² | diss. | F_na % | diss. | F_ia % | diss. | F_wo % | diss. |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for label, records in rows:
        key = label if label in ref else f"penalty_{label.split('_')[1]}"
        d = ref.get(key, [float("nan")] * 4)
        ours = (
            med(records, "mean_trace_pos_final_km2"),
            med(records, "null_action_fraction", 100),
            med(records, "invalid_action_fraction", 100),
            med(records, "wasted_opportunity_fraction", 100),
        )
        lines.append(
            f"| {label.replace('_', ' ε_nv = ')} | {ours[0]:.3g} | {d[0]:.3g} | {ours[1]:.1f} | "
            f"{d[1]:.1f} | {ours[2]:.1f} | {d[2]:.1f} | {ours[3]:.1f} | {d[3]:.1f} |"
        )
    return "\n".join(lines)


def chapter6(out: Path, fraction: float, sizes: list[int], episodes: int, workers: int) -> str:
    steps = round(PRESET_TIMESTEPS["dissertation_ch5"] * fraction)
    sections = []
    for variant, (scenario, base) in CH6_VARIANTS.items():
        rows = []
        for n in sizes:
            run = Trained(
                f"ch6_{variant}_N{n}", scenario, {**base, "targets.count": n},
                "maskable_recurrent_ppo", "dissertation_ch5", steps,
                train_overrides={"terminate_when_all_lost": True},
            )  # fmt: skip
            model = run.train(out)
            records = evaluate(out / "compare" / run.name, run, f"sb3:{model}", episodes, workers)
            rows.append((n, training_stats(model), records, f"sb3:{model}"))
        sections.append(table_6(variant, steps, rows, episodes))
    return "\n\n".join(sections)


def training_stats(model: Path) -> dict[str, float]:
    """Table 6.1's quantities from progress.csv: last and first iteration's mean return,
    final custody and episode length at the last iteration."""
    with open(model / PROGRESS_FILE, newline="") as handle:
        rows = [r for r in csv.DictReader(handle) if r.get("rollout/ep_rew_mean")]
    first, last = rows[0], rows[-1]
    return {
        "return": float(last["rollout/ep_rew_mean"]),
        "delta": float(last["rollout/ep_rew_mean"]) - float(first["rollout/ep_rew_mean"]),
        "custody": float(last["rollout/ep_final_custody_fraction"]),
        "length": float(last["rollout/ep_len_mean"]),
    }


def t_stat(records: list[dict], key: str) -> str:
    values = np.array([r[key] for r in records if r[key] is not None], dtype=float)
    never = len(records) - values.size
    text = f"{values.mean():.0f} ± {values.std():.0f}" if values.size else "—"
    return text + (f" ({never} never)" if never else "")


def table_6(variant: str, steps: int, rows: list, episodes: int) -> str:
    t66, c5 = TABLES["table_6_6_trained"], TABLES["table_c_5_trained"]
    f65 = TABLES["table_6_5_trained"]
    lines = [
        f"#### Chapter 6, {variant} filter mode: trained {steps} steps "
        f"({steps / 80_000:.0%} of the dissertation's budget), {episodes} validation episodes",
        "",
        "| N | R̄ (last iteration) | ΔR̄ | C̄(T) training | t_0.7 trained | diss. | greedy | "
        "random | t_0.9 trained | diss. | F_fo trained | diss. |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for n, stats, records, spec in rows:
        trained = records[spec]
        d7, d9 = t66.get(n), c5.get(n)
        fo = np.mean([r["failed_observation_fraction"] or 0.0 for r in trained])
        lines.append(
            f"| {n} | {stats['return']:.0f} | {stats['delta']:+.1f} | {stats['custody']:.2f} | "
            f"{t_stat(trained, 't_custody_0_7')} | {f'{d7[0]} ± {d7[1]}' if d7 else '—'} | "
            f"{t_stat(records['greedy'], 't_custody_0_7')} | "
            f"{t_stat(records['random'], 't_custody_0_7')} | {t_stat(trained, 't_custody_0_9')} | "
            f"{f'{d9[0]} ± {d9[1]}' if d9 else '—'} | {fo:.2f} | {f65.get(n, float('nan')):.2f} |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--chapter", choices=["4", "6", "both"], default="both")
    parser.add_argument("--fraction4", type=float, default=0.1, help="of 200 x 4000 steps")
    parser.add_argument("--fraction6", type=float, default=1.0, help="of 20 x 4000 steps")
    parser.add_argument("--sizes", default="2,5,10,20,40", help="Ch. 6 catalogue sizes")
    parser.add_argument("--episodes4", type=int, default=100)
    parser.add_argument("--episodes6", type=int, default=50)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--out", type=Path, default=REPO / "runs" / "dissertation_training")
    args = parser.parse_args()
    parts = []
    if args.chapter in ("4", "both"):
        parts.append(chapter4(args.out, args.fraction4, args.episodes4, args.workers))
    if args.chapter in ("6", "both"):
        sizes = [int(n) for n in args.sizes.split(",")]
        parts.append(chapter6(args.out, args.fraction6, sizes, args.episodes6, args.workers))
    text = "\n\n".join(parts)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / f"tables_ch{args.chapter}.md").write_text(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
