# The documentation site: `make docs` builds it into site/ (strict); the service serves it at
# /guide/ (UR5_GUIDE_DIR). Offline: no web fonts, no CDN; the search index works from file://.
site_name: UR5 Studio
site_description: Kinematics, dynamics and control of the Universal Robots UR5.
docs_dir: docs
site_dir: site
strict: true

theme:
  name: material
  font: false            # the system's fonts: no request to a font service
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight
  palette:
    - scheme: default
      primary: indigo

plugins:
  - search
  - offline              # search index as a script; links work from file:// too
  - mkdocs-jupyter:
      include: ["*.ipynb"]
      # Executed at every build so they never rot; a cell that raises fails the build.
      # The Docker image's builder stage sets UR5_DOCS_EXECUTE=false (no outputs there).
      execute: !ENV [UR5_DOCS_EXECUTE, true]
      allow_errors: false
      cache: false        # a cached output would hide a notebook broken by a code change
      include_requirejs: false
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            extensions:
              - griffe_pydantic: {schema: false}
            docstring_style: google
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            filters: ["!^_"]
            show_signature_annotations: true
            separate_signature: true
            merge_init_into_class: true

hooks:
  - tools/docs_figures.py  # figures/*.svg drawn by ur5core at build time
  - tools/docs_hooks.py    # the tutorials' nav entries; no external scripts in notebook pages

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

markdown_extensions:
  - admonition
  - attr_list
  - md_in_html
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.details

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Conventions: conventions.md
  - Kinematics: kinematics.md
  - Dynamics: dynamics.md
  - Controllers: controllers.md
  - Simulation: simulation.md
  - Studies: studies.md
  - Identification: identification.md
  - Collision: collision.md
  - Analysis: analysis.md
  - REST API: rest-api.md
  - 3D scene: scene.md
  - Dashboard: dashboard.md
  - Deployment: deployment.md
  - Performance: performance.md
  - Reproduction: reproduction.md
  - Testing: testing.md
  - Tutorials: []        # filled by tools/docs_hooks.py with docs/tutorials/*.ipynb
  - API reference:
      - reference/index.md
      - Robot and parameters: reference/robot.md
      - Kinematics and IK: reference/kinematics.md
      - Dynamics and regressor: reference/dynamics.md
      - Controllers: reference/controllers.md
      - Simulation: reference/simulation.md
      - Studies: reference/studies.md
      - Identification: reference/identification.md
      - Collision: reference/collision.md
      - Analysis: reference/analysis.md
      - Service settings: reference/settings.md

extra:
  generator: false
  # Found by the offline plugin (it adds a CDN copy only when no polyfill names iframe-worker).
  polyfills:
    - assets/javascripts/iframe-worker-shim.js
