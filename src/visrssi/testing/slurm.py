"""The local SLURM cluster (.ci/slurm) and Snakemake's SLURM executor, as the SLURM test and the
many-sessions benchmark use them: the profile's run on this machine's one-node cluster."""

from __future__ import annotations

import subprocess
import sys
import tomllib
from contextlib import contextmanager
from pathlib import Path

import yaml

from visrssi.testing.project import REPO_ROOT, layered_venv, run

CLUSTER = str(REPO_ROOT / ".ci" / "slurm")
# The local cluster's account and partition (.ci/slurm); the profile leaves them to the site.
LOCAL_CLUSTER = ["--default-resources", "slurm_account=visrssi", "slurm_partition=debug",
                 # jobs here take seconds: poll every 5 s instead of the plugin's 40
                 "--slurm-init-seconds-before-status-checks", "5"]


def is_up() -> bool:
    return subprocess.run([CLUSTER, "run", "sinfo", "-h"], capture_output=True).returncode == 0


@contextmanager
def local_cluster():
    """The cluster, installed and started if it is not up, and stopped again if started here."""
    started = not is_up()
    if started:
        run([CLUSTER, "up"], REPO_ROOT)
    try:
        yield
    finally:
        if started:
            run([CLUSTER, "down"], REPO_ROOT)


def slurm_python(dest: Path) -> str:
    """A python whose snakemake has the SLURM executor plugin, pinned as pyproject.toml's extra, in a
    venv of its own layered over this one: installed here, the plugin would ask `scontrol` for the
    cluster's settings on every `snakemake` start."""
    pins = tomllib.loads((REPO_ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"]["slurm"]
    python = layered_venv(dest)
    run([sys.executable, "-m", "pip", "--python", str(python), "install", "-q", *pins], REPO_ROOT)
    return str(python)


def profile_run(python: str, root: Path, targets: list[str],
                options: tuple[str, ...] = ()) -> subprocess.CompletedProcess:
    """`snakemake --profile profiles/slurm` of `targets` in `root` with more `options`, submitted to
    the local cluster."""
    return run([CLUSTER, "run", python, "-m", "snakemake", "--profile", "profiles/slurm", *LOCAL_CLUSTER, *options,
                *targets], root)


def profile_groups() -> dict[str, str]:
    """Each grouped rule's group, from the SLURM profile's `groups` (RULE=GROUP)."""
    listed = yaml.safe_load((REPO_ROOT / "profiles" / "slurm" / "config.yaml").read_text())["groups"]
    return dict(entry.split("=") for entry in listed)


def completed_jobs(root: Path) -> list[str]:
    """The accounting database's completed SLURM jobs of the last two hours that ran in `root`."""
    jobs = run([CLUSTER, "run", "sacct", "-X", "-n", "-P", "-o", "WorkDir,State", "-S", "now-2hours"],
               root).stdout.splitlines()
    return [line for line in jobs if line.startswith(f"{root}|") and line.endswith("|COMPLETED")]
