site_name: tiltquad
site_description: Simulation, control and benchmarking of tilt-rotor aerial manipulators
docs_dir: docs
site_dir: site
strict: true
nav:
  - Home: index.md
  - Command line: cli.md
  - Scenarios and Python: scenarios.md
  - The model: model.md
  - Architecture: architecture.md
  - Benchmark: benchmark.md
  - Tuning: tune.md
  - ADRC: adrc.md
  - NMPC: nmpc.md
  - Super-twisting: supertwisting.md
  - Contact: contact.md
  - Learning environments: envs.md
  - MuJoCo: mujoco.md
  - Tests and benchmarks: testing.md
  - API reference:
      - Simulation: api/simulation.md
      - Control: api/control.md
      - Benchmark and tuning: api/benchmark.md
      - Environments: api/envs.md
      - Campaigns: api/campaign.md
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_source: false
            members_order: source
            filters: ["!^_"]
hooks:
  - tools/docs_hooks.py
