# The documentation site: `pip install -e ".[docs]"`, then `mkdocs serve` (or `mkdocs build --strict`,
# which tests/docs/test_docs_site.py runs so that a broken link or a stale API name fails the tests).
site_name: marl-envs
site_description: Multi-robot reinforcement learning tasks (PettingZoo on pymunk) and the learners that solved them.
docs_dir: docs
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            heading_level: 2
            members_order: source
            filters: ["!^_"]
            merge_init_into_class: true
            show_signature_annotations: true
            separate_signature: true

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

nav:
  - Home: index.md
  - Envs:
      - reach_circle: envs/reach_circle.md
      - free_kick: envs/free_kick.md
      - matrix_game: envs/matrix_game.md
  - Learners:
      - GraWoLF: agents/grawolf.md
      - DDPG IL/JAL: agents/ddpg.md
      - SAC IL/JAL: agents/sac.md
      - Scripted players: agents/scripted.md
      - Loading trained policies: agents/loading.md
  - Training: training.md
  - Logging: logging.md
  - Sweeps: sweeps.md
  - Results:
      - GraWoLF on the circle task: results/grawolf.md
      - DDPG on the free kick: results/ddpg.md
      - Learning the free kick on a budget: results/ddpg_efficient.md
  - Benchmarks: benchmarks.md
  - API reference:
      - Envs: api/envs.md
      - Learner protocol: api/learners.md
      - Trainer: api/trainer.md
      - Run configs: api/config.md
      - Loading policies: api/load.md
