site_name: xytable
site_description: A MuJoCo X-Y positioning table for studying friction and friction compensation on servo axes
docs_dir: docs
site_dir: site
# Where the site is served: its canonical links and sitemap.  The default is `mkdocs serve`'s address; a
# deployment under another host or a sub-path sets XYTABLE_SITE_URL (the pages' own links are relative).
site_url: !ENV [XYTABLE_SITE_URL, "http://127.0.0.1:8000/"]
strict: true
theme:
  name: material
  font: false  # the system's fonts: nothing fetched from Google Fonts, so the site works offline
  features: [navigation.sections, navigation.top, search.highlight, content.code.copy]
validation:  # a broken page or anchor link fails `mkdocs build --strict`
  links: {not_found: warn, anchors: warn, absolute_links: warn, unrecognized_links: warn}
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Reproducing the paper: paper.md
  - Plants and friction laws: plants.md
  - The compensator lab:
      - Compensators, measured: compensators.md
      - Servo loop analysis: loop.md
      - Velocity estimators: estimators.md
  - Identification from logs: identification.md
  - The circular test: circular-test.md
  - The compliant feed drive: compliant.md
  - Scenario files and sweeps: scenarios.md
  - The Gymnasium environment: gymnasium.md
  - Writing your own law: laws.md
  - Videos: videos.md
  - Performance: performance.md
  - The reliability promise: reliability.md
  - Design: design.md
  - Python API: api.md
  - Reference:
      - API reference: reference/api.md
      - Scenario keys: reference/keys.md
      - CLI reference: reference/cli.md
      - Command line, by example: cli.md
      - Scenario file schema: reference/scenario-schema.md
  - Example reports:
      - Circular test sheet: circular/report.md
      - Compare, paper sensors: compare/circle_paper/compare.md
      - Compare, encoder: compare/circle_encoder/compare.md
      - Robustness: robustness/robustness.md
  - Changelog: changelog.md
plugins:
  - search
  - gen-files:  # the CLI reference, from the argparse parsers themselves; the Scenario keys, from KEYS
      scripts: [docs/gen_cli_reference.py]
  - mkdocstrings:
      handlers:
        python:
          options:
            docstring_style: numpy
            extensions: [docs/griffe_roles.py:SphinxRolesAsCode]
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            members_order: source
            merge_init_into_class: true
            show_signature_annotations: true
            separate_signature: true
markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc: {permalink: true}
  - pymdownx.superfences
  - pymdownx.snippets: {base_path: ["."], check_paths: true}
exclude_docs: |
  gen_cli_reference.py
  griffe_roles.py
  estimators/make_figures.py
  *.json
  *.toml
  !scenario.schema.json
  !sweep/feed_sweep.toml
