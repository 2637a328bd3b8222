site_name: QE-ES
site_description: Evolution Strategies that select for evolvability (ES, E-ES, QE-ES) and novelty
docs_dir: docs
strict: true
validation:
  anchors: warn  # a link to a missing heading fails the strict build
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Tutorial: tutorial.md
  - Concepts: concepts.md
  - Methods:
      - Overview: methods/index.md
      - ES: methods/es.md
      - E-ES (variance): methods/evolvability.md
      - E-ES (entropy): methods/entropy_evolvability.md
      - QE-ES: methods/quality_evolvability.md
      - QE-ES (entropy): methods/quality_entropy_evolvability.md
      - NS-ES: methods/novelty.md
      - NSR-ES: methods/novelty_fitness.md
      - NSRA-ES: methods/novelty_fitness_adaptive.md
      - QN-ES: methods/quality_novelty.md
      - QEN-ES: methods/quality_evolvability_novelty.md
      - ME-ES explore: methods/me_es_explore.md
      - ME-ES exploit: methods/me_es_exploit.md
      - ME-ES explore-exploit: methods/me_es_explore_exploit.md
      - ME-QE-ES: methods/me_qe_es.md
      - ME-QE-ES explore-exploit: methods/me_qe_es_explore_exploit.md
  - How-to guides:
      - An objective: how-to/objective.md
      - A stateful objective: how-to/stateful-objective.md
      - A ranker: how-to/ranker.md
      - A strategy: how-to/strategy.md
      - ME-ES and QD measures: how-to/map-elites.md
      - A task: how-to/task.md
      - Sweeps and W&B: how-to/sweeps.md
      - Several machines: how-to/machines.md
      - Stopping, resuming, faults: how-to/faults.md
      - Rendering a policy: how-to/render.md
      - GPUs (MuJoCo Warp): how-to/gpu.md
  - Environments: environments.md
  - Configuration: configuration.md
  - Studies:
      - Overview: studies/index.md
      - The paper's experiments: studies/paper.md
      - The trap-size law: studies/trap-size-law.md
      - Novelty beside evolvability: studies/novelty.md
      - Why QE-ES falls back: studies/fall-back.md
      - "Why QE-ES falls back: the history": studies/fall-back-history.md
      - The MuJoCo robots: studies/mujoco.md
      - An archive of policies (ME-ES): studies/map-elites.md
      - A pre-registered replication: studies/replication.md
  - Benchmarks: benchmarks.md
  - API reference:
      - Parts and the run: reference/run.md
      - Strategies: reference/strategies.md
      - Objectives and rankers: reference/selection.md
      - Tasks and evaluation: reference/evaluation.md
      - Environments: reference/envs.md
      - Analysis: reference/analysis.md
  - Citing: citing.md
  - Changelog: changelog.md
markdown_extensions:
  - admonition
  - attr_list  # {#key} anchors: docs/citing.md's entries, linked from the method pages
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: ["."]
          options:
            show_source: false
            members_order: source
            docstring_style: google
            show_root_heading: true
            show_signature_annotations: true
            separate_signature: true
exclude_docs: |
  examples/
  __init__.py
  studies/*.py
  methods/*.py
