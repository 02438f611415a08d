# The docs site: `.venv/bin/mkdocs build --strict` (tests/test_docs.py runs it), `.venv/bin/mkdocs serve`.
site_name: slipest
site_description: Wheel-slip estimation for unmanned ground vehicles
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Estimating slip from your logs: estimating.md
  - The vehicle file: vehicle-file.md
  - Python API: python-api.md
  - Estimators:
      - EKF: estimators/ekf.md
      - UKF: estimators/ukf.md
      - SMO: estimators/smo.md
      - MHE: estimators/mhe.md
  - Generating C code: codegen.md
  - The C runtime: c-runtime.md
  - Deploying to a controller: deploying.md
  - Commanded wheel speeds: commanded_wheels.md
  - Reading the figures: figures.md
  - Results:
      - Sensors before/after: bench/sim-before-after.md
      - Re-opening at a start: bench/start-reopen.md
      - Health before/after: bench/health.md
      - Noise tuning: bench/tune.md
      - SMO tuning: bench/smo-tune.md
      - MHE real-time iteration: bench/mhe-rti.md
      - Lean SMO: bench/smo-lean.md
  - Benchmarks:
      - Overview: benchmarks.md
      - Python runners: bench/python.md
      - C runtime: bench/c-runtime.md
      - Generated code size: bench/code-size.md
      - C against Python: bench/parity-c.md
      - Float MHE: bench/mhe-float.md
      - MHE in C: bench/mhe-c.md
      - "--backend c": bench/backend-c.md
      - Cortex-M, Release: bench/cortex-m-release.md
      - Cortex-M, MinSizeRel: bench/cortex-m-minsizerel.md
      - Cortex-M, MinSizeRel, MHE RTI: bench/cortex-m-minsizerel-rti.md
      - Cortex-M, MinSizeRel, MHE N = 20: bench/cortex-m-minsizerel-n20.md
      - Reading a large CSV log: bench/big-csv.md
      - Outage runs (10^6 C steps): bench/outage-runs.md
      - Fuzzing the C API: bench/fuzz.md
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.snippets:
      # the C API page includes runtime_c/include/slipest/slipest.h as it is
      base_path: ["."]
      check_paths: true
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            extensions: [docs/griffe_rst.py:RstRoles]
            docstring_style: sphinx
            show_source: false
            show_root_heading: true
            heading_level: 4
            members_order: source
            filters: ["!^_"]
