"""Each job of the workflow as Snakemake planned it, kept so that a DVC stage runs its job without
parsing the Snakefile and building the DAG again (visrssi.provenance.run_job).

Written from Snakemake's own DAG whenever it is built for DVC (`visrssi dvc-sync`, which every
`snakemake` run does first): per job, the arguments Snakemake's script runner gets for it (the
plain input, output and log paths, the params, wildcards, threads and resources, the config, the
script), pickled as Snakemake pickles them into a script's preamble; and the metadata record that
Snakemake's persistence computes for the job (its inputs, log, params, code, software stack), with
the record's file names in `.snakemake/`. Snakemake stays the one source of the DAG: this is a
cache of its plan, under `.snakemake/visrssi/jobs/`, never edited or committed.

A plan holds while what it was made from is unchanged: the project's folder (the script's paths in
its preamble are absolute, as Snakemake writes them), the Snakefile and its includes, the config
file, the visrssi package's files, the CPU count (it caps threads), Snakemake's version, and for
recorded sessions their folders (the Snakefile looks into them). `planned_job`
stats those files, and plans again when one changed.
"""

from __future__ import annotations

import hashlib
import json
import os
import pickle
from dataclasses import dataclass, field
from pathlib import Path

PLAN_DIR = Path(".snakemake") / "visrssi" / "jobs"
PACKAGE = Path(__file__).resolve().parents[1]
SOURCES = "sources.json"


@dataclass
class PlannedJob:
    """What running one job needs, as Snakemake planned it: `script` holds the arguments of
    snakemake.script.PythonScript but the source text and the benchmark record, both made at run
    time, and `preamble` what it puts before the source."""

    rule: str
    outputs: list[str]
    directories: list[str]
    log: list[str]
    benchmark: str | None
    tmpdir: str | None
    script: dict
    preamble: str
    # the persistence's metadata record but its times and input checksums, which the run sets
    record: dict
    # per output: its metadata record file and its incomplete marker, relative to the project
    record_files: dict[str, tuple[str, str]]
    inputs: list[str] = field(default_factory=list)
    max_checksum_file_size: int = 0


def job_file(rule: str, outputs: list[str]) -> str:
    """The plan's file of a job, named by its rule and its outputs in any order."""
    return f"{rule}-{hashlib.md5(chr(10).join(sorted(outputs)).encode()).hexdigest()[:16]}.pickle"


def planned_job(root: Path, rule: str, outputs: list[str]) -> PlannedJob:
    """The job of `rule` that makes `outputs`, from the plan; planned again if the plan is stale."""
    path = root / PLAN_DIR / job_file(rule, outputs)
    if not _plan_holds(root) or not path.is_file():
        write_plan_of(root)
    if not path.is_file():
        raise ValueError(f"the workflow has no job of rule {rule} with outputs {' '.join(outputs)}; "
                         "run `visrssi dvc-sync` to bring dvc.yaml in step with the Snakefile")
    return pickle.loads(path.read_bytes())


def write_plan_of(root: Path) -> None:
    from visrssi.provenance.dag import loaded_workflow

    with loaded_workflow(root) as workflow:
        write_plan(workflow, root)


def write_plan(workflow, root: Path) -> None:
    """Write every job of the workflow's built DAG, then what the plan was made from."""
    from snakemake import __version__
    from snakemake.io import is_flagged
    from snakemake.persistence import RECORD_FORMAT_VERSION, MetadataRecord
    from snakemake.script import PythonScript
    from snakemake.settings.types import ExecutionSettings
    from snakemake.sourcecache import LocalSourceFile, infer_source_file
    from snakemake.utils import format as snakemake_format

    root = Path(root).resolve()
    folder = root / PLAN_DIR
    folder.mkdir(parents=True, exist_ok=True)
    persistence = workflow.persistence
    cleanup_scripts = ExecutionSettings().cleanup_scripts  # run-job runs with Snakemake's defaults
    written = set()
    for job in workflow.dag.jobs:
        if job.rule.script is None:  # `all`: a target, no job to run
            continue
        # as snakemake.script.get_source names the script: its path formatted with the job's values
        source = infer_source_file(snakemake_format(job.rule.script, wildcards=job.wildcards,
                                                    params=job.params), infer_source_file(job.rule.basedir))
        script = dict(path=source, cache_path=None, source=None, basedir=job.rule.basedir,
                      input_=job.input._plainstrings(), output=job.output._plainstrings(), params=job.params,
                      wildcards=job.wildcards, threads=job.threads, resources=job.resources,
                      log=job.log._plainstrings(), config=workflow.config, rulename=job.rule.name,
                      # no software deployment, as under a plain `snakemake`: the venv's Python
                      conda_env=None, conda_base_path=None, container_img=None,
                      singularity_args=workflow.deployment_settings.apptainer_args,
                      env_modules=None, bench_record=None, jobid=job.jobid,
                      bench_iteration=0 if job.benchmark else None, cleanup_scripts=cleanup_scripts,
                      shadow_dir=None, is_local=isinstance(source, LocalSourceFile),
                      runtime_paths=workflow.runtime_paths)
        # The preamble pickles the script's `snakemake` object, whose making imports pandas, numpy
        # and polars to look at the params (over a second): made here, once per plan.
        preamble = PythonScript(**script).get_preamble()
        # the fields Snakemake's persistence.finished() writes, computed by its own methods
        record = MetadataRecord(
            rule=job.rule.name, code=persistence._code(job.rule), input=persistence._input(job),
            log=persistence._log(job), params=persistence._params(job), shellcmd=job.shellcmd,
            conda_env=persistence._conda_env(job), software_stack_hash=persistence._software_stack_hash(job),
            container_img_url=job.container_img_url, job_hash=hash(job), incomplete=False,
            record_format_version=RECORD_FORMAT_VERSION)
        record_files = {}
        for output in job.output:
            key = persistence._get_key(output)
            record_files[str(output)] = tuple(
                os.path.relpath(persistence._record_path(folder_of, key), root)
                for folder_of in (persistence._metadata_path, persistence._incomplete_path))
        outputs = [str(f) for f in job.output]
        planned = PlannedJob(
            rule=job.rule.name, outputs=outputs,
            directories=[str(f) for f in job.output if is_flagged(f, "directory")],
            log=[str(f) for f in job.log], benchmark=str(job.benchmark) if job.benchmark else None,
            tmpdir=job.resources.get("tmpdir"), script=script, preamble=preamble,
            record=json.loads(json.dumps(dict(record.items()))), record_files=record_files,
            inputs=[str(f) for f in job.input], max_checksum_file_size=persistence.max_checksum_file_size)
        name = job_file(job.rule.name, outputs)
        _write_atomically(folder / name, pickle.dumps(planned, protocol=pickle.HIGHEST_PROTOCOL))
        written.add(name)
    for stale in folder.glob("*.pickle"):
        if stale.name not in written:
            stale.unlink()
    sources = {"root": str(root), "snakemake": __version__, "cpus": _cpus(),
               "files": {str(p): _signature(p) for p in _plan_sources(workflow, root)}}
    _write_atomically(folder / SOURCES, json.dumps(sources, indent=1).encode())


def _plan_sources(workflow, root: Path) -> list[Path]:
    """The files and folders the plan was made from (see the module's docstring)."""
    files = [Path(f.get_path_or_uri(secret_free=True)) for f in workflow.included]
    files += [root / f for f in workflow.configfiles]
    # the package: its settings classes pick each job's params, its schema their defaults
    files += sorted(p for p in PACKAGE.rglob("*") if p.is_file() and "__pycache__" not in p.parts)
    if workflow.config.get("source") == "recorded":
        # a session's folder lists its trajectory file; its images folder whether it has images
        sessions = root / workflow.config["raw_dir"] / "sessions"
        files += [sessions] + sorted(p for p in sessions.glob("*") if p.is_dir())
        files += sorted(p for p in sessions.glob("*/*") if p.is_dir())
    return files


def _plan_holds(root: Path) -> bool:
    try:
        sources = json.loads((root / PLAN_DIR / SOURCES).read_text())
    except (OSError, ValueError):
        return False
    from snakemake import __version__

    return (sources["root"] == str(root) and sources["snakemake"] == __version__
            and sources["cpus"] == _cpus()
            and all(_signature(Path(p)) == signature for p, signature in sources["files"].items()))


def _cpus() -> int:
    from snakemake.utils import available_cpu_count  # what `--cores all` gives

    return available_cpu_count()


def _signature(path: Path) -> list[int] | None:
    try:
        stat = path.stat()
    except FileNotFoundError:
        return None
    return [stat.st_mtime_ns, stat.st_size]


def _write_atomically(path: Path, data: bytes) -> None:
    # a stage that reads the plan while `snakemake` rewrites it sees the old file or the new one
    temporary = path.with_name(f".{path.name}.{os.getpid()}")
    temporary.write_bytes(data)
    temporary.replace(path)
