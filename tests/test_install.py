"""A plain (non-editable) `pip install .` runs the workflow: what the package reads ships inside it."""

import shutil
import sys
from pathlib import Path

import yaml

from visrssi.testing.project import layered_venv, project_copy, run


def plain_install(source: Path, dest: Path) -> Path:
    """A fresh venv with the project at `source` installed non-editable (fast and offline: the
    dependencies and the build backend come from the test's own site-packages)."""
    python = layered_venv(dest)
    run([sys.executable, "-m", "pip", "--python", str(python), "install", "-q", "--no-deps",
         "--no-build-isolation", "--no-index", str(source)], dest)
    return python


def test_a_plain_install_runs_the_workflow(tmp_path):
    root = project_copy(tmp_path / "project")
    # from a copy, so that the build leaves nothing in the checkout
    python = plain_install(root, tmp_path / "venv")
    imported = run([str(python), "-c", "import visrssi; print(visrssi.__file__)"], tmp_path).stdout
    assert Path(imported.strip()).is_relative_to(tmp_path / "venv"), imported
    dry = run([str(python), "-m", "snakemake", "-n", "all"], root)
    assert "twin_session" in dry.stdout and "train" in dry.stdout
    # the checkout's src/ is what an edit changes, so dvc.yaml is the same as with an editable install
    run([str(tmp_path / "venv" / "bin" / "visrssi"), "dvc-sync", "--check"], root)
    # without a source tree the package, its schema and its data all come from the install
    shutil.rmtree(root / "src")
    dry = run([str(python), "-m", "snakemake", "-n", "--forceall", "results/windows/s01.parquet"], root)
    assert "window" in dry.stdout
    run([str(tmp_path / "venv" / "bin" / "visrssi"), "dvc-sync"], root)
    # the code stage then reads the installed package, whose modules the scripts' digests name
    package = yaml.safe_load((root / "dvc.yaml").read_text())["stages"]["code_digests"]["deps"][0]
    assert Path(package).is_relative_to(tmp_path / "venv"), package
    assert str(tmp_path / "venv") in (root / "results/code/dataset_window.md5").read_text()
