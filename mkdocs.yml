site_name: hexapod-gym
site_description: Structural optimisation of the Szabad(ka)-III hexapod walking robot on MuJoCo
copyright: MIT licence
docs_dir: docs
exclude_docs: |
  hooks.py
hooks:
  - docs/hooks.py
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - toc.follow
  palette:
    - scheme: default
      primary: indigo
markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.details
  - pymdownx.arithmatex:
      generic: true
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: sphinx
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            members_order: source
            show_signature_annotations: false
            separate_signature: true
            heading_level: 3
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - The robot:
      - The 19 parameters: robot.md
      - The model: model.md
      - Scenarios: scenarios.md
      - Objectives and fitness: objectives.md
      - Conventions and fidelity to the paper: conventions.md
  - Design studies: study.md
  - Optimisation:
      - Optimisers and plugins: optimizers.md
      - The two-step strategy: two-step.md
      - Fidelity levels: fidelity.md
      - Pareto front: pareto.md
      - "The benchmark problem: instances, constraints, best-known values": benchmark-problem.md
      - Integrations: integrations.md
  - Reinforcement learning: rl.md
  - Export: export.md
  - Command line: cli.md
  - Results:
      - Benchmarks and reference results: benchmarks.md
      - Performance: performance.md
      - Reliability: reliability.md
  - API reference: api.md
  - Changelog: changelog.md
  - How to cite: cite.md
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
extra_css:
  - stylesheets/extra.css
