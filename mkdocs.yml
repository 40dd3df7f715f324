site_name: Tri-copter autopilot simulator
site_description: >-
  A simulated tri-copter flight controller (PID, IBSM and SE(3), PSO-tuned) speaking
  MAVLink 2, with a terminal ground station, offline campaigns and the paper's study.
docs_dir: docs
theme:
  name: material
  features:
    - navigation.sections
    - navigation.indexes
    - navigation.top
    - content.code.copy
    - search.suggest
markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.snippets:
      # README sections and missions/README.md are included, not copied: one place each.
      base_path: !relative $config_dir
      check_paths: true
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
  not_found: warn
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: sphinx
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            heading_level: 2
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - The vehicle:
      - vehicle/index.md
      - "Running it: endpoints, parameters, first start": running.md
      - "The link: peers, signing, clocks": link.md
      - Modes and arming: vehicle/modes.md
      - Messages: vehicle/messages.md
      - Commands and mission items: vehicle/commands.md
      - Parameters: vehicle/parameters.md
      - Failsafes: vehicle/failsafes.md
      - Geofence and rally points: vehicle/fence-rally.md
      - A fleet: vehicle/fleet.md
  - The ground station: gcs.md
  - Mission, fleet and campaign files: formats.md
  - Controllers and tuning: tuning.md
  - Sensors and the estimator: sensing.md
  - Campaigns: campaigns.md
  - Reliability and security: reliability.md
  - The paper and its errata:
      - The study: paper.md
      - Design notes and errata: design.md
  - Architecture: architecture.md
  - Performance: performance.md
  - Development: development.md
  - API reference:
      - The plant (sim): api/sim.md
      - Control laws and the mixer: api/control.md
      - The closed loop: api/flight.md
