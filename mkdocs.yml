# The docs: `mkdocs build --strict` (the tests run it) and `mkdocs serve` to read them locally.
site_name: reacher-agent
site_description: Stable multi-arm controllers for the Unity ML-Agents Reacher, trained with reward profiling
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
validation:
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
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Training and the run folder: training.md
  - Stopping and resuming: resuming.md
  - Unity builds: unity.md
  - The Udacity Reacher: udacity.md
  - The policy in Unity: policy-in-unity.md
  - Environment parameters: environment-parameters.md
  - Reward profiling: reward-profiling.md
  - Sweeps and Ray: sweeps.md
  - Rerun and TensorBoard: watching.md
  - Docker: docker.md
  - Reproducibility and CPUs: reproducibility.md
  - Troubleshooting: troubleshooting.md
  - Configuration reference: reference/configuration.md
  - Benchmarks:
      - Current figures: benchmarks/index.md
      - The stand-in environment: benchmarks/standin.md
      - DDPG and TD3 until solved: benchmarks/until-solved.md
      - The update budget: benchmarks/update-budget.md
      - The networks' size and n-step targets: benchmarks/size-nstep.md
      - The first 30 episodes: benchmarks/first-30.md
      - Other levers against the new default: benchmarks/first-30-levers.md
      - The update: benchmarks/update.md
      - Code paths: benchmarks/code-paths.md
      - Training beside other work: benchmarks/contention.md
      - Pipelining: benchmarks/pipelining.md
      - Unity builds through the protocol: benchmarks/unity-protocol.md
      - Several builds for one learner: benchmarks/num-envs.md
      - Sweeps on Ray: benchmarks/sweeps.md
      - The ONNX export: benchmarks/onnx-export.md
      - Sinks: benchmarks/sinks.md
      - Commands that answer at once: benchmarks/startup.md
      - The test suite: benchmarks/test-suite.md
      - Docker image: benchmarks/docker.md
      - "Profiling: variants and schedules": benchmarks/profiling-variants.md
      - "Profiling: whole runs": benchmarks/profiling-runs.md
      - "Profiling: the full restore": benchmarks/profiling-restore.md
      - Robustness to the goal speed: benchmarks/robustness.md
      - The model a run deploys: benchmarks/final-round.md
  - Contributing:
      - Architecture: contributing/architecture.md
