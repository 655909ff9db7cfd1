# Mirrors the pins in pyproject.toml, for `snakemake --use-conda`. The default set-up in README.md
# uses a plain virtual environment instead; both install the same versions.
channels:
  - conda-forge
  - nodefaults
dependencies:
  - python=3.11
  - pip
  - pip:
      - snakemake==9.27.1
      - pycolmap==4.2.1
      - dvc==3.67.1
      - torch==2.13.0
      - -e ../..  # the visrssi package itself, relative to this file
