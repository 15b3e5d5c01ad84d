# The netrobots documentation: `mkdocs build --strict` (tests/test_docs.py builds it, warnings as errors).
# mkdocs + mkdocstrings[python] rather than Sphinx: the docs are Markdown already (docs/scenario.md),
# and mkdocstrings reads the API from the source and the _native.pyi stubs without building or importing it.
site_name: netrobots
site_description: Simulator of networked robotic systems with communication delays (Rust core, Python API)
docs_dir: docs
theme:
  name: mkdocs
  navigation_depth: 3
strict: true
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
nav:
  - Home: index.md
  - The scenario format: scenario.md
  - Controllers in Python: python_controllers.md
  - Chapters:
      - "2: joint-space synchronization": chapters/ch2.md
      - "3: task-space synchronization": chapters/ch3.md
      - "4: semi-autonomous teleoperation": chapters/ch4.md
      - "5: set-point control over delays": chapters/ch5.md
  - API reference:
      - Overview: reference/index.md
      - Running and results: reference/results.md
      - Scenarios and presets: reference/scenarios.md
      - Sweeps: reference/sweeps.md
      - Stability bounds and maps: reference/stability.md
      - Plots and animations: reference/plotting.md
      - Robot models and graphs: reference/models.md
      - Errors: reference/errors.md
      - Units: reference/units.md
hooks:
  - docs/hooks.py          # the chapters' figures (rendered at build time) and preset tables
markdown_extensions:
  - toc:
      permalink: true
  - admonition
  - tables
  - pymdownx.arithmatex:
      generic: true
  - pymdownx.superfences
extra_javascript:
  - javascripts/mathjax.js
  - https://cdn.jsdelivr.net/npm/mathjax@3/es5/tex-mml-chtml.js
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [python]
          options:
            extensions:
              - docs/griffe_doctest.py:DoctestFences   # doctest examples as code blocks
            docstring_style: google
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_symbol_type_heading: true
            heading_level: 3
            members_order: source
            show_if_no_docstring: false
            filters: ["!^_"]
            separate_signature: true
            show_signature_annotations: true
            signature_crossrefs: false
            merge_init_into_class: true
exclude_docs: |
  hooks.py
  griffe_doctest.py
