site_name: cosim
site_description: Co-simulation of hydraulically actuated machines
docs_dir: docs
exclude_docs: |
  hooks.py
site_dir: site
strict: true
theme:
  name: readthedocs
  # no fonts or scripts from a CDN: the site builds and reads offline
  highlightjs: false
  include_homepage_in_sidebar: true
markdown_extensions:
  - tables
  - toc:
      permalink: true
validation:
  links:
    not_found: warn
    absolute_links: info
    unrecognized_links: info
hooks:
  - docs/hooks.py
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            show_submodules: true
            show_source: false
            docstring_style: null
            members_order: source
            filters: ["!^_"]
            show_root_heading: false
            heading_level: 2
nav:
  - Home: index.md
  - The mission: mission.md
  - Command line: cli.md
  - Status, error bars, watchdog: status.md
  - Fidelities and the reduced boom: fidelity.md
  - Coupling: coupling.md
  - Accuracy: accuracy.md
  - Watchdog thresholds: watchdog.md
  - Vendor FMUs: fmi.md
  - Design studies: studies.md
  - Laser and capture: sensing.md
  - Harvester and stands: harvest.md
  - 3D viewer: viewer.md
  - Scripting: scripting.md
  - Speed: performance.md
  - Testing: testing.md
  - Mutation scores: mutation.md
  - Architecture: architecture.md
  - Input files:
      - Scenario: schema-scenario.md
      - Machine: schema-machine.md
      - Stand: schema-stand.md
      - Hydraulics: schema-hydraulics.md
      - System: schema-system.md
      - Study: schema-study.md
      - Port map: schema-portmap.md
  - API reference:
      - Overview: api.md
      - cosim.kinematics: api/kinematics.md
      - cosim.mechanics: api/mechanics.md
      - cosim.hydraulics: api/hydraulics.md
      - cosim.fmi: api/fmi.md
      - cosim.master: api/master.md
      - cosim.control: api/control.md
      - cosim.sensing: api/sensing.md
      - cosim.mission: api/mission.md
      - cosim.studies: api/studies.md
      - cosim.viewer: api/viewer.md
      - cosim.schema: api/schema.md
      - Top-level modules: api/top.md
  - Changelog: changelog.md
