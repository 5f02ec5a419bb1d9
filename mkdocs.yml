# The jaxrod documentation site: `make docs` (.venv/bin/mkdocs build --strict) writes it into site/.
# Sources in docs/; docs/notebooks and docs/results are relative symlinks to ../notebooks and
# ../scripts/results, so the notebooks and the benchmark figures are used where they are committed.
# The build needs no network; MathJax is loaded from a CDN when a page is viewed.
site_name: jaxrod
site_description: A differentiable JAX solver for thin elastic Kirchhoff rods with bend and twist in viscous fluid
docs_dir: docs
site_dir: site
strict: true

theme:
  name: material
  font: false # system fonts: no request to Google Fonts when a page is viewed
  features:
    - navigation.sections
    - navigation.top
    - navigation.footer
    - toc.follow
    - search.highlight
    - content.code.copy
  palette:
    - media: "(prefers-color-scheme: light)"
      scheme: default
      primary: indigo
      toggle:
        icon: material/brightness-7
        name: Dark mode
    - media: "(prefers-color-scheme: dark)"
      scheme: slate
      primary: indigo
      toggle:
        icon: material/brightness-4
        name: Light mode

# docs/hooks.py is the build's code, not a page; of the symlinked folders only the notebooks and the
# figures and JSON of scripts/results are published.
exclude_docs: |
  /hooks.py
  /notebooks/*
  !/notebooks/*.ipynb
  /results/*
  !/results/*.png
  !/results/*.json
  .ipynb_checkpoints/

hooks:
  - docs/hooks.py

markdown_extensions:
  - abbr
  - admonition
  - attr_list
  - def_list
  - footnotes
  - md_in_html
  - tables
  - toc:
      permalink: true
  - pymdownx.arithmatex:
      generic: true
  - pymdownx.details
  - pymdownx.highlight:
      anchor_linenums: true
  - pymdownx.inlinehilite
  - pymdownx.superfences
  - pymdownx.snippets:
      check_paths: true

extra_javascript:
  - javascripts/mathjax.js
  - https://cdn.jsdelivr.net/npm/mathjax@3/es5/tex-mml-chtml.js

plugins:
  - search
  - mkdocs-jupyter:
      include: ["*.ipynb"]
      execute: false # committed with their outputs (scripts/tools/run_notebooks.py executes them in place)
      include_source: true # a download link to the .ipynb on each notebook page
      cache: false
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            # The docstrings are Markdown with bold "**Arguments:**" sections, not Google or NumPy style.
            docstring_style: null
            show_root_heading: true
            show_root_full_path: true
            show_root_members_full_path: false
            show_object_full_path: false
            show_source: false
            show_bases: true
            members_order: source
            heading_level: 2
            filters: ["!^_"]
            merge_init_into_class: true
            show_signature_annotations: true
            separate_signature: true
            signature_crossrefs: false
            show_symbol_type_heading: true
            show_symbol_type_toc: true
            show_if_no_docstring: false
            show_submodules: false

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - User guide:
      - The model: model.md
      - Scenes and fluid models: scenes.md
      - Open water and walls: free-space.md
      - Temperature and noise: temperature.md
      - Several rods and energy terms: terms.md
      - Time stepping: time-stepping.md
      - Gradients, fitting, ensembles: gradients.md
      - Fitting experimental data: fitting-data.md
      - Output files: output.md
      - Command line: cli.md
  - Results:
      - Validation: validation.md
      - Performance: performance.md
      - One scene across devices: devices.md
  - Developers:
      - Extending jaxrod: extending.md
      - Package layout: layout.md
  - Notebooks:
      - Ring equilibria: notebooks/01_ring_equilibria.ipynb
      - Michell's instability: notebooks/02_michell_instability.ipynb
      - Fitting moduli: notebooks/03_fit_moduli.ipynb
      - A twist ensemble: notebooks/04_twist_ensemble.ipynb
      - Fitting in fluid: notebooks/05_fit_in_fluid.ipynb
      - Contact and motors: notebooks/06_contact_and_motors.ipynb
      - Open water and walls: notebooks/07_open_water.ipynb
      - Thermal rods: notebooks/08_thermal_rods.ipynb
  - API reference:
      - api/index.md
      - Rod and loads: api/rod.md
      - Energy terms: api/terms.md
      - Fluid and coupling: api/fluid.md
      - Scenes:
          - Scene and fluid models: api/scenes.md
          - jaxrod.scene: api/scene.md
      - Time stepping:
          - State, step, solve, simulate: api/time-stepping.md
          - Steppers: api/steppers.md
          - jaxrod.timestep: api/timestep.md
          - jaxrod.chebyshev: api/chebyshev.md
      - Statics: api/statics.md
      - Inverse problems:
          - fit, ensemble, parameters: api/inverse.md
          - jaxrod.parameters: api/parameters.md
      - Analysis:
          - jaxrod.diagnostics: api/diagnostics.md
          - jaxrod.topology: api/topology.md
          - jaxrod.analytic: api/analytic.md
      - Output:
          - Trajectory and files: api/output.md
          - jaxrod.io: api/io.md
      - Command line:
          - jaxrod.presets: api/presets.md
