# The documentation site: `make docs` builds it into site/ (strict: a broken link, anchor,
# include or API reference fails the build). Pages live in docs/ beside the committed data
# they show; tests/test_docs.py runs every command and snippet on them.
site_name: mjvar
site_description: Morphological variation in evolutionary robotics (Carvalho & Nolfi), natively in MuJoCo and dm_control
docs_dir: docs
site_dir: site
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight
  palette:
    - scheme: default
      primary: teal

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

# the committed data the tests and the analysis read: not pages, and only the pictures are shown
exclude_docs: |
  *.csv
  *.json
  *.tar.gz
  *.npz
  *.pt
  reproduction/parked/
  reproduction/*/evaluations/
  *.pdf
  reproduction/*/report/
  readme_figures/report.md
  variations/runs/
  learning/summary.md

hooks:
  - scripts/docs_hooks.py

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
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: ["."]
          options:
            docstring_style: null
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            heading_level: 3
            show_signature_annotations: true
            separate_signature: true

nav:
  - Home: index.md
  - Tutorials:
      - First run and TensorBoard: tutorials/first-run.md
      - A sweep and its report: tutorials/sweep-report.md
      - Reading IV and SNR: tutorials/iv-snr.md
      - Robustness tests: tutorials/robustness.md
      - Body variations and ivscan: tutorials/body-variations.md
      - The paper at full scale (Slurm, Ray): tutorials/full-scale.md
      - Your own robot: tutorials/own-robot.md
      - Watching a controller live: tutorials/viewer.md
  - Guide:
      - Installing: guide/install.md
      - The robots: guide/robots.md
      - Tasks as dm_control environments: guide/tasks.md
      - Gymnasium: guide/gymnasium.md
      - Morphological variations: guide/variations.md
      - Training and its promises: guide/training.md
      - What a config may contain: guide/configs-allowed.md
      - Sweeps and presets: guide/sweeps.md
      - Learning works: guide/learning.md
      - Performance: guide/performance.md
      - How mjvar differs: guide/differences.md
  - Reproduction:
      - REPRODUCTION.md: reproduction.md
      - Verdict rules: reproduction/RULES.md
      - Claims: reproduction/claims.md
      - Tables: reproduction/tables.md
      - "Variations study": variations/STUDY.md
      - "Variations study: rules": variations/RULES.md
      - "Variations study: HalfCheetah": variations/halfcheetah/STUDY.md
  - Reference:
      - Command lines: reference/cli.md
      - Training configuration: reference/config.md
      - TensorBoard tags: reference/tensorboard.md
      - Run directory: reference/run-directory.md
      - File formats: reference/formats.md
      - Errors and faults: reference/errors.md
      - Python API: reference/api.md
      - Pretrained controllers (zoo): reference/zoo.md
      - dm_control suite tasks: reference/dmc.md
      - Code layout: reference/layout.md
