site_name: Vereniki DP
site_description: A test bench for dynamic positioning of the over-actuated floating platform Vereniki
strict: true
docs_dir: docs
exclude_docs: |
  hooks/
  *.py

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight
  palette:
    primary: indigo

hooks:
  - docs/hooks/performance.py

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: ["."]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            heading_level: 3
            members_order: source
            filters: ["!^_"]
            merge_init_into_class: true
            extensions:
              - docs/hooks/sphinx_roles.py

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true

validation:
  links:
    not_found: warn
    anchors: warn
    unrecognized_links: warn

nav:
  - Home: index.md
  - User guide:
      - Getting started: guide/getting-started.md
      - Tasks: guide/tasks.md
      - Sea and sensors: guide/sea-and-sensors.md
      - The platform: guide/platform.md
  - Controllers:
      - Overview: controllers/index.md
      - MB-PID and allocation: controllers/mbpid.md
      - Backstepping: controllers/backstepping.md
      - Laguerre MPC: controllers/lmpc.md
      - NMPC: controllers/nmpc.md
      - NMPC settings and tuning: nmpc.md
      - Deploying the NMPC: guide/deploying.md
  - Studies:
      - "reproduce and its report": studies/reproduce.md
      - Parasitic-thrust study: studies/parasitic.md
      - DP capability: studies/capability.md
      - Robustness and the guard: studies/robustness.md
      - Dask: studies/dask.md
  - Reference:
      - Architecture: architecture.md
      - Python API: api.md
      - Performance: performance.md
      - Changelog: changelog.md
