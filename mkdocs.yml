# The docs site: `make docs` runs `mkdocs build --strict --site-dir site`, so a broken link, a page missing from the
# nav, or a docstring reference to a name that does not exist fails the build. Preview: `.venv/bin/mkdocs serve`.
site_name: landscape-gym
site_description: Random 2D slices of movement-control optimization landscapes (trajectories, policies, test functions)
repo_name: landscape-gym
docs_dir: docs
site_dir: site
strict: true
exclude_docs: |
  *.py
# docs/data/ holds the result files the pages cite: served as they are, not pages of the nav
not_in_nav: |
  /data/**

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight
  palette:
    - scheme: default
      toggle:
        icon: material/brightness-7
        name: dark mode
    - scheme: slate
      toggle:
        icon: material/brightness-4
        name: light mode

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

markdown_extensions:
  - admonition
  - attr_list
  - md_in_html
  - tables
  - toc:
      permalink: true
  - pymdownx.details
  - pymdownx.superfences
  - pymdownx.highlight:
      anchor_linenums: true
  - pymdownx.inlinehilite
  - pymdownx.arithmatex:
      generic: true

plugins:
  - search
  - autorefs:
      resolve_closest: true
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            docstring_section_style: list
            extensions:
              - docs/api/rst_roles.py:RstRoles
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_symbol_type_heading: true
            show_symbol_type_toc: true
            show_signature_annotations: true
            separate_signature: true
            signature_crossrefs: true
            members_order: source
            filters: ["!^_"]
            show_if_no_docstring: false
            merge_init_into_class: true
            heading_level: 2

nav:
  - Home: index.md
  - Getting started:
      - Install: install.md
      - Commands: commands.md
      - Concepts and the core API: concepts.md
  - Guides:
      - The command line: cli.md
      - The SB3 callback, the loop logger and the CMA-ES hook: callback.md
      - TensorBoard and the report: dashboard.md
      - Gymnasium wrappers: wrappers.md
      - Trajectory optimization of any env: trajectory.md
      - Per-point diagnostics, curvature, lines: analysis.md
      - Ray and Slurm: cluster.md
  - Results:
      - Which claims of the paper hold: findings.md
      - Gallery: gallery.md
      - Performance: performance.md
  - Reference:
      - Reliability: reliability.md
      - Architecture: architecture.md
      - API:
          - api/index.md
          - Objectives: api/objectives.md
          - The grid: api/landscape.md
          - Analysis: api/analysis.md
          - Plotting: api/plotting.md
          - CMA-ES: api/cmaes.md
          - Callbacks: api/callbacks.md
          - Environments and wrappers: api/environments.md
          - Runs, reports, lines: api/runs.md
          - Shared helpers: api/foundations.md
