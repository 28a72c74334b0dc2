site_name: rescue_des
site_description: Fast, reproducible discrete-event simulator of earthquake response (RoboCup Rescue-like) with learning police
docs_dir: docs
# table fragments that bench/make_docs.py writes; pages include them (pymdownx.snippets)
exclude_docs: |
  generated/
# `mkdocs build --strict` runs in CI (.ci/run): a broken link or anchor, a page left out of the
# nav, a missing snippet or a docstring griffe cannot parse fails the build
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

theme:
  name: material
  palette:
    - media: "(prefers-color-scheme: light)"
      scheme: default
      toggle:
        icon: material/brightness-7
        name: Switch to dark mode
    - media: "(prefers-color-scheme: dark)"
      scheme: slate
      toggle:
        icon: material/brightness-4
        name: Switch to light mode
  features:
    - navigation.sections
    - content.code.copy
    - search.highlight
    - search.suggest

plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            filters: ["!^_"]

markdown_extensions:
  - admonition
  - tables
  - attr_list
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Command line: cli.md
  - Scenario files: scenarios.md
  - Scenario reference: scenario-reference.md
  - The model: model.md
  - Calibration: calibration.md
  - Recordings: recordings.md
  - MCAP reference: mcap-reference.md
  - Learning police: learning-police.md
  - Reinforcement learning: rl.md
  - Performance: performance.md
  - Architecture: architecture.md
  - Findings:
      - findings/index.md
      - findings/landscape.md
      - findings/papers.md
      - findings/calibration-probes.md
      - findings/speed-history.md
  - API reference:
      - api/index.md
      - api/run.md
      - api/scenario.md
      - api/city.md
      - api/hazards.md
      - api/police.md
      - api/rl.md
      - api/analysis.md
      - api/record.md
      - api/errors.md
  - Changelog: changelog.md
