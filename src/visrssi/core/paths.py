"""Where the files the package reads live.

The package's own data (the config schema, the twin's worlds, the collector's schema) is package
data, found beside the code, so a plain `pip install .` works as an editable one does. The project's
files (config.yaml, the Snakefile, dvc.yaml) are the working directory's, as for snakemake, dvc and git.
"""

from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parents[1]
CONFIG_SCHEMA = PACKAGE_DIR / "config.schema.yaml"
DEFAULT_CONFIG = Path("config.yaml")
