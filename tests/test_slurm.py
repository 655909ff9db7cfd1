"""A radio-only tiny twin through `snakemake --profile profiles/slurm` on a real SLURM cluster (.ci/slurm).

Behind the `slurm` marker, because it starts daemons as root: `python -m pytest -m slurm`.
The fixture installs and starts the cluster if it is not up, and stops it again if it started it.
The executor plugin goes into a venv of its own, layered over the test's: installed in the main
venv, it would ask `scontrol` for the cluster's settings on every `snakemake` start.
"""

from __future__ import annotations

import pytest

from visrssi.testing.project import RADIO_CONFIG, artifacts, differing_artifacts, project_copy, run
from visrssi.testing.slurm import completed_jobs, job_steps, local_cluster, profile_groups, profile_run, slurm_python


pytestmark = pytest.mark.slurm


@pytest.fixture(scope="module")
def cluster():
    with local_cluster():
        yield


@pytest.fixture(scope="module")
def python_with_plugin(tmp_path_factory) -> str:
    return slurm_python(tmp_path_factory.mktemp("slurm") / "venv")


# The smallest build that shows what the profile must do: every per-session rule of a radio-only
# tiny twin (tests/configs/radio.yaml) and a network's training, whose bytes depend on the threads
# and BLAS settings a job is given, submitted to the cluster and compared with the same targets run
# locally. SfM's rules are Snakemake rules like these; their bytes on one and two threads are checked
# in tests/test_sfm_workflow.py.
SESSIONS = ["s01", "s02"]
TARGETS = [*(f"results/filled/{s}.parquet" for s in SESSIONS), "results/models/mlp/metrics.json"]


def test_the_slurm_profile_builds_the_same_bytes_as_a_local_run(cluster, python_with_plugin, tmp_path):
    local = project_copy(tmp_path / "local", RADIO_CONFIG)
    run(["snakemake", "--cores", "2", *TARGETS], local)
    root = project_copy(tmp_path / "project", RADIO_CONFIG)
    profile_run(python_with_plugin, root, TARGETS)
    # every job went through sbatch, grouped jobs as one submission per group: the accounting
    # database saw one completed SLURM job per group of a session, per cross-session group and per
    # other job (a job's benchmark file is named by its session, or by its rule when it has none)
    done = completed_jobs(root)
    groups = profile_groups()
    ran = [(p.parent.name, p.stem) for p in (root / "results" / "benchmarks").rglob("*.tsv")]
    grouped = {(groups[rule], name if name in SESSIONS else None) for rule, name in ran if rule in groups}
    assert len([group for group, session in grouped if session]) == 2 * 2  # two groups in each session
    assert (groups["split"], None) in grouped  # the dataset's group, once for the site
    assert len(done) == len(grouped) + sum(rule not in groups for rule, _ in ran)
    # and each submission's own Snakemake ran its jobs: no job step (`srun`) for a job
    steps = job_steps(root)
    assert "batch" in steps and not [step for step in steps if step not in ("batch", "extern")], steps

    assert len(artifacts(root)) > 20
    differ = differing_artifacts(root, local)
    assert not differ, differ
    assert "Nothing to be done" in run(["snakemake", "-n", *TARGETS], root).stdout
