site_name: APIDSM co-simulation
site_description: The APIDSM robot controller and the laws it is compared with, as FMI 2.0 and FMI 3.0 co-simulation FMUs, with a co-simulation master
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
  - The model: model.md
  - Table 3, entry by entry: table3.md
  - The FMUs: fmus.md
  - FMI 2.0 or FMI 3.0: fmi3.md
  - Platforms: platforms.md
  - Using the FMUs in other tools: other-tools.md
  - Your own model as an FMU: own-model.md
  - The command line: cli.md
  - Model exchange FMUs: model-exchange.md
  - The Python API: python-api.md
  - The master's design: design.md
  - Reliability: reliability.md
  - Performance: performance.md
  - Testing: testing.md
  - Extending: extending.md
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            show_source: false
            heading_level: 3
            show_root_heading: true  # every entry under its own name and signature
            show_root_full_path: false
            separate_signature: true
            show_signature_annotations: true
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
