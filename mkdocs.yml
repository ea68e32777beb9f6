# The documentation site: `make docs` builds it with `mkdocs build --strict` into site/.
# Executed blocks (markdown-exec) run the public API at build time, so their numbers
# and figures come from the build. Nothing is fetched from the network: no web
# fonts, no CDN scripts (theme.font: false; no plugin that downloads).
site_name: continuumlab
site_description: Model-free control of tendon-driven continuum robots
docs_dir: docs
site_dir: site
strict: true
use_directory_urls: false

theme:
  name: material
  font: false
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Concepts: concepts.md
  - Your own robot's data: own-data.md
  - Calibrating the simulator: calibration.md
  - Real robot: real-robot.md
  - Guides:
      - The command line: cli.md
      - One command, one report: report.md
      - Configuration: configuration.md
      - In Python: python.md
      - "Scaling out: local processes and Dask": scaling.md
  - Results:
      - What it shows: results.md
      - The simulated robot: simulated-robot.md
      - Benchmarks: benchmarks.md
      - "Fewer measurements: learning curves": sample-efficiency.md
  - API reference:
      - api/index.md
      - continuumlab: api/continuumlab.md
      - continuumlab.robot: api/robot.md
      - continuumlab.collection: api/collection.md
      - continuumlab.data: api/data.md
      - continuumlab.models: api/models.md
      - continuumlab.evaluate: api/evaluate.md
      - continuumlab.identify: api/identify.md
      - continuumlab.calibration: api/calibration.md
      - continuumlab.experiments: api/experiments.md
      - continuumlab.controllers: api/controllers.md
      - continuumlab.report: api/report.md
      - continuumlab.pipeline: api/pipeline.md
  - Contributing:
      - Contributing: contributing.md
      - Layout: layout.md

markdown_extensions:
  - admonition
  - attr_list
  - md_in_html
  - tables
  - toc:
      permalink: true
  - pymdownx.details
  - pymdownx.highlight
  - pymdownx.superfences

# docs/_render.py renders the committed benchmark and run figures (benchmarks/results/);
# as a hook it puts itself on sys.path for the pages' executed blocks.
hooks:
  - docs/_render.py

exclude_docs: |
  _render.py

plugins:
  - search
  - markdown-exec
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            show_signature_annotations: true
            separate_signature: true
            merge_init_into_class: true
            filters: ["!^_"]

extra:
  generator: false

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
