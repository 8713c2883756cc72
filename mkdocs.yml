# The documentation site: scripts/docs.sh builds and serves it (mkdocs 1.6.1, pinned in requirements.txt);
# scripts/test.sh builds it strictly (a broken link, a page left out of the navigation or a missing anchor fails).
site_name: SAP leg stack
site_description: Two-stage adaptive impedance control of the SAP pneumatic leg as a ROS 2 Jazzy node graph
docs_dir: docs
site_dir: out/site
strict: true
exclude_docs: |
  hooks.py
theme:
  name: mkdocs
  navigation_depth: 3
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - The graph: graph.md
  - Recording, playing, replaying, analysing: recording.md
  - Parameters and live gains: parameters.md
  - The robot: robot.md
  - Faults and recovery: faults.md
  - Sweeps: sweeps.md
  - Your node in our graph: your-node.md
  - Benchmarks: benchmarks.md
  - Reference:
      - Configuration: reference/configuration.md
      - The wiring table: reference/wiring.md
      - API of sap_leg.core: reference/api.md
  - For contributors:
      - The design: design.md
      - Contributing: contributing.md
validation:
  nav:
    omitted_files: warn
    not_found: warn
    absolute_links: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn
hooks:
  - docs/hooks.py
markdown_extensions:
  - toc:
      permalink: true
  - tables
  - fenced_code
  - admonition
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            show_source: false
            docstring_style: google
            members_order: source
            show_root_heading: true
            heading_level: 2
