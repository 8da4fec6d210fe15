"""Reproduce the dissertation's benchmark-policy tables with ``ssa_marl``.

Runs the greedy and random benchmark policies (decentralised scheme; for these per-sensor
policies the scheme only changes which random stream breaks ties) on

1. the action masking study (Ch. 3-4; 100 episodes), in four variants, beside Tables 4.1 and 4.2
   and beside an orientation run of the dissertation's own code;
2. the environment encoding study (Ch. 5-6; T = 200, 50 episodes per catalogue size N), in three
   variants, beside Tables 6.5, 6.6, C.4 and C.5;

then prints Markdown tables (also written to ``OUT/tables.md``) and draws
``docs/figures/divergence.png``. Episode ``k`` uses the environment seed ``seed + k`` for every
policy (paired). Runs go through :func:`ssa_marl.experiments.compare` into sub-directories of
``--out`` and resume, so re-running is cheap. See ``docs/reproduction.md``.

    .venv/bin/python scripts/reproduce.py              # full run (~20 min on 2 cores)
    .venv/bin/python scripts/reproduce.py --quick      # smoke run: few episodes, N in {2, 10, 40}
"""

from __future__ import annotations

import argparse
import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import yaml
from scipy.stats import wilcoxon

from ssa_marl.experiments import compare
from ssa_marl.experiments.rundir import load_timeseries, read_episodes
from ssa_marl.physics.frames import ecef_to_eci
from ssa_marl.physics.visibility import visibility_map
from ssa_marl.scenario import load_scenario
from ssa_marl.sim.world import initial_world, transition

REPO = Path(__file__).resolve().parents[1]
POLICIES = ("greedy", "random")
SCHEME = "decentralised"

# -- the dissertation's numbers (scripts/data/dissertation_tables.yaml) ------------------------

DISSERTATION = yaml.safe_load((REPO / "scripts" / "data" / "dissertation_tables.yaml").read_text())
TABLE_4_1, TABLE_4_2 = DISSERTATION["table_4_1"], DISSERTATION["table_4_2"]
ORIENTATION, ORIENTATION_CHOLESKY = (
    DISSERTATION["orientation"],
    DISSERTATION["orientation_cholesky"],
)
CATALOGUE_SIZES = tuple(DISSERTATION["catalogue_sizes"])
TABLE_C_4, TABLE_6_5 = DISSERTATION["table_c_4"], DISSERTATION["table_6_5"]
TABLE_C_5, TABLE_6_6 = DISSERTATION["table_c_5"], DISSERTATION["table_6_6"]

# -- the variants -----------------------------------------------------------------------------

MASKING_VARIANTS = {  # key: (description, scenario, overrides)
    "a": (
        "dissertation filter + measure non-visible targets (their Ch. 3 code)",
        "action_masking_study",
        {"filter.square_root": "dissertation", "sensors.measurement_requires_visibility": False},
    ),
    "b": ("dissertation filter", "action_masking_study", {"filter.square_root": "dissertation"}),
    "c": ("correct filter (cholesky), as bundled", "action_masking_study", {}),
    "d": ("action_masking_study_corrected", "action_masking_study_corrected", {}),
}
ENCODING_VARIANTS = {
    "a": (
        "dissertation filter",
        "environment_encoding_study",
        {"filter.square_root": "dissertation"},
    ),
    "b": ("correct filter (cholesky), as bundled", "environment_encoding_study", {}),
    "c": ("environment_encoding_study_corrected", "environment_encoding_study_corrected", {}),
}
MASKING_DIRS = {
    "a": "a_dissertation_code",
    "b": "b_dissertation_filter",
    "c": "c_correct_filter",
    "d": "d_corrected",
}
ENCODING_DIRS = {"a": "a_dissertation_filter", "b": "b_correct_filter", "c": "c_corrected"}
FIGURE_STEPS = (0, 1, 2, 5, 10, 25, 30, 35, 40, 50, 100, 150, 200, 250, 288)


# -- running ------------------------------------------------------------------------------------


def run_job(
    label: str,
    scenario_name: str,
    overrides: dict,
    episodes: int,
    seed: int,
    out_dir: Path,
    workers: int,
) -> float:
    """One ``compare`` run (resumes); returns its wall time in seconds."""
    t0 = time.perf_counter()
    scenario = load_scenario(scenario_name, overrides)
    result = compare(
        scenario,
        POLICIES,
        [SCHEME],
        episodes,
        seed,
        out_dir,
        workers=workers,
        command=sys.argv,
        progress=False,
    )
    wall = time.perf_counter() - t0
    print(
        f"  {label:<44} ran {result['ran']:>4}, resumed {result['skipped_finished']:>4}, "
        f"{wall:6.1f} s",
        file=sys.stderr,
        flush=True,
    )
    return wall


def load_episodes(out_dir: Path, episodes: int) -> dict[str, list[dict]]:
    """Episodes ``0 .. episodes-1`` of each policy, in episode order."""
    by_policy: dict[str, dict[int, dict]] = {p: {} for p in POLICIES}
    for r in read_episodes(out_dir)[0]:
        if r["scheme"] == SCHEME and r["policy"] in by_policy and r["episode"] < episodes:
            by_policy[r["policy"]][r["episode"]] = r
    for p, recs in by_policy.items():
        if len(recs) != episodes:
            raise RuntimeError(f"{out_dir}: {p} has {len(recs)} of {episodes} episodes")
    return {p: [recs[k] for k in range(episodes)] for p, recs in by_policy.items()}


def values(records: list[dict], key: str) -> np.ndarray:
    """Finite, non-null values of a metric."""
    v = np.array([r[key] for r in records if r[key] is not None], dtype=float)
    return v[np.isfinite(v)]


# -- formatting ---------------------------------------------------------------------------------


def sci(x: float | None) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "–"
    if x == 0:
        return "0"
    if not math.isfinite(x):
        return str(x)
    mantissa, exponent = f"{x:.2e}".split("e")
    return f"{mantissa}e{int(exponent)}"


def pct(x: float | None) -> str:
    return "–" if x is None or math.isnan(x) else f"{100 * x:.1f}"


def num(x: float | None, digits: int = 1) -> str:
    return "–" if x is None or math.isnan(x) else f"{x:.{digits}f}"


def table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join(" --- " for _ in header) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def median(records: list[dict], key: str) -> float:
    v = values(records, key)
    return float(np.median(v)) if v.size else float("nan")


# -- action masking study -----------------------------------------------------------------------


def masking_row(label: str, records: list[dict]) -> list[str]:
    return [
        label,
        sci(median(records, "mean_trace_pos_final_km2")),
        pct(median(records, "null_action_fraction")),
        pct(median(records, "invalid_action_fraction")),
        pct(median(records, "wasted_opportunity_fraction")),
        pct(median(records, "failed_observation_fraction")),
        num(median(records, "sqrt_fallbacks"), 0),
        num(median(records, "psd_repairs"), 0),
    ]


def dissertation_row(label: str, data: list) -> list[str]:
    p, na, ia, wo = data
    return [label, sci(p), num(na), num(ia), num(wo), "–", "–", "–"]


MASKING_HEADER = [
    "",
    "P̄(T) km²",
    "F_na %",
    "F_ia %",
    "F_wo %",
    "F_fo %",
    "sqrt fallbacks",
    "PSD repairs",
]


def masking_tables(runs: dict[str, dict[str, list[dict]]], episodes: int) -> str:
    out = []
    rows = []
    for p in POLICIES:
        rows.append(dissertation_row(f"**{p}** Table 4.2", TABLE_4_2[p]))
        for key, recs in runs.items():
            rows.append(masking_row(f"{p} ({key}) {MASKING_VARIANTS[key][0]}", recs[p]))
    out.append(
        f"#### Action masking study: medians over {episodes} episodes (Table 4.2)\n\n"
        + table(MASKING_HEADER, rows)
    )
    rows = []
    for p in POLICIES:
        rows.append(dissertation_row(f"**{p}** Table 4.1", TABLE_4_1[p]))
        rows.append(dissertation_row(f"{p} their code, seed 1000", ORIENTATION[p]))
        for key, recs in runs.items():
            rows.append(masking_row(f"{p} ({key}) episode 0", recs[p][:1]))
    out.append(
        "#### Action masking study: single episode (episode 0, seed 0; Table 4.1)\n\n"
        + table(MASKING_HEADER, rows)
        + f"\n\nTheir code with a correct lower Cholesky square root: "
        f"{ORIENTATION_CHOLESKY}."
    )
    rows = []
    for key, recs in runs.items():
        g = values(recs["greedy"], "mean_trace_pos_final_km2")
        r = values(recs["random"], "mean_trace_pos_final_km2")
        pairs = [
            (a["mean_trace_pos_final_km2"], b["mean_trace_pos_final_km2"])
            for a, b in zip(recs["greedy"], recs["random"], strict=True)
        ]
        wins = sum(1 for a, b in pairs if a is not None and b is not None and a < b)
        rows.append(
            [
                f"({key}) {MASKING_VARIANTS[key][0]}",
                f"{sci(np.percentile(g, 25))} – {sci(np.percentile(g, 75))}",
                f"{sci(np.percentile(r, 25))} – {sci(np.percentile(r, 75))}",
                f"{wins} / {len(pairs)}",
                num(median(recs["greedy"], "measurements"), 0),
                num(median(recs["random"], "measurements"), 0),
            ]
        )
    out.append(
        "#### Action masking study: spread and paired comparison\n\n"
        + table(
            [
                "variant",
                "greedy P̄(T) IQR km²",
                "random P̄(T) IQR km²",
                "episodes greedy P̄(T) < random",
                "greedy measurements (median)",
                "random measurements (median)",
            ],
            rows,
        )
    )
    return "\n\n".join(out)


def trace_series(out_dir: Path, policy: str, episodes: int) -> np.ndarray:
    """``[episodes, T+1]`` mean trace of positional covariance per step."""
    return load_timeseries(out_dir, policy, SCHEME, range(episodes))["mean_trace_pos_km2"]


def divergence_figure(dirs: dict[str, Path], episodes: int, path: Path) -> str:
    """The greedy mean-trace curves of variants (b) and (c); returns a table of the values."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    series = {k: trace_series(dirs[k], "greedy", episodes) for k in ("b", "c")}
    fig, ax = plt.subplots(figsize=(7.5, 4.5), dpi=120)
    colours = {"b": "tab:blue", "c": "tab:red"}
    labels = {"b": "filter.square_root: dissertation", "c": "correct filter (cholesky)"}
    for k, s in series.items():
        steps = np.arange(s.shape[1])
        ax.fill_between(
            steps,
            np.percentile(s, 25, axis=0),
            np.percentile(s, 75, axis=0),
            color=colours[k],
            alpha=0.15,
            linewidth=0,
        )
        ax.plot(steps, s.mean(axis=0), color=colours[k], label=f"{labels[k]}: mean")
        ax.plot(
            steps,
            np.median(s, axis=0),
            color=colours[k],
            linestyle="--",
            label=f"{labels[k]}: median",
        )
    ax.set_yscale("log")
    ax.set_xlabel("step (100 s)")
    ax.set_ylabel("mean trace of positional covariance P̄ (km²)")
    ax.set_title(
        f"Action masking study, greedy, {episodes} episodes "
        "(lines: mean / median over episodes; band: IQR)",
        fontsize=9,
    )
    ax.grid(True, which="major", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    rows = []
    for step in FIGURE_STEPS:
        if step >= series["b"].shape[1]:
            continue
        row = [str(step)]
        for k in ("b", "c"):
            row += [sci(series[k][:, step].mean()), sci(np.median(series[k][:, step]))]
        rows.append(row)
    return (
        f"#### Divergence: greedy P̄ per step, mean / median over {episodes} episodes "
        f"(`{path.name}`)\n\n"
        + table(
            ["step", "(b) dissertation: mean", "(b) median", "(c) correct: mean", "(c) median"],
            rows,
        )
    )


def velocity_collapse(seed: int) -> str:
    """Three null steps of the action masking study with each square root: mean over targets
    of the velocity variance (mean of diag P[3:6]) and of tr(P_1:3)."""
    rows = []
    for mode in ("dissertation", "cholesky"):
        scenario = load_scenario("action_masking_study", {"filter.square_root": mode})
        rng = np.random.default_rng(seed)
        state = initial_world(scenario, rng)
        null = np.zeros(len(scenario.sensors.sites), dtype=int)
        for step in range(4):
            P = state.bank.P
            vel = np.diagonal(P, axis1=1, axis2=2)[:, 3:].mean(axis=1)
            rows.append(
                [mode, str(step), sci(float(vel.mean())), sci(float(state.trace_pos_km2.mean()))]
            )
            state, _ = transition(state, null, rng)
    return (
        "#### Filter check: action masking study, all sensors null, seed "
        f"{seed} (mean over the 100 targets)\n\n"
        + table(["square root", "step", "velocity variance km²/s²", "tr(P_1:3) km²"], rows)
    )


def ranges(steps: np.ndarray) -> str:
    """``[0, 1, 2, 7, 8]`` -> ``"0-2, 7-8"``."""
    if not steps.size:
        return "none"
    breaks = np.flatnonzero(np.diff(steps) > 1)
    starts = np.concatenate([[steps[0]], steps[breaks + 1]])
    ends = np.concatenate([steps[breaks], [steps[-1]]])
    return ", ".join(f"{a}–{b}" if b > a else f"{a}" for a, b in zip(starts, ends, strict=True))


def rotation_check(seed: int) -> str:
    """True visibility at the decision steps 0 .. T-1 with the sites turning eastward (ours) and
    westward (the dissertation's code, ``rot3(-w t)``), same truth (seed ``seed``)."""
    rows = []
    for sense, label in ((1, "eastward (ours)"), (-1, "westward (their code)")):
        row = [label]
        for name in ("environment_encoding_study", "action_masking_study"):
            state = initial_world(load_scenario(name), np.random.default_rng(seed))
            cfg, truth = state.config, state.truth
            visible = []
            for k in range(cfg.horizon_steps):
                sites = ecef_to_eci(cfg.site_ecef_km, sense * k * cfg.dt_s, cfg.greenwich_angle_rad)
                visible.append(visibility_map(truth[:, :3], sites, cfg.min_elevation_rad) > 0)
                truth, _ = cfg.truth_propagator(truth, cfg.dt_s)
            v = np.array(visible)  # [T, N, M]
            if name == "environment_encoding_study":
                row.append(ranges(np.flatnonzero(v[:, 0, 0])))
            else:
                row += [f"{v.sum(axis=1).mean():.2f}", pct(float((v.sum(axis=1) == 0).mean()))]
        rows.append(row)
    return f"#### Earth rotation sense: true visibility, seed {seed}\n\n" + table(
        [
            "site rotation",
            "encoding study: steps the targets are visible",
            "masking study: mean targets visible per sensor-step",
            "masking study: sensor-steps with none visible %",
        ],
        rows,
    )


# -- environment encoding study -----------------------------------------------------------------


def mean_std(v: np.ndarray, scale: float = 1.0, digits: int = 2) -> str:
    if not v.size:
        return "–"
    return f"{scale * v.mean():.{digits}f} ± {scale * v.std():.{digits}f}"


def t_cell(records: list[dict], key: str) -> str:
    v = values(records, key)
    never = len(records) - v.size
    cell = f"{v.mean():.0f} ± {v.std():.0f}" if v.size else "–"
    return f"{cell} ({never})"


def censored(records: list[dict], key: str, horizon: int) -> np.ndarray:
    """t_x with never-reached counted as T + 1 (for the paired test only)."""
    return np.array([horizon + 1 if r[key] is None else r[key] for r in records], dtype=float)


def paired_p(a: np.ndarray, b: np.ndarray) -> float:
    """Two-sided Wilcoxon signed-rank p-value of ``a - b`` (1 when all differences are 0)."""
    d = a - b
    if not np.any(d != 0):
        return 1.0
    return float(wilcoxon(d).pvalue)


def encoding_tables(key: str, runs: dict[int, dict[str, list[dict]]], horizon: int) -> str:
    desc = ENCODING_VARIANTS[key][0]
    sizes = sorted(runs)
    n_ep = len(runs[sizes[0]]["greedy"])
    out = []
    rows = []
    for n in sizes:
        g, r = runs[n]["greedy"], runs[n]["random"]
        rows.append(
            [
                str(n),
                "{:.2f} ± {:.2f}".format(*TABLE_C_4["random"][n]),
                mean_std(values(r, "nontrivial_opportunity_fraction"), 100),
                "{:.2f} ± {:.2f}".format(*TABLE_C_4["greedy"][n]),
                mean_std(values(g, "nontrivial_opportunity_fraction"), 100),
                f"{TABLE_6_5['random'][n]:.2f}",
                num(
                    float(values(r, "failed_observation_fraction").mean())
                    if values(r, "failed_observation_fraction").size
                    else None,
                    2,
                ),
                f"{TABLE_6_5['greedy'][n]:.2f}",
                num(
                    float(values(g, "failed_observation_fraction").mean())
                    if values(g, "failed_observation_fraction").size
                    else None,
                    2,
                ),
            ]
        )
    out.append(
        f"#### Encoding study ({key}) {desc}: 100 F_nt (mean ± std, Table C.4) and mean "
        f"F_fo (Table 6.5), {n_ep} episodes\n\n"
        + table(
            [
                "N",
                "diss. random F_nt",
                "ours random",
                "diss. greedy F_nt",
                "ours greedy",
                "diss. random F_fo",
                "ours",
                "diss. greedy F_fo",
                "ours",
            ],
            rows,
        )
    )
    for metric, diss, name in (
        ("t_custody_0_9", TABLE_C_5, "t_0.9 (Table C.5)"),
        ("t_custody_0_7", TABLE_6_6, "t_0.7 (Table 6.6)"),
    ):
        rows = []
        for n in sizes:
            g, r = runs[n]["greedy"], runs[n]["random"]
            rows.append(
                [
                    str(n),
                    "{} ± {}".format(*diss["random"][n]),
                    t_cell(r, metric),
                    "{} ± {}".format(*diss["greedy"][n]),
                    t_cell(g, metric),
                ]
            )
        out.append(
            f"#### Encoding study ({key}) {desc}: {name}, steps; mean ± std over the "
            f"episodes that reached it (episodes that never did, of {n_ep})\n\n"
            + table(["N", "diss. random", "ours random", "diss. greedy", "ours greedy"], rows)
        )
    rows = []
    first: dict[str, int | None] = {"t_custody_0_9": None, "t_custody_0_7": None}
    for n in sizes:
        g, r = runs[n]["greedy"], runs[n]["random"]
        row = [str(n)]
        for metric in ("t_custody_0_9", "t_custody_0_7"):
            cg, cr = censored(g, metric, horizon), censored(r, metric, horizon)
            p = paired_p(cg, cr)
            if p < 0.01 and cg.mean() > cr.mean() and first[metric] is None:
                first[metric] = n
            row += [f"{cg.mean() - cr.mean():+.1f}", f"{p:.1e}"]
        fg = values(g, "nontrivial_opportunity_fraction")
        fr = values(r, "nontrivial_opportunity_fraction")
        row += [
            f"{100 * (fg.mean() - fr.mean()):+.2f}",
            f"{values(g, 'custody_fraction_final').mean():.2f}",
            f"{values(r, 'custody_fraction_final').mean():.2f}",
            sci(float(np.median(values(g, "mean_trace_pos_final_km2")))),
            sci(float(np.median(values(r, "mean_trace_pos_final_km2")))),
        ]
        rows.append(row)
    out.append(
        f"#### Encoding study ({key}) {desc}: greedy − random, paired by seed\n\n"
        "t_x never reached counted as T + 1 = "
        f"{horizon + 1}; p: two-sided Wilcoxon signed-rank on the paired differences. "
        "First N with greedy later and p < 0.01: "
        f"t_0.9 {first['t_custody_0_9']}, t_0.7 {first['t_custody_0_7']}.\n\n"
        + table(
            [
                "N",
                "Δ t_0.9",
                "p",
                "Δ t_0.7",
                "p",
                "Δ 100 F_nt",
                "C(T) greedy",
                "C(T) random",
                "P̄(T) greedy (median)",
                "P̄(T) random (median)",
            ],
            rows,
        )
    )
    return "\n\n".join(out)


# -- main -------------------------------------------------------------------------------------


def git_state() -> str:
    try:
        head = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"],
            cwd=REPO,
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain"], cwd=REPO, capture_output=True, text=True, check=True
        ).stdout.splitlines()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return f"{head}" + (f" + {len(dirty)} uncommitted path(s)" if dirty else "")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--out",
        type=Path,
        default=Path("runs/reproduction"),
        help="run directory (default runs/reproduction)",
    )
    parser.add_argument(
        "--quick", action="store_true", help="smoke run: 4/3 episodes, N in {2, 10, 40}"
    )
    parser.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")
    parser.add_argument("--seed", type=int, default=0, help="base seed (episode k: seed + k)")
    parser.add_argument(
        "--figure",
        type=Path,
        default=None,
        help="divergence figure (default docs/figures/divergence.png; "
        "OUT/divergence_quick.png with --quick)",
    )
    args = parser.parse_args(argv)

    masking_episodes, encoding_episodes = (4, 3) if args.quick else (100, 50)
    sizes = (2, 10, 40) if args.quick else CATALOGUE_SIZES
    figure = args.figure or (
        args.out / "divergence_quick.png"
        if args.quick
        else REPO / "docs" / "figures" / "divergence.png"
    )
    t_start = time.perf_counter()
    walls: dict[str, float] = {}

    print(f"Action masking study, {masking_episodes} episodes:", file=sys.stderr)
    masking_dirs = {k: args.out / "action_masking" / MASKING_DIRS[k] for k in MASKING_VARIANTS}
    for key, (desc, name, overrides) in MASKING_VARIANTS.items():
        walls[f"masking {key}"] = run_job(
            f"({key}) {desc}",
            name,
            overrides,
            masking_episodes,
            args.seed,
            masking_dirs[key],
            args.workers,
        )
    print(f"Environment encoding study, {encoding_episodes} episodes per N:", file=sys.stderr)
    encoding_dirs: dict[str, dict[int, Path]] = {}
    for key, (desc, name, overrides) in ENCODING_VARIANTS.items():
        t0 = time.perf_counter()
        encoding_dirs[key] = {
            n: args.out / "encoding" / ENCODING_DIRS[key] / f"N{n:02d}" for n in sizes
        }
        for n in sizes:
            run_job(
                f"({key}) {desc}, N = {n}",
                name,
                {**overrides, "targets.count": n},
                encoding_episodes,
                args.seed,
                encoding_dirs[key][n],
                args.workers,
            )
        walls[f"encoding {key}"] = time.perf_counter() - t0
    run_wall = time.perf_counter() - t_start

    sections = [
        f"Generated by `scripts/reproduce.py{' --quick' if args.quick else ''}` "
        f"(out `{args.out}`, seed {args.seed}, workers {args.workers}, code {git_state()}). "
        f"Policies greedy and random, scheme {SCHEME}; episode k uses seed {args.seed} + k.",
    ]
    masking_runs = {k: load_episodes(d, masking_episodes) for k, d in masking_dirs.items()}
    sections.append(masking_tables(masking_runs, masking_episodes))
    sections.append(divergence_figure(masking_dirs, masking_episodes, figure))
    sections.append(velocity_collapse(args.seed))
    sections.append(rotation_check(args.seed))
    horizon = load_scenario("environment_encoding_study").horizon_steps
    for key, dirs in encoding_dirs.items():
        runs = {n: load_episodes(d, encoding_episodes) for n, d in dirs.items()}
        sections.append(encoding_tables(key, runs, horizon))
    parts = [("action masking", list(masking_dirs.values()), masking_episodes)]
    parts += [
        (f"encoding ({k})", list(d.values()), encoding_episodes) for k, d in encoding_dirs.items()
    ]
    episode_wall = {
        label: sum(
            r["wall_time_s"]
            for d in dirs
            for recs in load_episodes(d, count).values()
            for r in recs
        )
        for label, dirs, count in parts
    }
    sections.append(
        "#### Wall time\n\n"
        + table(
            ["part", "this invocation (s)", "sum of episode times (s, single core)"],
            [[k, f"{v:.0f}", ""] for k, v in walls.items()]
            + [[k, "", f"{v:.0f}"] for k, v in episode_wall.items()]
            + [
                [
                    "total",
                    f"{time.perf_counter() - t_start:.0f} (runs {run_wall:.0f})",
                    f"{sum(episode_wall.values()):.0f}",
                ]
            ],
        )
    )
    text = "\n\n".join(sections) + "\n"
    print(text)
    (args.out / "tables.md").write_text(text)
    print(f"wrote {args.out / 'tables.md'} and {figure}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
