site_name: weaverbots
site_description: >-
  Swarms of very simple robots that find and gather at the best of many objects
  through sematectonic stigmergy: the weaver-ant leaf-curling task and
  relative-value-based randomness.
docs_dir: docs
site_dir: site
strict: true
exclude_docs: |
  /_ext/
hooks:
  - docs/_ext/hooks.py

theme:
  name: material
  font: false          # no web fonts: the site works offline
  features:
    - navigation.sections
    - navigation.indexes
    - navigation.top
    - content.code.copy
    - search.highlight
  palette:
    - scheme: default
      primary: green
      toggle: {icon: material/brightness-7, name: Dark}
    - scheme: slate
      primary: green
      toggle: {icon: material/brightness-4, name: Light}

validation:
  nav:
    omitted_files: warn
    not_found: warn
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
  - pymdownx.highlight
  - pymdownx.inlinehilite
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: [!relative $config_dir]
      check_paths: true

plugins:
  - search
  - offline
  - markdown-exec
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            extensions:
              - griffe_inherited_docstrings
              - griffe_sphinx
              - docs/_ext/sphinx_roles.py:SphinxRoles
            docstring_style: numpy
            docstring_section_style: table
            merge_init_into_class: true
            filters: ["!^_"]
            members_order: source
            show_root_heading: true
            show_root_full_path: true
            show_source: false
            show_signature_annotations: true
            separate_signature: true
            signature_crossrefs: true
            show_symbol_type_heading: true
            heading_level: 2

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Usage: usage.md
  - Tutorials:
    - Reproduce the paper: tutorials/reproduce.md
    - Your own rule: tutorials/own-rule.md
    - A sweep on Dask: tutorials/dask.md
    - Tune: tutorials/tune.md
    - Robots that adapt: tutorials/adapt.md
    - The embodied world: tutorials/embodied.md
    - The firmware: tutorials/firmware.md
    - Imperfect robots: tutorials/robustness.md
  - Studies and guides:
    - The paper's study: reproduction.md
    - Tuning: tuning.md
    - Writing your own decision rule: rules.md
    - Robots that adapt: adaptive.md
    - The embodied world: embodied.md
    - Imperfect robots: imperfections.md
    - The firmware: firmware.md
    - The explorer: explore.md
  - Concepts:
    - The model: concepts/model.md
    - Parameters: parameters.md
    - Seeding: concepts/seeding.md
    - The results store: concepts/store.md
    - Design decisions: design.md
    - The fast engine: fast-engine.md
    - How it is built, and how fast: benchmarks.md
  - Reference:
    - Command line: cli.md
    - Errors: errors.md
    - Python API:
      - reference/index.md
      - Parameters: reference/params.md
      - Scenarios: reference/scenarios.md
      - Trials and measures: reference/trials.md
      - Decision rules: reference/rules.md
      - Engines: reference/engines.md
      - Random streams: reference/rng.md
      - Sweeps: reference/experiments.md
      - The results store: reference/storage.md
      - Trace files: reference/tracefile.md
      - Errors: reference/errors.md
      - The paper's study: reference/reproduce.md
      - Tuning: reference/tuning.md
      - Comparing rules: reference/compare.md
      - Robustness: reference/robustness.md
      - The embodied world: reference/embodied.md
      - The firmware: reference/firmware.md
      - The explorer: reference/explore.md
      - Figures and views: reference/plotting.md
