"""Shared fixtures. The end-to-end fixtures build the real workflow once on a tiny twin."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
import venv
from dataclasses import dataclass
from pathlib import Path

import pytest

from visrssi.core import config
from visrssi.provenance import dvc_sync

REPO_ROOT = Path(__file__).resolve().parents[1]
PROJECT_CONFIG = REPO_ROOT / "config.yaml"
TINY_CONFIG = REPO_ROOT / "tests" / "configs" / "tiny.yaml"
VENV_BIN = str(Path(sys.executable).parent)


def defaults(cls, **section):
    """A step's settings from the schema's defaults, with `section` overriding keys of its section."""
    return cls.from_config(config.validate({cls.section: section}))


def tool_env() -> dict:
    """The environment a user has after activating the venv: snakemake and dvc on PATH."""
    return {**os.environ, "PATH": VENV_BIN + os.pathsep + os.environ["PATH"]}


def run(command: list[str], cwd: Path, check: bool = True) -> subprocess.CompletedProcess:
    result = subprocess.run(command, cwd=cwd, env=tool_env(), capture_output=True, text=True)
    if check and result.returncode != 0:
        raise AssertionError(f"{' '.join(command)} failed ({result.returncode}):\n"
                             f"{result.stdout[-4000:]}\n{result.stderr[-6000:]}")
    return result


def layered_venv(dest: Path) -> Path:
    """A new venv that sees the test's own site-packages (this checkout's editable install included)
    after its own: what is installed into it comes first, the rest is shared. Returns its python."""
    venv.create(dest)
    python = dest / "bin" / "python"
    purelib = subprocess.run([python, "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"],
                             capture_output=True, text=True, check=True).stdout.strip()
    shared = sysconfig.get_path("purelib")
    Path(purelib, "test-dependencies.pth").write_text(f"import site; site.addsitedir({shared!r})\n")
    return python


def project_copy(dest: Path, config: Path = TINY_CONFIG) -> Path:
    """A fresh git + DVC clone of the working tree with `config` as its config.yaml."""
    listed = subprocess.run(["git", "ls-files", "-co", "--exclude-standard", "-z"], cwd=REPO_ROOT,
                            capture_output=True, text=True, check=True).stdout.split("\0")
    for name in filter(None, listed):
        source = REPO_ROOT / name
        if source.is_file():
            target = dest / name
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source, target)
    shutil.copy(config, dest / "config.yaml")
    git = ["git", "-c", "user.name=test", "-c", "user.email=test@example.invalid"]
    run(["git", "init", "-q"], dest)
    dvc_sync.sync(root=dest)
    run(["git", "add", "-A"], dest)
    run([*git, "commit", "-qm", "tiny twin"], dest)
    return dest


@dataclass
class WorkflowRun:
    root: Path
    result: subprocess.CompletedProcess

    def path(self, relative: str) -> Path:
        return self.root / relative


def built_copy(built: WorkflowRun, dest: Path) -> Path:
    """A copy of a built project (git, DVC cache, Snakemake metadata, mtimes kept) to change freely."""
    shutil.copytree(built.root, dest, symlinks=True)
    return dest


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory) -> WorkflowRun:
    """`snakemake --cores 2 all` on the tiny twin, run once for the whole test session."""
    root = project_copy(tmp_path_factory.mktemp("tiny"))
    result = run(["snakemake", "--cores", "2", "all"], root)
    return WorkflowRun(root=root, result=result)
