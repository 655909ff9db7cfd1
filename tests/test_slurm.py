"""A radio-only tiny twin through `snakemake --profile profiles/slurm` on a real SLURM cluster (.ci/slurm).

Behind the `slurm` marker, because it starts daemons as root: `python -m pytest -m slurm`.
The fixture installs and starts the cluster if it is not up, and stops it again if it started it.
The executor plugin goes into a venv of its own, layered over the test's: installed in the main
venv, it would ask `scontrol` for the cluster's settings on every `snakemake` start.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
import yaml

from visrssi.testing.project import RADIO_CONFIG, REPO_ROOT, layered_venv, project_copy, run


pytestmark = pytest.mark.slurm
CLUSTER = str(REPO_ROOT / ".ci" / "slurm")
# The local cluster's account and partition (.ci/slurm); the profile leaves them to the site.
LOCAL_CLUSTER = ["--default-resources", "slurm_account=visrssi", "slurm_partition=debug",
                 # jobs here take seconds: poll every 5 s instead of the plugin's 40
                 "--slurm-init-seconds-before-status-checks", "5"]
# Files whose content is when and how long a job ran, not what it made: logs, benchmarks, and the
# models' timing.json (their fit and scoring seconds). Reports such as map.json carry a `seconds`
# key beside their content, which is compared without it.
NOT_ARTIFACTS = ("results/logs", "results/benchmarks")
TIMINGS = "timing.json"


def without_seconds(node):
    if isinstance(node, dict):
        return {k: without_seconds(v) for k, v in node.items() if "seconds" not in k}
    if isinstance(node, list):
        return [without_seconds(v) for v in node]
    return node


def same_artifact(a: Path, b: Path) -> bool:
    if a.read_bytes() == b.read_bytes():
        return True
    return a.suffix == ".json" and \
        without_seconds(json.loads(a.read_text())) == without_seconds(json.loads(b.read_text()))


def is_up() -> bool:
    probe = subprocess.run([CLUSTER, "run", "sinfo", "-h"], capture_output=True)
    return probe.returncode == 0


@pytest.fixture(scope="module")
def cluster():
    started = not is_up()
    if started:
        run([CLUSTER, "up"], REPO_ROOT)
    yield
    if started:
        run([CLUSTER, "down"], REPO_ROOT)


@pytest.fixture(scope="module")
def slurm_python(tmp_path_factory) -> str:
    """A python whose snakemake has the SLURM executor plugin, pinned as pyproject.toml's extra."""
    pins = tomllib.loads((REPO_ROOT / "pyproject.toml").read_text())["project"][
        "optional-dependencies"]["slurm"]
    python = layered_venv(tmp_path_factory.mktemp("slurm") / "venv")
    run([sys.executable, "-m", "pip", "--python", str(python), "install", "-q", *pins], REPO_ROOT)
    return str(python)


def profile_groups() -> dict[str, str]:
    """Each grouped rule's group, from the SLURM profile's `groups` (RULE=GROUP)."""
    listed = yaml.safe_load((REPO_ROOT / "profiles" / "slurm" / "config.yaml").read_text())["groups"]
    return dict(entry.split("=") for entry in listed)


def artifacts(root: Path) -> list[str]:
    return sorted(str(p.relative_to(root)) for top in ("data", "results") for p in (root / top).rglob("*")
                  if p.is_file() and p.name != TIMINGS
                  and not str(p.relative_to(root)).startswith(NOT_ARTIFACTS))


# The smallest build that shows what the profile must do: every per-session rule of a radio-only
# tiny twin (tests/configs/radio.yaml) and a network's training, whose bytes depend on the threads
# and BLAS settings a job is given, submitted to the cluster and compared with the same targets run
# locally. SfM's rules are Snakemake rules like these; their bytes on one and two threads are checked
# in tests/test_sfm_workflow.py.
TARGETS = ["results/filled/s01.parquet", "results/filled/s02.parquet", "results/models/mlp/metrics.json"]


def test_the_slurm_profile_builds_the_same_bytes_as_a_local_run(cluster, slurm_python, tmp_path):
    local = project_copy(tmp_path / "local", RADIO_CONFIG)
    run(["snakemake", "--cores", "2", *TARGETS], local)
    root = project_copy(tmp_path / "project", RADIO_CONFIG)
    run([CLUSTER, "run", slurm_python, "-m", "snakemake", "--profile", "profiles/slurm", *LOCAL_CLUSTER,
         *TARGETS], root)
    # every job went through sbatch, a session's grouped jobs as one submission per group: the
    # accounting database saw one completed SLURM job per group of a session and per other job
    jobs = run([CLUSTER, "run", "sacct", "-X", "-n", "-P", "-o", "WorkDir,State", "-S", "now-2hours"],
               root).stdout.splitlines()
    done = [line for line in jobs if line.startswith(f"{root}|") and line.endswith("|COMPLETED")]
    groups = profile_groups()
    ran = [(p.parent.name, p.stem) for p in (root / "results" / "benchmarks").rglob("*.tsv")]
    grouped = {(groups[rule], session) for rule, session in ran if rule in groups}
    assert len(grouped) == 2 * 2  # two groups in each of the two sessions
    assert len(done) == len(grouped) + sum(rule not in groups for rule, _ in ran)

    built, expected = artifacts(root), artifacts(local)
    assert built == expected and len(built) > 20
    differ = [name for name in built if not same_artifact(root / name, local / name)]
    assert not differ, differ
    assert "Nothing to be done" in run(["snakemake", "-n", *TARGETS], root).stdout
