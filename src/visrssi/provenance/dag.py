"""The Snakemake DAG as plain data: every job's rule, wildcards, files, params and script.

It is built through Snakemake's API without running anything, for `visrssi dvc-sync` (which turns
each job into a DVC stage) and for the tests that derive from the DAG which jobs a change reruns.
"""

from __future__ import annotations

import os
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

from visrssi.provenance.code_deps import CODE_INPUT


@dataclass
class Job:
    """One Snakemake job, as plain data."""

    rule: str
    wildcards: dict[str, str]
    inputs: list[str]
    outputs: list[str]
    directories: set[str]
    params: list[str]
    script: str | None
    # the package modules its script runs (visrssi.provenance.code_deps), apart from its data inputs
    code: list[str] = field(default_factory=list)
    # what Snakemake writes beside the outputs: the job's log and benchmark files
    records: list[str] = field(default_factory=list)


@contextmanager
def loaded_workflow(workdir: Path, configfiles: list[Path] | None = None,
                    config: dict | None = None, targets: tuple[str, ...] = ("all",)):
    """The Snakemake workflow object with its DAG for `targets` built, without running anything."""
    from snakemake.api import SnakemakeApi
    from snakemake.settings.enums import Quietness
    from snakemake.settings.types import (ConfigSettings, DAGSettings, OutputSettings,
                                          ResourceSettings)
    from snakemake.utils import available_cpu_count

    workdir = Path(workdir).resolve()
    settings = ConfigSettings(configfiles=[Path(f).resolve() for f in (configfiles or [])],
                              config=config or {})
    cwd = Path.cwd()
    try:
        with SnakemakeApi(OutputSettings(quiet={Quietness.ALL})) as api:
            # the cores of `--cores all`, which cap each job's threads as in a real run
            workflow_api = api.workflow(resource_settings=ResourceSettings(cores=available_cpu_count()),
                                        config_settings=settings,
                                        snakefile=workdir / "Snakefile", workdir=workdir)
            workflow_api.dag(DAGSettings(targets=set(targets), forceall=True))
            workflow = workflow_api._workflow
            workflow._prepare_dag(forceall=True, ignore_incomplete=True, lock_warn_only=True)
            workflow._build_dag()
            yield workflow
    finally:
        os.chdir(cwd)


def snakemake_jobs(workdir: Path, configfiles: list[Path] | None = None,
                   config: dict | None = None, targets: tuple[str, ...] = ("all",)) -> list[Job]:
    """Every job in the DAG for `targets`, built without running anything."""
    workdir = Path(workdir).resolve()
    with loaded_workflow(workdir, configfiles, config, targets) as workflow:
        return jobs_of(workflow, workdir, targets)


def jobs_of(workflow, workdir: Path, targets: tuple[str, ...] = ("all",)) -> list[Job]:
    """The jobs of a loaded workflow's DAG (loaded_workflow) but the targets."""
    from snakemake.io import is_flagged

    jobs = []
    for job in workflow.dag.jobs:
        if job.rule.name in targets:
            continue
        script = job.rule.script
        if script is not None:
            script = os.path.relpath(
                Path(job.rule.basedir.get_path_or_uri(secret_free=True)) / script, workdir)
        settings_param = dict(job.params.items()).get("settings", {})
        code = [str(f) for f in getattr(job.input, CODE_INPUT, [])]
        jobs.append(Job(
            rule=job.rule.name,
            wildcards=dict(job.wildcards_dict),
            inputs=sorted(set(map(str, job.input)) - set(code)),
            outputs=[str(f) for f in job.output],
            directories={str(f) for f in job.output if is_flagged(f, "directory")},
            params=sorted(settings_param),
            script=script,
            code=code,
            records=[str(f) for f in job.log] + ([str(job.benchmark)] if job.benchmark else []),
        ))
    return sorted(jobs, key=lambda j: (j.rule, sorted(j.wildcards.items())))
