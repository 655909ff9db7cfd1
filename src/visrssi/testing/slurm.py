"""The local SLURM cluster (.ci/slurm) and Snakemake's SLURM executor, as the SLURM test and the
many-sessions benchmark use them: the profile's run on this machine's one-node cluster."""

from __future__ import annotations

import subprocess
import sys
from contextlib import contextmanager
from pathlib import Path

import yaml

from visrssi.testing.project import REPO_ROOT, layered_venv, run

CLUSTER = str(REPO_ROOT / ".ci" / "slurm")
# The profile's executor: Snakemake's SLURM plugin, with a submission's jobs run side by side inside it
EXECUTOR = REPO_ROOT / "profiles" / "slurm" / "executor"
# The local cluster's account and partition (.ci/slurm); the profile leaves them to the site.
LOCAL_CLUSTER = ["--default-resources", "slurm_account=visrssi", "slurm_partition=debug",
                 # jobs here take seconds: poll 2 s after a job ends and then every 5 s at most,
                 # instead of the plugin's 40 s growing by 10 s to 180 s
                 "--slurm-groups-init-seconds-before-status-checks", "2",
                 "--slurm-groups-max-seconds-between-status-checks", "5"]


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
    """A python whose snakemake has the profile's executor (and the SLURM plugin it pins), in a venv of
    its own layered over this one: installed here, the plugin would ask `scontrol` for the cluster's
    settings on every `snakemake` start."""
    python = layered_venv(dest)
    run([sys.executable, "-m", "pip", "--python", str(python), "install", "-q", str(EXECUTOR)], REPO_ROOT)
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


def job_steps(root: Path) -> list[str]:
    """The steps of the last two hours' SLURM jobs that ran in `root`, by name: `batch` (the
    submission's script), `extern`, and one numbered step per `srun`."""
    ids = {line.split("|")[0] for line in run([CLUSTER, "run", "sacct", "-X", "-n", "-P", "-o", "JobID,WorkDir",
                                               "-S", "now-2hours"], root).stdout.splitlines()
           if line.endswith(f"|{root}")}
    steps = run([CLUSTER, "run", "sacct", "-n", "-P", "-o", "JobID", "-S", "now-2hours"], root).stdout.split()
    return [step.partition(".")[2] for step in steps if "." in step and step.partition(".")[0] in ids]
