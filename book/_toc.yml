format: jb-book
root: intro
defaults:
  maxdepth: 1
parts:
- caption: The paper, section by section
  chapters:
  - file: notebooks/00_model
  - file: notebooks/01_wheel_stability
  - file: notebooks/02_hopf_analysis
  - file: notebooks/03_nltva_tuning
  - file: notebooks/04_continuation
  - file: notebooks/05_quasiperiodicity
  - file: notebooks/06_integrity
- caption: Beyond the paper
  chapters:
  - file: notebooks/07_design_sweeps
  - file: notebooks/08_tyre_models
  - file: notebooks/09_robust_design
- caption: The library
  chapters:
  - file: notebooks/10_engines_auto_demos
  - file: notebooks/11_tutorial_own_model
  - file: api/shimmylib/index
    title: "API reference: shimmylib"
    sections:
    - glob: api/shimmylib/**/index
- caption: Checking the paper
  chapters:
  - file: notebooks/reproduction
