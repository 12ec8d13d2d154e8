site_name: ntg
site_description: Cooperative trajectories for robot teams under spatial and Allen-style temporal constraints
docs_dir: docs
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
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
  - docs/hooks.py
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: ["."]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            members_order: source
            merge_init_into_class: true
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - The mission language: mission.md
  - Relations and disjunctions: relations.md
  - How it solves: solver.md
  - Replanning and simulation: replanning.md
  - Distributed planning: distributed.md
  - Batches and clusters: batch.md
  - The Python API: python-api.md
  - Logs, live view, exports: logs.md
  - On the map, and out to robots: maps.md
  - Gallery: gallery.md
  - Architecture: architecture.md
  - Benchmarks: benchmarks.md
  - Errors and troubleshooting: errors.md
  - API reference: api.md
  - Sample report: sample-report/report.md
exclude_docs: |
  hooks.py
