"""A change to a package module reruns exactly the jobs that ran it, in Snakemake and in DVC alike.

Which jobs ran a module is derived from the DAG (each job's `code` input), never listed by hand;
which jobs ran is read from the benchmark files Snakemake writes for every job.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from visrssi.provenance.code_digests import CODE_STAGE
from visrssi.provenance.dvc_yaml import stage_name
from visrssi.testing.project import (NOTHING_TO_DO, built_copy, changed_by_dvc, dag, dvc_is_clean,
                                     planned_by_snakemake, ran, run, with_downstream)


pytestmark = pytest.mark.e2e


def edit(root: Path, module: str) -> None:
    """What a developer does to a module: change its text (a comment keeps the artifacts the same)."""
    path = root / module
    path.write_text(path.read_text() + "# edited by tests/test_code_changes.py\n")


def ran_module(jobs, module: str) -> set:
    return {j for j in jobs if module in j.inputs}


def stage_names(jobs) -> set[str]:
    return {stage_name(j.rule, {"session": j.session} if j.session else {}) for j in jobs}


@pytest.fixture(scope="module")
def project(tiny_run, tmp_path_factory) -> Path:
    return built_copy(tiny_run, tmp_path_factory.mktemp("code") / "project")


@pytest.mark.parametrize("module, tool", [("src/visrssi/sfm/audit.py", "snakemake"),
                                          ("src/visrssi/report/tables.py", "dvc")])
def test_an_edited_module_reruns_the_jobs_that_ran_it_in_both_tools(project, module, tool):
    jobs = dag(project)
    seeds = ran_module(jobs, module)
    # the check means something: some jobs ran the module, and most did not
    assert seeds and len(seeds) < len(jobs) / 2
    edit(project, module)

    # Snakemake plans every job that ran the module, and their downstream (mtimes). DVC sees the
    # package folder change; once its code stage has rewritten the digests, it names the seeds alone
    # (it compares hashes, and their outputs have not changed yet).
    planned = planned_by_snakemake(project)
    assert stage_names(seeds) <= planned == stage_names(with_downstream(jobs, seeds))
    assert changed_by_dvc(project) == {CODE_STAGE}
    if tool == "dvc":
        run(["dvc", "repro", "--single-item", CODE_STAGE], project)
        assert changed_by_dvc(project) == stage_names(seeds)
    command = ["snakemake", "--cores", "2", "all"] if tool == "snakemake" else ["dvc", "repro"]
    # a comment leaves the outputs the same, so DVC stops at the seeds; Snakemake reruns downstream
    expected = with_downstream(jobs, seeds) if tool == "snakemake" else seeds
    assert ran(project, command) == {j.benchmark for j in expected}
    assert NOTHING_TO_DO in run(["snakemake", "-n", "all"], project).stdout
    assert dvc_is_clean(project)
