site_name: ridecharge
site_description: >-
  Compute and verify Nash / generalized Nash equilibria; the renewable-charging
  ride-sharing game of Perotti et al.
docs_dir: docs
strict: true
exclude_docs: |
  hooks.py
  gen_figures.py

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

theme:
  name: material
  font: false
  features:
    - content.code.copy
    - navigation.sections

nav:
  - Home: index.md
  - Quickstart: quickstart.md
  - Theory: theory.md
  - The model: model.md
  - Reproduction: reproduction.md
  - Output files: outputs.md
  - "Schemes: is every slot an equilibrium?": schemes.md
  - "Ablation: the authors' choices": ablation.md
  - "City scale: the reference scenario": city.md
  - "Competing operators: shared chargers": compete.md
  - "Tutorial: a new utility–fleet game": tutorial.md
  - Notebooks:
      - "Verify a claimed equilibrium": figures/notebooks/verify_a_claimed_equilibrium.md
      - "A day of the paper's game": figures/notebooks/a_day_of_the_paper_game.md
  - Decisions and readings: decisions.md
  - API reference:
      - api/index.md
      - gnep: api/gnep.md
      - "ridecharge: the slot game": api/ridecharge-game.md
      - "ridecharge: the simulation": api/ridecharge-simulation.md
      - "ridecharge: competing operators": api/ridecharge-compete.md
      - ridecharge.analysis: api/analysis.md

markdown_extensions:
  - admonition
  - attr_list
  - footnotes
  - tables
  - toc:
      permalink: true
  # Math is kept as \(...\) / \[...\] by arithmatex and turned into MathML at build
  # time by docs/hooks.py: no script, no CDN.
  - pymdownx.arithmatex:
      generic: true
  - pymdownx.details
  - pymdownx.highlight
  - pymdownx.superfences

hooks:
  - docs/hooks.py

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            heading_level: 2
            members_order: source
            filters: ["!^_"]
            show_signature_annotations: true
            separate_signature: true
