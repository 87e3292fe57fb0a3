site_name: wmr_exp
site_description: Experiment management and reporting for Ye & Wang (2020) adaptive sliding-mode control of a wheeled mobile robot
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features: [navigation.sections, navigation.top, content.code.copy, search.highlight]
  palette:
    - scheme: default
markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
hooks:
  - docs/hooks/reference.py   # the reference tables, generated from the code; guide/pipelines.md
exclude_docs: |
  /hooks/
validation:
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn
nav:
  - Home: index.md
  - Install: install.md
  - User guide:
      - Runs: guide/runs.md
      - Sweeps: guide/sweeps.md
      - Scenarios: guide/scenarios.md
      - Outputs: guide/outputs.md
      - Reports: guide/reports.md
      - Across sweeps: guide/workbench.md
      - Tuning: guide/tuning.md
      - Archives: guide/archives.md
      - Pipelines: guide/pipelines.md
      - Clusters: guide/clusters.md
      - Your own controller: guide/own-controller.md
  - Reference:
      - Configuration: reference/config.md
      - Metrics: reference/metrics.md
      - The loop contract: reference/loop-contract.md
  - Design:
      - The layers: design/layers.md
      - Sweeper and launcher: design/launcher.md
      - Speed: design/speed.md
  - Notes on the paper: notes.md
