# The documentation site: `mkdocs serve` to read it while editing, `mkdocs build --strict` (CI) into site/.
# The API reference is read from the sources' numpydoc docstrings by mkdocstrings (docs/reference/).
site_name: symcontrol
site_description: Correct-by-construction control of nonlinear systems through symbolic models
docs_dir: docs
site_dir: site
theme:
  name: mkdocs
  navigation_depth: 3

nav:
  - Home: index.md
  - Your first problem: first-problem.md
  - Problem files: problem-files.md
  - Guarantees: guarantees.md
  - Missions: missions.md
  - Files and formats: files.md
  - Bigger than memory, and clusters: cluster.md
  - Benchmarks: benchmarks.md
  - Design: design.md
  - The public names: api.md
  - API reference:
      - reference/index.md
      - Systems and growth bounds: reference/system.md
      - Sets and regions: reference/sets.md
      - Symbolic models: reference/model.md
      - Specifications: reference/specs.md
      - Synthesis and results: reference/synthesis.md
      - Controllers: reference/controllers.md
      - Simulation: reference/simulation.md
      - Plotting: reference/plotting.md
      - Problem files: reference/problems.md

markdown_extensions:
  - toc:
      permalink: true
  - admonition
  - tables

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            members_order: source
            filters: ["!^_"]
            show_root_heading: true
            show_source: false
            show_signature_annotations: true
            separate_signature: true
            merge_init_into_class: true
            heading_level: 2
