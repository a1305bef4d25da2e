site_name: nfvs-drake
site_description: Navigation-function-based visual servo control (Chen et al., Automatica 2007) as Drake systems
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
  palette:
    primary: indigo
hooks:
  - docs/hooks.py
nav:
  - Home: index.md
  - User guide:
      - Getting started: getting-started.md
      - Tutorial notebook: tutorial.md
      - Scenarios: scenarios.md
      - Scenario fields: scenario-fields.md
      - Command-line reference: cli.md
      - The method: method.md
      - The eye-in-hand iiwa: iiwa.md
      - The rendered loop: rendered.md
      - Lab targets, calibration, noise: lab-measurement.md
      - Baselines and the comparison: baselines.md
      - Monte Carlo campaigns: campaigns.md
      - Running on a real iiwa: hardware.md
      - Troubleshooting: troubleshooting.md
  - Developer guide:
      - Architecture: architecture.md
      - Benchmarks: benchmarks.md
  - API reference:
      - reference/index.md
      - Core (the paper's math): reference/core.md
      - Vision: reference/vision.md
      - Systems: reference/systems.md
      - Scenarios: reference/scenarios.md
      - Builders: reference/builders.md
      - Runs: reference/runs.md
      - Campaigns: reference/campaigns.md
  - Changelog: changelog.md
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          options:
            show_source: false
            show_root_heading: true
            members_order: source
            docstring_style: sphinx
            show_if_no_docstring: false
            filters: ["!^_"]
            heading_level: 2
