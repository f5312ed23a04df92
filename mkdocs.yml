site_name: rover-rescue
site_description: Planetary rovers that detect their own entrapment and rescue each other.
repo_url: https://github.com/rover-rescue/rover-rescue
docs_dir: docs
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
nav:
  - Home: index.md
  - Environments:
      - Mission-v0 (PettingZoo): envs/mission.md
      - ApproachGoal-v0 (Gymnasium, HER): envs/approach_goal.md
      - Approach-v0 (Gymnasium): envs/approach.md
  - The detector: detector.md
  - Tutorials:
      - Watch the rescue: tutorials/demo.md
      - Train an approach policy: tutorials/training.md
      - Study a detector on logs: tutorials/detector.md
      - Run and extend the tests: tutorials/tests.md
  - Reference:
      - Configuration: reference/configuration.md
      - Detector API: reference/detector.md
      - Simulation: reference/simulation.md
      - Logs and bags: reference/data.md
      - Training: reference/training.md
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.arithmatex:
      generic: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.snippets:
      # Tutorials include the example scripts themselves, so they cannot drift from the code.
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
            docstring_style: google
            # The docstrings document related parameters together ("v_assumed, w_assumed: ..."),
            # which the Google parser reads as one unknown name.
            docstring_options:
              warn_unknown_params: false
              warn_missing_types: false
            show_source: false
            members_order: source
            show_root_heading: true
            show_signature_annotations: true
            separate_signature: true
            merge_init_into_class: true
            filters: ["!^_"]
extra_javascript:
  - javascripts/mathjax.js
  - https://unpkg.com/mathjax@3/es5/tex-mml-chtml.js
