# The documentation site: `make docs` builds it strictly (every warning is an error) into site/.
# API pages, the gallery and the home page are generated at build time by
# docs/scripts/gen_pages.py from the package tree, examples/ and README.md, so they follow
# module moves and new examples without edits here.
site_name: flexarm
site_description: Simulation, analysis and control of flexible-link and underactuated manipulators
docs_dir: docs
site_dir: site
strict: true
exclude_docs: |
  /scripts/

theme:
  name: material
  features:
    - navigation.sections
    - navigation.indexes
    - content.code.copy

nav:
  - Home: index.md
  - User guide:
      - guide/models.md
      - guide/controllers.md
      - guide/rollouts.md
      - guide/simulator.md
      - guide/analysis.md
      - guide/cli.md
      - Benchmark and tuning: benchmark.md
      - tip_tracking.md
      - distributed.md
      - real_arms.md
      - large_deflection.md
  - Gallery: gallery/
  - API reference: reference/
  - Design notes: design.md
  - Performance: performance.md

markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences

plugins:
  - search
  - gen-files:
      scripts:
        - docs/scripts/gen_pages.py
  - literate-nav:
      nav_file: SUMMARY.md
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [python]
          options:
            # The project's docstrings are Markdown prose (units and shapes in the text),
            # not Google/numpy sections: render them as they are.
            docstring_style: null
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            show_submodules: false
            filters: ["!^_"]
            heading_level: 2
