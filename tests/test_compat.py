"""What was written or imported before 0.5 keeps working: the 0.4 import paths (with a
``DeprecationWarning``, the very same modules), and the run directories and trained models that
ssa_marl 0.4.0 wrote (``tests/data/v0_4``, made by commit b43bd6a: a tiny ``compare`` and a
tiny ``train`` of the encoding study at N = 4)."""

from __future__ import annotations

import importlib
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import pytest
import yaml

from ssa_marl._compat import MOVED, RENAMED, SHADOWED, new_name

V04 = Path(__file__).parent / "data" / "v0_4"
REPO = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("old", sorted(MOVED))
def test_a_0_4_module_path_is_the_module_at_its_new_place(old):
    if old in ("policies.sb3", "ssa_marl.training.policy"):
        pytest.importorskip("stable_baselines3")
    if old == "policies.rllib":
        pytest.importorskip("ray")
    sys.modules.pop(old, None)  # an alias imported by an earlier test warns no more
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        module = importlib.import_module(old)
    messages = [str(w.message) for w in caught if w.category is DeprecationWarning]
    assert f"{old} is deprecated since ssa_marl 0.5 and goes in 0.6: import {MOVED[old]}" in (
        messages
    )
    assert module is importlib.import_module(MOVED[old])
    assert module.__spec__.name == MOVED[old]  # its own spec, not the alias's


def test_a_name_under_a_moved_package_follows_it():
    assert new_name("ssa_marl.report.figures") == "ssa_marl.experiments.report.figures"
    assert new_name("policies.heuristics") == "ssa_marl.policies.heuristics"
    assert new_name("ssa_marl.sim.world") is None
    with pytest.warns(DeprecationWarning):
        from policies.heuristics import GreedyPolicy
    from ssa_marl.policies import GreedyPolicy as Now

    assert GreedyPolicy is Now


def test_the_0_4_policies_package_works_as_a_script_s_first_import(tmp_path):
    """From a checkout (the top-level ``policies`` link) or an install, with a warning."""
    code = (
        "import warnings; warnings.simplefilter('always')\n"
        "from policies import make_policy\n"
        "import sys, ssa_marl.policies\n"
        "print(sys.modules['policies'] is ssa_marl.policies, make_policy('greedy').name)\n"
    )
    for cwd in (REPO, tmp_path):
        out = subprocess.run(
            [sys.executable, "-c", code], cwd=cwd, capture_output=True, text=True, check=True
        )
        assert out.stdout.split() == ["True", "greedy"], (cwd, out.stderr)
        assert "policies is deprecated" in out.stderr


def test_a_0_4_policy_spec_by_module_path_still_resolves():
    from ssa_marl.policies import make_policy

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        policy = make_policy("policies.heuristics:ForecastGreedyPolicy")
    assert policy.name == "forecast_greedy"


def test_a_0_4_compare_run_resumes_and_reports(tmp_path):
    from ssa_marl.experiments import compare
    from ssa_marl.experiments.rundir import finished_episodes
    from ssa_marl.scenario import load_scenario

    out = tmp_path / "run"
    shutil.copytree(V04 / "compare_run", out)
    before = (out / "episodes.jsonl").read_text()
    scenario = load_scenario(
        "environment_encoding_study_corrected", {"targets.count": 4, "horizon_steps": 6}
    )
    result = compare(
        scenario, ["greedy", "random"], ["decentralised", "centralised"], 3, 0, out, progress=False
    )
    assert (result["ran"], result["skipped_finished"]) == (4, 8)  # episode 2 of each group only
    assert (out / "episodes.jsonl").read_text().startswith(before)  # nothing rewritten
    assert len(finished_episodes(out)) == 12
    assert "greedy" in (out / "report.md").read_text()


@pytest.fixture
def v04_model(tmp_path):
    pytest.importorskip("sb3_contrib")
    out = tmp_path / "train_run"
    shutil.copytree(V04 / "train_run", out)
    return out


def test_a_0_4_model_makes_the_decisions_it_made_in_0_4(v04_model):
    from ssa_marl.experiments import run_episode
    from ssa_marl.scenario import load_scenario

    expected = yaml.safe_load((V04 / "expected.yaml").read_text())
    scenario = load_scenario(
        "environment_encoding_study_corrected", {"targets.count": 4, "horizon_steps": 30}
    )
    for scheme, want in expected.items():
        actions: list[int] = []

        def record(env, joint, actions=actions) -> None:
            actions.append(int(joint[0]))

        spec = f"sb3:{v04_model}?trust=true"  # a 0.4 run has only its pickle, model.zip
        metrics, _ = run_episode(scenario, spec, scheme, 5, on_step=record)
        assert actions == want["actions"], scheme
        assert metrics["measurements"] == want["measurements"]


def test_a_0_4_training_run_resumes(v04_model):
    """Its ``train.yaml`` says ``n_envs`` (0.5 says ``num_envs``) and was trained with 0.4's
    default network, the MLP (0.5's default is target scoring: ``net="mlp"`` names it): the same
    run, resumed."""
    from ssa_marl.training.config import TrainConfig
    from ssa_marl.training.train import train

    config = yaml.safe_load((v04_model / "train.yaml").read_text())
    assert config["n_envs"] == 2 and "num_envs" not in config
    resumed = TrainConfig(
        scenario="environment_encoding_study_corrected",
        scheme="decentralised",
        timesteps=96,
        num_envs=2,
        overrides={"targets.count": 4, "horizon_steps": 6},
        hyper={"net_arch": [8], "rollout_steps": 32, "batch_size": 16},
        checkpoint_every=32,
        net="mlp",
    )
    result = train(resumed, v04_model, resume=True, progress=False)
    assert result.resumed_from is not None and result.env_steps == 96


def test_the_0_4_front_door_name_of_the_tasker_factory_warns():
    import ssa_marl
    from ssa_marl.envs import centralised_tasker

    with pytest.warns(DeprecationWarning, match="ssa_marl.envs.centralised_tasker"):
        assert ssa_marl.centralised_tasker is centralised_tasker


def test_keyword_overrides_warn_and_other_keywords_are_refused():
    import gymnasium

    import ssa_marl
    import ssa_marl.envs

    with pytest.warns(DeprecationWarning, match=r"overrides=\{'horizon_steps': 4\}"):
        env = ssa_marl.parallel_env(horizon_steps=4)
    assert env.scenario.horizon_steps == 4
    # Not a scenario key: the TypeError of any unexpected keyword (TorchRL's GymEnv probes
    # gymnasium.make with frameskip= and drops it on exactly this error).
    for make in (ssa_marl.parallel_env, ssa_marl.env, ssa_marl.envs.centralised_tasker):
        with pytest.raises(TypeError, match="unexpected keyword argument 'frameskip'"):
            make(frameskip=1)
    with pytest.raises(TypeError, match="unexpected keyword argument 'frameskip'"):
        gymnasium.make("ssa_marl/CentralisedTasker-v1", frameskip=1)


def test_a_0_4_pickle_runs_only_with_trust_models(v04_model, capsys):
    from ssa_marl.cli import main

    argv = ["run", "environment_encoding_study_corrected", "--set", "targets.count=4",
            "--set", "horizon_steps=5", "--every", "0", "--policy", f"sb3:{v04_model}"]  # fmt: skip
    assert main(argv) == 2
    assert "runs whatever code the file carries" in capsys.readouterr().err
    assert main([*argv, "--trust-models"]) == 0


@pytest.mark.parametrize(
    ("module", "name"), [(m, n) for m, names in sorted(RENAMED.items()) for n in sorted(names)]
)
def test_a_0_5_name_that_moved_still_imports_from_its_old_module_with_a_warning(module, name):
    """One home per name, and the old spelling for one release: ``from OLD import NAME`` is the
    very object at its new home, with a DeprecationWarning naming it."""
    home, _, attr = RENAMED[module][name].partition(":")
    try:
        old = importlib.import_module(module)
    except ImportError as exc:  # a module of an extra that is not installed
        if exc.name is None or exc.name.startswith("ssa_marl"):
            raise
        pytest.skip(f"{module} needs {exc.name} (an extra)")
    with pytest.warns(DeprecationWarning, match=rf"{module}\.{name} is deprecated since "
                      rf"ssa_marl 0\.6 and goes in 0\.7: use {home}\.{attr}"):  # fmt: skip
        value = getattr(old, name)
    assert value is getattr(importlib.import_module(home), attr)
    with pytest.raises(AttributeError, match="has no attribute 'no_such_name'"):
        old.no_such_name  # noqa: B018
    assert name not in vars(old)  # served by the module's __getattr__, not a second binding


@pytest.mark.parametrize("old", sorted(SHADOWED))
def test_a_0_5_module_whose_name_its_package_took_still_imports(old):
    """``from ssa_marl.experiments.compare import plan`` (the module of 0.5, renamed
    ``comparison`` because the package's ``compare`` is the function) works with a warning, and
    leaves the function where it was."""
    package, _, name = old.rpartition(".")
    before = getattr(importlib.import_module(package), name)
    module = importlib.import_module(old)
    with pytest.warns(DeprecationWarning, match=rf"{old} is deprecated since ssa_marl 0\.6"):
        plan = module.plan
    assert plan is importlib.import_module(SHADOWED[old]).plan
    with pytest.warns(DeprecationWarning):  # the import statement itself
        exec(f"from {old} import plan as again", {})
    assert getattr(importlib.import_module(package), name) is before and callable(before)
