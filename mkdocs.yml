# The documentation site: `pip install ".[docs]" && mkdocs serve` (or `mkdocs build --strict`).
# To add a page: put it under docs/ and add one line to `nav` below. The API reference and the
# env tables are generated at build time by scripts/docs_hooks.py.
site_name: smcspo-gym
site_description: >-
  Gymnasium robot-arm tracking envs with position-only sensing, and the SMCSPO, SMC and CTM
  controllers of Moura, Elmali and Olgac (1997).
docs_dir: docs
strict: true
# Offline: no web fonts (theme.font: false), no analytics, no CDN; pages link as .html files, so
# the built site/ also reads from disk (the search needs a web server, e.g. mkdocs serve).
use_directory_urls: false

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Environments: environments.md
  - Panda-v0: panda.md
  - "Conditions: measurement delay": conditions.md
  - Agents and observers: agents.md
  - Your own arm: arms.md
  - Results:
      - "Leaderboard: the track-v1 benchmark": leaderboard.md
      - Reproducing the paper: paper.md
      - Observer benchmark: observer-benchmark.md
      - Classical baselines: baselines.md
      - Residual RL: residual-rl.md
      - "Classical frontier: error against control activity": frontier.md
      - Sweeps: sweeps.md
      - Performance: performance.md
  - Architecture: architecture.md
  - Contributing: contributing.md
  - Changelog: changelog.md
  - API reference: api/index.md

validation:
  nav:
    omitted_files: warn
    not_found: warn
    absolute_links: warn
  links:
    not_found: warn
    absolute_links: warn
    unrecognized_links: warn
    anchors: warn

theme:
  name: material
  font: false
  features:
    - navigation.sections
    - navigation.indexes
    - content.code.copy
  palette:
    - scheme: default
      toggle:
        icon: material/weather-night
        name: dark mode
    - scheme: slate
      toggle:
        icon: material/weather-sunny
        name: light mode

plugins:
  - search
  - autorefs
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            extensions:
              - scripts/docs_hooks.py:UnitStars
            docstring_style: google
            show_source: false
            show_root_heading: false
            heading_level: 2
            members_order: source
            filters: ["!^_"]
            show_signature_annotations: true
            separate_signature: true
            merge_init_into_class: true
            show_if_no_docstring: false

hooks:
  - scripts/docs_hooks.py

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.snippets:
      check_paths: true
