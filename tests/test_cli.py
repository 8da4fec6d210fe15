"""Smoke runs of the command line on tiny budgets, and its error handling."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from ssa_marl.cli import main


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "ssa_marl.cli", *args], capture_output=True, text=True, timeout=120
    )


def test_simulate_prints_progress_and_summary(capsys):
    code = main(
        [
            "simulate",
            "action_masking_study",
            "--seed",
            "1",
            "--set",
            "targets.count=8",
            "--set",
            "horizon_steps=6",
        ]
    )
    out = capsys.readouterr().out
    assert code == 0
    assert out.count("step ") == 6
    for phrase in (
        "mean   tr(P_pos) at T",
        "median tr(P_pos) at T",
        "measurements made",
        "failed observations",
        "square-root fallbacks",
    ):
        assert phrase in out


def test_simulate_is_deterministic(capsys):
    args = [
        "simulate",
        "environment_encoding_study",
        "--seed",
        "4",
        "--every",
        "0",
        "--set",
        "horizon_steps=20",
    ]
    main(args)
    first = capsys.readouterr().out
    main(args)
    assert capsys.readouterr().out == first
    assert "custody fraction at T" in first


@pytest.mark.parametrize(
    ("args", "phrase"),
    [
        (["simulate", "no_such_scenario"], "no_such_scenario"),
        (["simulate", "missing_file.yaml"], "missing_file.yaml"),
        (["simulate", "action_masking_study", "--set", "targets.count=0"], "targets.count"),
        (["simulate", "action_masking_study", "--set", "targets.cont=4"], "targets.cont"),
        (["simulate", "action_masking_study", "--set", "no_equals_sign"], "no_equals_sign"),
        (["simulate", "action_masking_study", "--set", "filter.square_root=chol"], "square_root"),
    ],
)
def test_bad_input_exits_2_with_one_message(args, phrase):
    result = run_cli(*args)
    assert result.returncode == 2
    assert phrase in result.stderr
    assert "Traceback" not in result.stderr
    assert result.stdout == ""


@pytest.mark.parametrize(
    ("args", "kind", "phrase"),
    [
        (["run", "action_masking_study", "--policy", "nosuch"], "PolicyError",
         "unknown policy 'nosuch'"),
        (["run", "action_masking_study", "--policy", "greedy?x=1"], "PolicyError",
         "unknown argument 'x'"),
        (["compare", "action_masking_study", "--policies", "greedy", "--episodes", "1",
          "--address", "auto", "--out", "{tmp}/run"], "BackendError", "--address applies"),
        (["sweep", "nosuch", "--out", "{tmp}/sweep"], "SweepError", "no such file"),
        (["train", "action_masking_study", "--scheme", "both", "--out", "{tmp}/train"],
         "TrainingError", "--scheme must be one of decentralised, centralised"),
    ],
)  # fmt: skip
def test_every_kind_of_bad_input_is_one_line_with_exit_2(args, kind, phrase, tmp_path, capsys):
    """Each kind of :class:`~ssa_marl.errors.SSAMarlError` reaches the user as one line."""
    if args[0] in ("train", "sweep"):
        pytest.importorskip("stable_baselines3")
    import ssa_marl.errors

    assert issubclass(getattr(ssa_marl.errors, kind), ssa_marl.errors.SSAMarlError)
    assert main([a.replace("{tmp}", str(tmp_path)) for a in args]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"ssa-marl {args[0]}: error: ") and phrase in err
    assert "Traceback" not in err


def test_bad_argument_type_is_a_usage_error():
    result = run_cli("simulate", "action_masking_study", "--every", "-1")
    assert result.returncode == 2
    assert "--every" in result.stderr and "Traceback" not in result.stderr


def test_kernel_option_gives_the_numpy_results_and_restores_the_choice(capsys, monkeypatch):
    pytest.importorskip("numba")
    from ssa_marl.physics import kernels

    args = ["simulate", "action_masking_study_corrected", "--seed", "2", "--every", "0",
            "--set", "targets.count=12", "--set", "horizon_steps=30"]  # fmt: skip
    before = kernels.kernel()
    assert main(["--kernel", "numpy", *args]) == 0
    reference = capsys.readouterr().out
    assert main(["--kernel", "numba", *args]) == 0
    assert kernels.kernel() == before  # restored after the command
    compiled = capsys.readouterr().out
    # The same decisions and counts; the printed covariances agree to their 6-7 digits.
    assert compiled == reference
    monkeypatch.setitem(sys.modules, "numba", None)  # as if the fast extra were not installed
    assert main(["--kernel", "numba", *args]) == 2
    assert "the numba kernels need numba: pip install -e '.[fast]'" in capsys.readouterr().err


def test_a_policy_module_of_the_working_directory_loads(tmp_path, monkeypatch, capsys):
    # The console script's sys.path holds its bin folder, not the working directory: a user's
    # `mine.py` beside them must load as `--policy mine:Class` all the same.
    (tmp_path / "ssa_cli_own_policy.py").write_text(
        "from ssa_marl.policies import Policy\n"
        "class LastAllowed(Policy):\n"
        "    def act(self, observation, mask, info):\n"
        "        return int(mask.nonzero()[0][-1])\n"
    )
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "path", [p for p in sys.path if p not in ("", str(tmp_path))])
    monkeypatch.delitem(sys.modules, "ssa_cli_own_policy", raising=False)
    args = ["run", "action_masking_study_corrected", "--set", "targets.count=4",
            "--set", "horizon_steps=3", "--every", "0", "--policy"]  # fmt: skip
    assert main([*args, "ssa_cli_own_policy:LastAllowed"]) == 0
    assert "steps                            3" in capsys.readouterr().out
    assert str(tmp_path) not in sys.path  # restored after the command
    assert main([*args, "no_such_module_here:LastAllowed"]) == 2
    assert "No module named 'no_such_module_here'" in capsys.readouterr().err


def test_an_unknown_kernel_in_the_environment_is_refused():
    result = subprocess.run(
        [sys.executable, "-c", "import ssa_marl"], capture_output=True, text=True, timeout=120,
        env={**os.environ, "SSA_MARL_KERNEL": "fortran"},
    )  # fmt: skip
    assert result.returncode != 0
    assert "SSA_MARL_KERNEL must be one of numpy, numba, got 'fortran'" in result.stderr


def _options(parser):
    """Every (subcommand, option) of the parser."""
    import argparse

    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    for name, command in [("", parser), *sub.choices.items()]:
        for action in command._actions:
            if action.option_strings and action.dest != "help":
                yield name, command, action


def test_help_states_every_default():
    """An option with a default shows it in --help (flags that are off say nothing)."""
    from ssa_marl.cli import build_parser

    missing = []
    for name, command, action in _options(build_parser()):
        flag_off = action.default is False or action.default is None
        lines = command.format_help().splitlines()
        flag = action.option_strings[0]
        first = next(i for i, t in enumerate(lines) if t.lstrip().startswith(flag))
        block = " ".join(lines[first : first + 4])
        if not flag_off and not action.required and "default" not in block:
            missing.append(f"{name} {action.option_strings[0]}")
    assert not missing, missing


@pytest.mark.parametrize(
    ("args", "phrase"),
    [
        (["compare", "action_masking_study", "--episodes", "-5", "--out", "x"],
         "argument --episodes: expected a whole number >= 1, got '-5'"),
        (["compare", "action_masking_study", "--episodes", "0", "--out", "x"],
         "argument --episodes: expected a whole number >= 1, got '0'"),
        (["run", "action_masking_study", "--every", "-1"],
         "argument --every: expected a whole number >= 0, got '-1'"),
        (["compare", "action_masking_study"], "the following arguments are required: --out"),
        (["nosuch"], "invalid choice: 'nosuch'"),
    ],
)  # fmt: skip
def test_an_argument_error_is_one_line_saying_what_is_allowed(args, phrase, capsys):
    """argparse's errors too: one line (no usage block) with the bound the check applies."""
    with pytest.raises(SystemExit) as exit:
        main(args)
    assert exit.value.code == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1 and phrase in err, err
    assert err.rstrip().endswith("--help lists the options)")


def test_help_texts_show_percent_signs_as_written():
    """argparse %-formats help strings, not descriptions: no '%%' reaches a reader."""
    from ssa_marl.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if hasattr(a, "choices") and isinstance(a.choices, dict))
    for name, command in sub.choices.items():
        text = command.format_help()
        assert "%%" not in text, name
    assert "bootstrap 95 % intervals" in " ".join(sub.choices["benchmark"].format_help().split())


@pytest.mark.parametrize(
    ("scenario", "tracked"),
    [("action_masking_study_corrected", False), ("environment_encoding_study_corrected", True)],
)
def test_run_prints_custody_only_where_the_scenario_tracks_it(scenario, tracked, capsys):
    args = ["run", scenario, "--set", "targets.count=4", "--set", "horizon_steps=3"]
    assert main(args) == 0
    out = capsys.readouterr().out
    steps = [line for line in out.splitlines() if line.startswith("step ")]
    assert len(steps) == 3 and all(("custody=" in line) is tracked for line in steps)
    custody = next(line for line in out.splitlines() if "custody_fraction_final" in line)
    assert (custody.split()[-1] != "None") is tracked  # the metrics say the same


@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        (["simulate", "action_masking_study"], {"every": 1}),
        (["compare", "action_masking_study", "--out", "a"],
         {"scheme": "both", "episodes": 100, "workers": 2, "backend": "local", "batch": 1}),
        (["run", "action_masking_study"],
         {"policy": "greedy", "scheme": "decentralised", "every": 1, "render": None}),
        (["calibrate-reward", "action_masking_study"],
         {"policies": "greedy,random", "episodes": 1, "write": None, "force": False}),
        (["train", "action_masking_study", "--out", "run"],
         {"framework": "sb3", "threads": 1, "pretrain_steps": 20000, "resume": False}),
        (["sweep", "tiny", "--out", "sweep"],
         {"sweep": "tiny", "workers": 1, "backend": "local", "no_validation": False}),
        (["benchmark", "--out", "b"], {"tasks": "all", "episodes": 100, "splits": False}),
    ],
)  # fmt: skip
def test_every_command_parses_its_fewest_arguments_with_these_defaults(argv, expected):
    """The defaults a user gets from each command's fewest arguments (the contract of the docs'
    tables; each command's ``add_parser`` wires them)."""
    from ssa_marl.cli import build_parser

    args = vars(build_parser().parse_args(argv))
    assert {key: args[key] for key in expected} == expected
