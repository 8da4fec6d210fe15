"""Put a trained model into the zoo: ``zoo/NAME/{policy.safetensors, train.yaml,
learning_curve.png, README.md, SHA256SUMS}``, the README holding the training command and the
measured comparison. The zoo ships weights only (safetensors: nothing to unpickle), with the
``train.yaml`` that rebuilds the network.

    .venv/bin/python scripts/zoo.py NAME --run runs/recipes/x/model --compare runs/recipes/x/compare

``--compare`` is a ``ssa-marl compare`` directory holding ``sb3:RUN`` (or ``sb3:CHECKPOINT``
with ``--model CHECKPOINT``, whose ``.safetensors`` is then kept as the zoo's weights) among its
policies;
its paired results against every other policy go into the README. Use the model afterwards as
``--policies sb3:zoo/NAME``.
"""

from __future__ import annotations

import argparse
import json
import shlex
import shutil
from pathlib import Path

import numpy as np
import yaml

from ssa_marl.experiments.rundir import read_episodes, read_run_config
from ssa_marl.experiments.training_runs import record_files
from ssa_marl.training.config import upgrade_keys

REPO = Path(__file__).resolve().parents[1]
FILES = ("policy.safetensors", "train.yaml", "learning_curve.png")


def paired_table(compare_dir: Path, model: Path, metric: str, lower_is_better: bool) -> str:
    rows, _ = read_episodes(compare_dir)
    by: dict[str, dict[tuple[str, int], float]] = {}
    for r in rows:
        if r[metric] is not None:
            by.setdefault(r["policy"], {})[(r["scheme"], r["episode"])] = r[metric]
    ours = next(  # the model's deterministic spec
        p for p in by if p.startswith("sb3:") and "?" not in p and Path(p[4:]).resolve() == model
    )
    lines = [f"| policy | median {metric} | paired episodes where the model is better |",
             "|---|---:|---:|"]  # fmt: skip
    for policy, values in by.items():
        common = sorted(set(values) & set(by[ours]))
        sign = -1 if lower_is_better else 1
        wins = sum(sign * (by[ours][k] - values[k]) > 0 for k in common)
        cell = "—" if policy == ours else f"{wins} of {len(common)}"
        mine = policy == ours or policy.startswith(ours + "?")  # the model, or it sampling
        label = policy.replace(ours, "this model") if mine else policy
        lines.append(f"| {label} | {np.median(list(values.values())):.4g} | {cell} |")
    return "\n".join(lines)


def train_command(record: dict) -> str:
    """The recorded command, or one rebuilt from ``train.yaml`` (every resolved setting)."""
    if record.get("command"):
        return shlex.join(record["command"])
    words = ["ssa-marl", "train", record["scenario_source"], "--scheme", record["scheme"],
             "--algo", record["algo"], "--net", record["net"], "--critic", record["critic"],
             "--timesteps", str(record["timesteps"]), "--seed", str(record["seed"]),
             "--num-envs", str(upgrade_keys(record)["num_envs"])]  # fmt: skip
    for key, value in record["overrides"].items():
        words += ["--set", f"{key}={json.dumps(value).replace(' ', '')}"]
    for key, value in record["hyper"].items():
        words += ["--hyper", f"{key}={json.dumps(value).replace(' ', '')}"]
    if record.get("agent_id"):
        words.append("--agent-id")
    return shlex.join(words)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("name")
    parser.add_argument("--run", type=Path, required=True, help="an ssa-marl train directory")
    parser.add_argument("--compare", type=Path, required=True, help="a compare directory")
    parser.add_argument("--metric", default="mean_trace_pos_final_km2")
    parser.add_argument("--higher-is-better", action="store_true")
    parser.add_argument("--note", default="", help="a sentence for the README")
    parser.add_argument(
        "--model", type=Path, help="a checkpoint of the run to keep instead of its final weights"
    )
    args = parser.parse_args()
    target = REPO / "zoo" / args.name
    target.mkdir(parents=True, exist_ok=True)
    for name in FILES:
        if (args.run / name).exists():
            shutil.copy(args.run / name, target / name)
    model = args.run if args.model is None else args.model
    if args.model is not None:
        shutil.copy(args.model.with_suffix(".safetensors"), target / "policy.safetensors")
    record = yaml.safe_load((args.run / "train.yaml").read_text())
    config = read_run_config(args.compare)
    table = paired_table(args.compare, model.resolve(), args.metric, not args.higher_is_better)
    command = train_command(record)
    readme = f"""# {args.name}

{args.note}

* Scenario: `{record["scenario"]["name"]}` with {record["overrides"] or "no overrides"};
  scheme `{record["scheme"]}`, algorithm `{record["algo"]}`, network `{record["net"]}`,
  {record["env_steps"]} environment steps, seed {record["seed"]}.
* Use: `--policies sb3:zoo/{args.name}` (deterministic; `?deterministic=false` samples).

Trained with

```bash
{command}
```

Measured with `ssa-marl compare` on `{config["scenario"]["name"]}` ({config["episodes"]} paired
episodes from seed {config["seed"]}, which training never used; schemes {config["schemes"]}):

{table}
"""
    (target / "README.md").write_text(readme)
    record_files(target)  # SHA256SUMS: sb3:zoo/NAME checks the files it reads
    size = sum(f.stat().st_size for f in target.iterdir())
    print(f"zoo/{args.name}: {size / 1e6:.2f} MB")


if __name__ == "__main__":
    main()
