site_name: pushmpc
site_description: LTV-MPC for nonprehensile pushing with a nonholonomic mobile robot
docs_dir: docs
site_dir: site
strict: true
exclude_docs: |
  hooks/

theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.details
hooks:
  - docs/hooks/scenario_reference.py
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: null
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            filters: ["!^_"]
            show_submodules: false
            heading_level: 2
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
nav:
  - Home: index.md
  - Using pushmpc:
      - Command line: cli.md
      - Scenario files: scenarios.md
      - Scenario reference: scenario-reference.md
      - Goal-directed pushing: planner.md
      - Uncertainty, sensing and faults: uncertainty.md
      - Sweeps: sweeps.md
      - Reproducing the paper: reproduce.md
      - ROS, MCAP and Gymnasium: ros-mcap-gym.md
  - How it works:
      - The mathematics: mathematics.md
      - The plants: plants.md
      - Layout: layout.md
  - Python API:
      - Overview: api.md
      - Reference:
          - reference/index.md
          - pushmpc: reference/pushmpc.md
          - pushmpc.interfaces: reference/interfaces.md
          - pushmpc.model: reference/model.md
          - pushmpc.reference: reference/reference.md
          - pushmpc.control: reference/control.md
          - pushmpc.plants: reference/plants.md
          - pushmpc.planning: reference/planning.md
          - pushmpc.task: reference/task.md
          - pushmpc.scenario: reference/scenario.md
          - pushmpc.simulation: reference/simulation.md
          - pushmpc.uncertainty: reference/uncertainty.md
          - pushmpc.sweep: reference/sweep.md
          - pushmpc.envs: reference/envs.md
          - pushmpc.io_mcap: reference/io_mcap.md
          - pushmpc.outfolder: reference/outfolder.md
  - Tests: tests.md
  - Benchmarks: benchmarks.md
