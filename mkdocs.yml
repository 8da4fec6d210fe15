site_name: ssa_marl
site_description: Multi-agent RL environments for space-situational-awareness sensor tasking
repo_url: null
docs_dir: docs
strict: true
exclude_docs: |
  _ext/
hooks:
  - docs/_ext/hooks.py
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: ["."]
          options:
            docstring_style: google
            docstring_options:
              warn_missing_types: false  # mypy checks the annotations
              returns_named_value: false  # "Returns:" text is prose, not "name: description"
            extensions:
              - docs/_ext/sphinx_roles.py:SphinxRoles
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            heading_level: 2
            members_order: source
            filters: ["!^_"]
            merge_init_into_class: true
            separate_signature: true
            show_signature_annotations: true
            signature_crossrefs: true
            show_if_no_docstring: false
            inherited_members: false
nav:
  - Home: index.md
  - Researchers who train:
      - The environments: environment.md
      - Training: training.md
      - What learns, and why: learning.md
      - Scaling out (Ray, sweeps, RLlib): scaling.md
  - Analysts who compare:
      - Scenarios: scenarios.md
      - Policies: policies.md
      - Metrics: metrics.md
      - The benchmark: benchmark.md
      - Reproducing the dissertation: reproduction.md
  - Contributors:
      - Architecture: architecture.md
      - Design decisions: design.md
      - Performance: performance.md
      - Changelog: changelog.md
  - Glossary: glossary.md
  - API reference:
      - The front door (ssa_marl): api/index.md
      - physics: api/physics.md
      - scenario: api/scenario.md
      - estimation: api/estimation.md
      - sim: api/sim.md
      - envs: api/envs.md
      - policies: api/policies.md
      - experiments: api/experiments.md
      - training: api/training.md
      - rllib: api/rllib.md
      - torchrl: api/torchrl.md
      - errors and types: api/errors.md
