# Two entry points (see README): `make demo` runs the main job, `make test` runs the suite.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin

.PHONY: demo test test-fast test-core test-core-quick docs-check check-docs-figures lint format types docs bench reproduce clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --upgrade pip

# BenchMARL needs torchrl < 0.12 (the benchmarl extra); the torchrl extra works with the newest
# too, which goes beside it for tests/torchrl/test_latest.py (first on its path there).
TORCHRL_LATEST := torchrl==0.15.0 tensordict==0.15.7 hoptorch==0.1.4

# torch is installed first and pinned so pip takes the CPU wheel instead of a CUDA build.
$(VENV)/.installed-dev: $(BIN)/python pyproject.toml
	$(BIN)/pip install torch==2.13.0
	$(BIN)/pip install -e '.[train,plot,dev,ray,fast,docs,benchmarl]'
	$(BIN)/pip install --no-deps --target $(VENV)/torchrl-latest $(TORCHRL_LATEST)
	touch $@

$(VENV)/.installed-demo: $(BIN)/python pyproject.toml
	$(BIN)/pip install torch==2.13.0
	$(BIN)/pip install -e '.[train,plot]'
	touch $@

# The main job: every benchmark policy and a trained zoo policy in both schemes on the corrected
# action masking study (a consistent filter; the dissertation's own parameters: `make
# reproduce`), paired Monte Carlo (10 episodes each), ending with the path of the report. The
# zoo model observes two forecast features besides the study's, with its own observation
# settings (docs/learning.md).
DEMO_POLICIES := random,greedy,coordinated_greedy,forecast_greedy,null,sb3:zoo/masking100_bc
demo: $(VENV)/.installed-demo
	$(BIN)/ssa-marl compare action_masking_study_corrected --policies $(DEMO_POLICIES) \
		--scheme both --episodes 10 --seed 0 --workers 2 --out runs/demo

# The suite: lint, types, the documentation's strict build (any warning fails), then the tests
# (with the README's and the docs' code blocks, and the wheel installed outside the checkout:
# tests/test_docs.py, tests/test_release.py), ending with the 15 slowest.
test: $(VENV)/.installed-dev
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/codespell
	$(BIN)/mypy
	$(MAKE) --no-print-directory docs-check
	$(BIN)/python -m pytest -n 2 -q --durations=15

# The documentation's strict build, as make test runs it: any warning (a broken link or
# reference, a docstring naming a parameter its signature lacks) fails it. Never --quiet: it
# raises the log level above WARNING, so --strict counts no warnings at all (the check passed
# for a release while `make docs` failed). tests/test_docs.py plants a warning in a small site
# (DOCS_CONFIG) and watches this target fail.
DOCS_CONFIG ?= mkdocs.yml
DOCS_SITE ?= $(VENV)/site-check
docs-check:
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict --config-file $(DOCS_CONFIG) \
		--site-dir $(DOCS_SITE)

# Every figure of the docs that a script computes, re-run in full and held to the docs
# (tests/test_docs_figures.py; make test re-runs a few rows of each).
check-docs-figures: $(VENV)/.installed-dev
	SSA_MARL_DOCS_FIGURES=all $(BIN)/python -m pytest -n 2 -q tests/test_docs_figures.py

types: $(VENV)/.installed-dev
	$(BIN)/mypy

docs: $(VENV)/.installed-dev
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict --site-dir site

# The style checks need ruff and codespell only, in a venv of their own (seconds, not the
# minutes of torch and Ray): the versions of the dev extra.
LINT := .venv-lint
LINT_TOOLS := ruff==0.17.8 codespell==2.4.3
$(LINT)/.installed:
	$(PYTHON) -m venv $(LINT)
	$(LINT)/bin/pip install --quiet $(LINT_TOOLS)
	touch $@

lint: $(LINT)/.installed
	$(LINT)/bin/ruff check . && $(LINT)/bin/ruff format --check . && $(LINT)/bin/codespell

format: $(LINT)/.installed
	$(LINT)/bin/ruff check --fix . && $(LINT)/bin/ruff format .

# The core install: the package with the test tools only (the dev extra), none of the optional
# extras (no torch, Stable-Baselines3, Ray, torchrl, BenchMARL, numba): what `pip install
# ssa_marl` gives a user. test-core runs the whole suite there (the extras' tests skip as one,
# a docs block or docstring example that needs an extra skips saying which; about 5 minutes);
# test-core-quick, which CI runs beside make test, collects everything and runs the tests of
# what the extras change (the extras' folders, the front door, the docstrings, the old paths,
# the command line).
CORE := .venv-core
$(CORE)/.installed: pyproject.toml
	$(PYTHON) -m venv $(CORE)
	$(CORE)/bin/pip install --quiet --upgrade pip
	$(CORE)/bin/pip install --quiet -e '.[dev]'
	touch $@

CORE_QUICK := tests --ignore=tests/physics --ignore=tests/estimation --ignore=tests/sim \
	--ignore=tests/scenario --ignore=tests/envs --ignore=tests/policies \
	--ignore=tests/experiments --ignore=tests/test_docs.py --ignore=tests/test_docs_figures.py \
	--ignore=tests/test_release.py --ignore=tests/test_examples.py --ignore=tests/test_front_door.py

test-core: $(CORE)/.installed
	$(CORE)/bin/python -m pytest -n 2 -q --durations=15 tests ssa_marl

test-core-quick: $(CORE)/.installed
	$(CORE)/bin/python -m pytest -q --collect-only tests ssa_marl > /dev/null
	$(CORE)/bin/python -m pytest -n 2 -q $(CORE_QUICK)

# The suite without the slow tests (training, Ray, the installed wheel): the quick loop while
# working; make test runs everything.
test-fast: $(VENV)/.installed-dev
	$(BIN)/python -m pytest -n 2 -q -m "not slow" --durations=15

bench: $(VENV)/.installed-dev
	$(BIN)/python benchmarks/step_cost.py
	$(BIN)/python benchmarks/env_steps.py
	$(BIN)/python benchmarks/torchrl_env.py

reproduce: $(VENV)/.installed-dev
	$(BIN)/python scripts/reproduce.py

clean:
	rm -rf $(VENV) $(LINT) $(CORE) build site *.egg-info
