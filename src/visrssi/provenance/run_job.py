"""`visrssi run-job`: the command of a DVC stage, which runs exactly that stage's one Snakemake job.

The job comes from Snakemake's plan of it (visrssi.provenance.job_plan), so a stage neither parses
the Snakefile nor builds the DAG, which cost a stage about 2.5 s, more than most of its jobs. It runs
through Snakemake's own parts, in the order of Snakemake's local executor:
- its outputs and log are removed and their folders made (Job.prepare);
- the script runs through snakemake.script.PythonScript, with the preamble Snakemake made for the
  job when it planned it (the `snakemake` object: all of the rule's params, its threads, its log),
  and snakemake.shell sets the BLAS/OpenMP thread variables to the job's threads;
- snakemake.benchmark measures it and writes its benchmark file;
- the outputs are touched (IOFile.touch), and the job's metadata record is written where and as
  Snakemake's persistence writes it, so that after `dvc repro` a `snakemake -n` finds the job up
  to date, and a later change of a param, an input or a code file reruns it under either tool.
Hooks (onstart, onsuccess) do not run: DVC records the stage itself.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import stat
import sys
from pathlib import Path

from visrssi.provenance.job_plan import PlannedJob, planned_job


def run_job(rule: str, outputs: list[str], root: Path = Path(".")) -> None:
    """Run the job of `rule` that makes `outputs`, in the project at `root`, as Snakemake would."""
    root = Path(root).resolve()
    job = planned_job(root, rule, outputs)
    cwd = Path.cwd()
    os.chdir(root)  # the job's paths are relative to the project, as under Snakemake
    try:
        _run(job)
    finally:
        os.chdir(cwd)


def _run(job: PlannedJob) -> None:
    from snakemake.benchmark import BenchmarkRecord, write_benchmark_records
    from snakemake.io import IOFile, directory
    from snakemake.script import PythonScript

    for path in job.outputs + job.log:
        _remove(path)
    for path in job.outputs + job.log + ([job.benchmark] if job.benchmark else []):
        os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    if job.tmpdir:
        os.makedirs(job.tmpdir, exist_ok=True)
    for _, incomplete in job.record_files.values():  # persistence.started()
        _write_record_file(incomplete, {"external_jobid": None})
    bench_record = BenchmarkRecord() if job.benchmark else None
    try:
        source = Path(job.script["path"].get_path_or_uri(secret_free=True)).read_text(encoding="utf-8")
        script = PythonScript(**{**job.script, "source": source, "bench_record": bench_record})
        script.get_preamble = lambda: job.preamble  # Snakemake's own, made when it planned the job
        script.evaluate()
        missing = [path for path in job.outputs if not os.path.exists(path)]
        if missing:
            raise RuntimeError(f"the job did not write {', '.join(missing)}")
    except BaseException:
        for path in job.log:  # as `snakemake --show-failed-logs`
            if os.path.isfile(path):
                print(f"Log of the failed job, {path}:\n{Path(path).read_text()}", file=sys.stderr)
        # as Snakemake's handling of a failed job: no output or record of it stays behind
        for path in job.outputs:
            _remove(path)
        for record, incomplete in job.record_files.values():
            _remove(record)
            _remove(incomplete)
        raise
    if job.benchmark:
        write_benchmark_records([bench_record], job.benchmark, False)
    # DAG.check_and_touch_output: a folder's time is that of its .snakemake_timestamp
    for path in job.outputs + ([job.benchmark] if job.benchmark else []):
        IOFile(directory(path) if path in job.directories else path).touch()
    _record(job)


def _record(job: PlannedJob) -> None:
    """persistence.finished(): each output's record, with the fields Snakemake planned and the times
    and input checksums of this run."""
    checksums = {path: checksum for path in job.inputs
                 if (checksum := _checksum(path, job.max_checksum_file_size)) is not None}
    for output, (record, incomplete) in job.record_files.items():
        values = dict(job.record, starttime=os.path.getmtime(incomplete), input_checksums=checksums,
                      endtime=_mtime(output, output in job.directories))
        _write_record_file(record, values)
        _remove(incomplete)


def _mtime(path: str, is_directory: bool) -> float:
    # as snakemake.io's mtime: a folder's is that of its timestamp file
    return os.stat(os.path.join(path, ".snakemake_timestamp") if is_directory else path).st_mtime


def _checksum(path: str, threshold: int) -> str | None:
    """As snakemake.io's IOFile.checksum: sha256 of a file up to `threshold` bytes, else none."""
    if not os.path.isfile(path) or os.path.getsize(path) > threshold:
        return None
    with open(path, "rb") as file:
        return f"sha256:{hashlib.file_digest(file, 'sha256').hexdigest()}"


def _write_record_file(path: str, values: dict) -> None:
    # as FilePersistence._io_write: JSON, readable and writable by the user and the group
    mode = stat.S_IRUSR | stat.S_IWUSR | stat.S_IRGRP | stat.S_IWGRP
    existed = os.path.exists(path)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as file:
        json.dump(values, file)
    os.chmod(path, stat.S_IMODE(os.stat(path).st_mode) | mode if existed else mode)


def _remove(path: str) -> None:
    if os.path.isdir(path) and not os.path.islink(path):
        shutil.rmtree(path)
    elif os.path.lexists(path):
        os.remove(path)


def register(subparsers) -> None:
    what = "run one job of the workflow as Snakemake would: the command of each dvc.yaml stage"
    parser = subparsers.add_parser("run-job", help=what,
                                   description=what[0].upper() + what[1:] + " (docs/lineage.md).")
    parser.add_argument("rule", help="the Snakemake rule")
    parser.add_argument("outputs", nargs="+", help="the job's output files")
    parser.set_defaults(func=_run_command)


def _run_command(args) -> int:
    try:
        run_job(args.rule, args.outputs, Path.cwd())
    except Exception as error:
        print(f"visrssi run-job: rule {args.rule} failed: {error}", file=sys.stderr)
        return 1
    return 0
