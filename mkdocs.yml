# The docs site: `.venv/bin/mkdocs serve` (http://127.0.0.1:8000) or `.venv/bin/mkdocs build
# --strict` (into site/); CI builds it with --strict, so a broken link or reference fails.
site_name: rltops
site_description: "RL-TOPs: teleo-reactive planning over reinforcement-learnt teleo-operators"
repo_name: rltops
docs_dir: docs
site_dir: site
use_directory_urls: false  # site/index.html browses from disk, without a server
exclude_docs: |
  hooks.py
strict: true
validation:
  links:
    anchors: warn  # a link to a missing #heading fails --strict too
hooks:
  - docs/hooks.py  # Sphinx roles in the docstrings (:func:`x`) shown as code

theme:
  name: material
  font: false  # the system's fonts: the site builds and reads offline
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight
  palette:
    - scheme: default
      primary: blue grey

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
      # GitHub's anchors (unicode kept, punctuation dropped): the pages' links work on both
      slugify: !!python/object/apply:pymdownx.slugs.slugify {kwds: {case: lower}}
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.details

plugins:
  - search
  - mkdocs-jupyter:
      include: ["notebooks/*.py"]
      execute: !ENV [RLTOPS_DOCS_EXECUTE, true]  # false: a quick build without outputs
      allow_errors: false
      include_source: true
      ignore_h1_titles: true
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            filters: ["!^_"]
            merge_init_into_class: true
            show_if_no_docstring: false

nav:
  - Home: index.md
  - Tutorials:
      - The five rooms: notebooks/five_rooms.py
      - Your own domain and world: notebooks/own_domain.py
      - PDDL in, TR-tree out: notebooks/pddl.py
      - Gymnasium both ways: notebooks/gymnasium.py
  - Guide:
      - The .tops language: language.md
      - Planning: planning.md
      - Planning with what was learnt: models.md
      - PDDL: pddl.md
      - Learning TOPs from traces: induce.md
      - Execution: execution.md
      - Learning: learning.md
      - Contradictions: contradictions.md
      - Environments: environments.md
      - Continuous worlds: continuous.md
      - Neural modules: deep.md
      - MiniGrid missions: minigrid.md
      - Gymnasium: gymnasium.md
      - Taxi: taxi.md
      - Exploration schedules: exploration.md
      - Settings: settings.md
      - Experiments: experiments.md
      - Sweeps: sweeps.md
      - Scale (Ray): scale.md
      - Tracking (TensorBoard): tracking.md
      - Behaviour trees (py_trees): behaviour-trees.md
      - Hexapod: hexapod.md
  - Results:
      - Graph 1 reproduced: results.md
      - Graph 1's shape: graph1.md
  - Reliability: reliability.md
  - Development: development.md
  - API reference:
      - api/index.md
      - rltops: api/rltops.md
      - rltops.lang: api/lang.md
      - rltops.planning: api/planning.md
      - rltops.learning: api/learning.md
      - rltops.envs: api/envs.md
      - rltops.exec: api/exec.md
      - rltops.studies: api/studies.md
      - rltops.gym: api/gym.md
      - rltops.render: api/render.md
      - rltops.bt: api/bt.md
