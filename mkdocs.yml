site_name: Jettison
site_description: Monte-Carlo stage-separation risk analysis
docs_dir: docs
strict: true
exclude_docs: |
  hooks.py
  /_*.md
  performance/*.md
theme:
  name: material
  features: [navigation.sections, content.code.copy]
hooks:
  - docs/hooks.py
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          options:
            show_source: false
            docstring_style: numpy
            members_order: source
            show_root_heading: true
markdown_extensions:
  - admonition
  - tables
  - toc: {permalink: true}
  - pymdownx.superfences
  - pymdownx.snippets: {base_path: [docs], check_paths: true}
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Guides:
      - Your first scenario: guides/first-scenario.md
      - The service: guides/service.md
      - Ground test and calibration: guides/ground-test.md
      - Launcher separation with variable mass: guides/launcher.md
      - Rare events and Sobol' indices: guides/rare-events.md
      - An existing dask cluster: guides/dask-cluster.md
      - Python API walkthrough: guides/python-api.md
  - Reference:
      - Conventions: reference/conventions.md
      - Scenario: reference/scenario.md
      - Outputs: reference/outputs.md
      - Command line: reference/cli.md
      - Settings: reference/settings.md
      - REST API: reference/rest.md
      - Python API: reference/python.md
  - Modelling notes:
      - The two engines: modelling/engines.md
      - Engine choices: modelling/engine.md
      - Campaign choices: modelling/campaign.md
  - Performance: performance.md
  - Operations and troubleshooting: operations.md
  - Contributing: contributing.md
