# The documentation site. Build: see docs/index.md, "Building these docs".
# CI builds it with `mkdocs build --strict`: every warning is an error.
site_name: semsearch
site_description: Autonomous search of semantic objects in unknown environments (Qian, Fu, Xiao).
docs_dir: docs
site_dir: site
strict: true
exclude_docs: |
  requirements.txt
  _griffe/
theme:
  name: readthedocs
  navigation_depth: 3

nav:
  - Home: index.md
  - Architecture: architecture.md
  - The method: method.md
  - Conventions: conventions.md
  - Scenario files: scenario.md
  - ROS 2: ros2.md
  - Benchmarks: benchmarks.md
  - API reference:
      - Overview: api/index.md
      - semsearch.types: api/types.md
      - semsearch.params: api/params.md
      - semsearch.protocols and testing: api/protocols.md
      - semsearch.mapping: api/mapping.md
      - semsearch.prior: api/prior.md
      - semsearch.planning: api/planning.md
      - semsearch.agent: api/agent.md
      - semsearch.sim: api/sim.md
      - semsearch.eval: api/eval.md
      - semsearch.ros: api/ros.md

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

markdown_extensions:
  - toc:
      permalink: true
  - admonition
  - tables
  - attr_list
  - pymdownx.arithmatex:
      generic: true
  - pymdownx.superfences

extra_javascript:
  - https://cdn.jsdelivr.net/npm/mathjax@3/es5/tex-mml-chtml.js

plugins:
  - search
  - autorefs
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            extensions:
              - griffe_sphinx
              - docs/_griffe/sphinx_roles.py:SphinxRoles
            docstring_style: numpy
            docstring_section_style: table
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_object_full_path: false
            show_symbol_type_heading: true
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            filters: ["!^_"]
            merge_init_into_class: true
            show_if_no_docstring: false
            heading_level: 2
