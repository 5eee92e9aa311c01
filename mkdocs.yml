# The documentation site: `pip install -e '.[docs]' && mkdocs build --strict`
# (docs/index.md, "About these docs"). The env pages are generated at build time by the
# hook scripts/gen_env_pages.py; the animations are kept in docs/assets/envs/
# (scripts/render_env_gifs.py).
site_name: iarc-gym
site_description: Gymnasium and PettingZoo environments for IARC Mission 7 UAV herding
docs_dir: docs
site_dir: site
strict: true
# the animations' captions: read by the env pages' generator, not published
exclude_docs: |
  assets/envs/*.txt

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight
  palette:
    - scheme: default
      primary: green

hooks:
  - scripts/gen_env_pages.py

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            # the docstrings' few reStructuredText forms as markdown
            extensions:
              - scripts/griffe_rst.py:RstToMarkdown
            docstring_style: google
            # the project's docstrings document related parameters together ("x, y: ...")
            # and leave types to the signatures
            docstring_options:
              warn_missing_types: false
              warn_unknown_params: false
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            heading_level: 2
            merge_init_into_class: true
            show_signature_annotations: false
            separate_signature: true

# every warning fails the build under --strict: a page missing from nav or a nav entry
# without a page, a link to a missing page or anchor
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
  nav:
    omitted_files: warn
    not_found: warn
    absolute_links: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn

markdown_extensions:
  - tables
  - admonition
  - attr_list
  - md_in_html
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.details
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true

nav:
  - Home: index.md
  - Environments: envs/index.md
  - Tutorials:
      - tutorials/index.md
      - First run: tutorials/first_run.md
      - Training with SB3 and RL Zoo: tutorials/training.md
      - The benchmark: tutorials/benchmark.md
      - A Mission 7b league: tutorials/league.md
      - The simulated MAVLink vehicle: tutorials/mavlink.md
      - Writing a new task: new_task.md
      - Scaling on a Ray cluster: tutorials/ray_cluster.md
  - Guides:
      - Architecture: architecture.md
      - Rules: rules.md
      - Rewards: rewards.md
      - Rendering and legend: rendering.md
      - Guidance laws: guidance.md
      - The herding planner: planning.md
      - Perception: perception.md
      - The X8 model: x8.md
      - Training: training.md
      - The ladder: ladder.md
      - Benchmarking: benchmark.md
      - Scaling: scaling.md
      - MAVLink: mavlink.md
      - Ecosystem: ecosystem.md
  - API reference:
      - iarc_gym.rules: api/rules.md
      - iarc_gym.layout: api/layout.md
      - Env faces: api/faces.md
      - Envs: api/envs.md
      - iarc_gym.agents: api/agents.md
      - iarc_gym.guidance: api/guidance.md
      - iarc_gym.planning: api/planning.md
      - iarc_gym.evaluation: api/evaluation.md
  - Contributing to the docs: contributing-docs.md
