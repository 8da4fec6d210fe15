# pre-commit install  (then every commit runs these on its staged files; make lint runs the same
# tools on the whole tree). Local hooks with pinned versions: pre-commit installs them from PyPI,
# the versions of the dev extra and of make lint (tests/test_style.py keeps the three equal).
repos:
  - repo: local
    hooks:
      - id: ruff
        name: ruff check
        entry: ruff check --fix --force-exclude
        language: python
        additional_dependencies: ["ruff==0.17.8"]
        types_or: [python, pyi]
      - id: ruff-format
        name: ruff format
        entry: ruff format --force-exclude
        language: python
        additional_dependencies: ["ruff==0.17.8"]
        types_or: [python, pyi]
      - id: codespell
        name: codespell
        entry: codespell
        language: python
        additional_dependencies: ["codespell==2.4.3"]
        types: [text]
        exclude: '\.(tle|json|jsonl|csv)$'
