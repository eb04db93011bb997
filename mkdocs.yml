site_name: flapjax
site_description: Differentiable, JAX-accelerated reduced-order solver for flexible flapping wings
repo_name: flapjax
strict: true  # a warning (broken link, unresolved cross-reference) fails the build
validation:  # broken links and anchors are warnings, so --strict fails on them
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

theme:
  name: material
  font: false  # system fonts: no request to a font service
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight
  palette:
    - scheme: default
      primary: indigo
      toggle:
        icon: material/brightness-7
        name: Dark mode
    - scheme: slate
      primary: indigo
      toggle:
        icon: material/brightness-4
        name: Light mode

markdown_extensions:
  - admonition
  - attr_list
  - footnotes
  - tables
  - toc:
      permalink: true
      toc_depth: 3
  - pymdownx.arithmatex:  # $...$ and $$...$$ in pages and docstrings, typeset by MathJax
      generic: true
  - pymdownx.details
  - pymdownx.highlight:
      anchor_linenums: true
  - pymdownx.inlinehilite
  - pymdownx.superfences
  - pymdownx.snippets:
      check_paths: true
      base_path: ["."]

extra_javascript:
  - _static/mathjax.js
  - https://cdn.jsdelivr.net/npm/mathjax@3/es5/tex-mml-chtml.js

extra_css:
  - _static/extra.css

hooks:
  - docs/hooks.py  # tables generated from flapjax's registries
exclude_docs: |
  hooks.py

plugins:
  - search
  - autorefs
  - mkdocs-jupyter:
      cache: false  # no cache folder in the work tree
      execute: false  # the notebooks are executed by the test suite (tests/test_notebooks.py)
      include_source: true
      no_prompt: true  # no empty In [ ] prompts: the pages show the notebooks unexecuted
      ignore_h1_titles: true
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: ["."]
          options:
            # the docstrings are Markdown with **Arguments:** / **Returns:** lists (the
            # equinox/diffrax convention), not Google or NumPy sections: render them as written.
            docstring_style: null
            heading_level: 2
            members_order: source
            show_root_heading: true
            show_root_full_path: true
            show_source: false
            show_bases: true
            show_signature_annotations: false
            separate_signature: true
            show_symbol_type_heading: true
            show_symbol_type_toc: true
            show_if_no_docstring: false
            filters: ["!^_"]

nav:
  - Home: index.md
  - Guide:
      - Command line and config files: cli.md
      - The model: model.md
      - Wing structures: wings.md
      - Kinematics and aerodynamics: kinematics-aero.md
      - Named parameters and outputs: params-outputs.md
      - Sweeps: sweeps.md
      - Measured strain and calibration: calibration.md
      - Stiffness design: design.md
      - Validation: validation.md
      - Benchmarks: benchmarks.md
  - Notebooks:
      - The paper wing (Schwab 2019): notebooks/01_schwab2019.ipynb
      - Wing structures: notebooks/02_wing_structures.ipynb
      - Sweeps: notebooks/03_sweeps.ipynb
      - Calibration: notebooks/04_calibration.ipynb
      - Kinematics and aerodynamics: notebooks/05_kinematics_and_aero.ipynb
      - Stiffness design: notebooks/06_stiffness_design.ipynb
      - Forward flight and unsteady aerodynamics: notebooks/07_forward_flight.ipynb
      - Plate wings: notebooks/07_plate_wings.ipynb
  - API reference:
      - The flapjax namespace: api/index.md
      - flapjax.model: api/model.md
      - flapjax.wing: api/wing.md
      - flapjax.modes: api/modes.md
      - flapjax.kinematics: api/kinematics.md
      - flapjax.aero: api/aero.md
      - flapjax.solve: api/solve.md
      - flapjax.params: api/params.md
      - flapjax.outputs: api/outputs.md
      - flapjax.loads: api/loads.md
      - flapjax.sweeps: api/sweeps.md
      - flapjax.calibration: api/calibration.md
      - flapjax.posterior: api/posterior.md
      - flapjax.manifest: api/manifest.md
      - flapjax.design: api/design.md
      - flapjax.config: api/config.md
      - flapjax.presets: api/presets.md
      - flapjax.signal: api/signal.md
      - flapjax.data: api/data.md
      - flapjax.ringdown: api/ringdown.md
      - flapjax.plot: api/plot.md
      - flapjax.errors: api/errors.md
  - Changelog: changelog.md
