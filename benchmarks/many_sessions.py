"""Many sessions: what planning, the no-op, a DVC stage and the bookkeeping cost as the site grows.

    .venv/bin/python benchmarks/many_sessions.py [--sessions 7 30 99] [--build 7] [--status-sessions 99]
        [--slurm-sessions 20] [--repeats 3] [--workdir DIR]

On the radio-only twin (tests/configs/radio.yaml: the subject is the workflow's bookkeeping, not SfM),
for each session count:
- plan: `snakemake -n all` of the unbuilt project, which plans every job;
- no-op: `snakemake -n all` of the built project, against Snakemake's own floor, the no-op of a
  one-rule workflow, timed in the same rounds;
- the size of the generated dvc.yaml, and of dvc.lock once built.
The --build count is built for real, twice from nothing: by `snakemake --cores 2 all` and by
`dvc repro`, whose artifacts must come out identical (byte for byte; a JSON report but for its
`seconds`) and after which both tools must be clean;
one forced DVC stage is timed against its job's own seconds (its benchmark file). The larger counts
are built as stand-ins (each output a small file, then `snakemake --touch` and the DVC record), which
is all the planning and the bookkeeping read. At --status-sessions (99, the most the twin's
schema allows), `visrssi lineage` of a dataset table and `dvc status` are timed. Times are the fastest of --repeats rounds (visrssi.testing.timing).
At --slurm-sessions (20; 0 skips it; needs root), the same site is built by `snakemake --cores 2 all`
and through profiles/slurm on the local one-node cluster (.ci/slurm, the same 2 cores), with the
profile's job groups packed as its comment says for several sessions a submission, sized to the
node: all sessions in one submission of each session group, asking for the node's cores
(`--group-components`, `--cores`); benchmarks/slurm_jobs.py then gives that run's per-job figures.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import yaml

from visrssi.core.config import merge
from visrssi.provenance.code_digests import write_digests
from visrssi.provenance.dag import snakemake_jobs
from visrssi.provenance.dvc_lock import commit_stages
from visrssi.provenance.dvc_yaml import expand_stages
from visrssi.testing.project import NOTHING_TO_DO, RADIO_CONFIG, differing_artifacts, dvc_is_clean, project_copy, run
from visrssi.testing.slurm import completed_jobs, local_cluster, profile_run, slurm_python
from visrssi.testing.timing import fastest

BUILD = ["snakemake", "--cores", "2", "all"]
DRY_RUN = ["snakemake", "-n", "all"]
# a per-session stage with a short job, as most of a site's stages are
FORCED_STAGE = "window@s01"


def radio_project(dest: Path, sessions: int) -> Path:
    config = merge(yaml.safe_load(RADIO_CONFIG.read_text()), {"twin": {"sessions": sessions}})
    config_file = dest.with_name(dest.name + ".yaml")
    config_file.write_text(yaml.safe_dump(config, sort_keys=False))
    return project_copy(dest, config_file)


def floor_project(dest: Path) -> Path:
    """A one-rule workflow, built: its no-op is what any `snakemake -n` costs here."""
    dest.mkdir(parents=True)
    (dest / "Snakefile").write_text('rule one:\n    output:\n        "one.txt"\n    shell:\n'
                                    '        "echo 1 > {output}"\n')
    run(["snakemake", "--cores", "1"], dest)
    return dest


def timed(command: list[str], root: Path) -> float:
    started = time.perf_counter()
    run(command, root)
    return time.perf_counter() - started


def stand_in_build(root: Path) -> None:
    """Every output as a small file (or a folder holding one), put in DAG order by `--touch`, then
    recorded in dvc.lock, with the code digests, as a real run's onsuccess hook records it (`--touch`
    runs no hooks)."""
    for job in snakemake_jobs(root):
        for output in job.outputs:
            path = root / output
            if output in job.directories:
                path.mkdir(parents=True, exist_ok=True)
                path = path / "stand-in"
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(f"stand-in for {output}\n")
    run(["snakemake", "--touch", "--cores", "1", "all"], root)
    write_digests(root)
    commit_stages(root, set(expand_stages(yaml.safe_load((root / "dvc.yaml").read_text()))))


def lock_kb(root: Path) -> float:
    return (root / "dvc.lock").stat().st_size / 1024


def benchmark_seconds(path: Path) -> float:
    """The seconds Snakemake measured for one job (its benchmark file's `s` column)."""
    header, values = path.read_text().splitlines()[:2]
    return float(values.split("\t")[header.split("\t").index("s")])


def job_seconds(root: Path, stage: str) -> float:
    rule, _, key = stage.partition("@")
    return benchmark_seconds(root / "results" / "benchmarks" / rule / f"{key}.tsv")


def planning(root: Path, floor: Path, repeats: int) -> dict[str, float]:
    best = fastest(repeats, plan=lambda: timed(DRY_RUN, root), floor=lambda: timed(["snakemake", "-n"], floor))
    return {"plan": best["plan"][1], "plan_floor": best["floor"][1]}


def no_op(root: Path, floor: Path, repeats: int) -> dict[str, float]:
    assert NOTHING_TO_DO in run(DRY_RUN, root).stdout, f"{root}: the build left work to do"
    best = fastest(repeats, noop=lambda: timed(DRY_RUN, root), floor=lambda: timed(["snakemake", "-n"], floor))
    return {"noop": best["noop"][1], "noop_floor": best["floor"][1]}


def real_builds(workdir: Path, sessions: int, floor: Path, repeats: int) -> dict:
    by_snakemake = radio_project(workdir / f"snakemake-{sessions}", sessions)
    by_dvc = radio_project(workdir / f"dvc-{sessions}", sessions)
    figures = {**planning(by_snakemake, floor, repeats),
               "dvc_yaml_kb": (by_snakemake / "dvc.yaml").stat().st_size / 1024}
    figures["snakemake_build"] = timed(BUILD, by_snakemake)
    figures["dvc_lock_kb"] = lock_kb(by_snakemake)
    figures["dvc_repro"] = timed(["dvc", "repro"], by_dvc)
    # what one job after another costs at best: DVC runs its stages in turn, Snakemake two at once
    figures["jobs_serial"] = sum(map(benchmark_seconds, (by_dvc / "results" / "benchmarks").rglob("*.tsv")))
    figures["differ"] = differing_artifacts(by_snakemake, by_dvc)
    figures["clean_after_repro"] = (NOTHING_TO_DO in run(DRY_RUN, by_dvc).stdout, dvc_is_clean(by_dvc))
    figures.update(no_op(by_snakemake, floor, repeats))
    stage_wall = timed(["dvc", "repro", "--force", "--single-item", FORCED_STAGE], by_snakemake)
    figures["stage"] = (stage_wall, job_seconds(by_snakemake, FORCED_STAGE))
    # DVC's own part of it: what it reads and checks before and after running the command
    figures["stage_status"] = timed(["dvc", "status", FORCED_STAGE], by_snakemake)
    return figures


def stand_in(workdir: Path, sessions: int, floor: Path, repeats: int) -> tuple[Path, dict]:
    root = radio_project(workdir / f"stand-in-{sessions}", sessions)
    figures = {**planning(root, floor, repeats), "dvc_yaml_kb": (root / "dvc.yaml").stat().st_size / 1024}
    stand_in_build(root)
    figures["dvc_lock_kb"] = lock_kb(root)
    figures.update(no_op(root, floor, repeats))
    return root, figures


def packed_sessions(sessions: int) -> tuple[str, ...]:
    """The profile's packing of several sessions a submission, sized to the local node (this
    machine): one submission of each session group for all sessions, on all its cores."""
    return ("--group-components", f"session_raw={sessions}", f"session_labels={sessions}",
            "--cores", str(os.cpu_count()))


def slurm_against_local(workdir: Path, sessions: int) -> dict:
    """One site built locally and through the SLURM profile: walls, submissions, same artifacts."""
    local = radio_project(workdir / f"local-{sessions}", sessions)
    on_slurm = radio_project(workdir / f"slurm-{sessions}", sessions)
    python = slurm_python(workdir / "slurm-venv")
    with local_cluster():
        figures = {"local": timed(BUILD, local)}
        started = time.perf_counter()
        profile_run(python, on_slurm, ["all"], packed_sessions(sessions))
        figures["slurm"] = time.perf_counter() - started
        figures["submissions"] = len(completed_jobs(on_slurm))
    figures["jobs"] = sum(1 for _ in (on_slurm / "results" / "benchmarks").rglob("*.tsv"))
    figures["differ"] = differing_artifacts(local, on_slurm)
    figures["project"] = on_slurm
    return figures


def bookkeeping(root: Path, repeats: int) -> dict[str, float]:
    assert dvc_is_clean(root), f"{root}: DVC does not hold the stand-in build"
    best = fastest(repeats, lineage=lambda: timed(["visrssi", "lineage", "results/normalized/train.parquet"], root),
                   status=lambda: timed(["dvc", "status"], root))
    return {name: seconds for name, (_, seconds) in best.items()}


def session_rows(workdir: Path, counts: list[int], build: int, floor: Path, repeats: int) -> dict[int, Path]:
    """Print the planning and bookkeeping rows for each session count; returns the stand-in projects."""
    # each row as soon as it is measured: the larger counts take minutes
    print(f"{'sessions':>8}  {'plan s':>7}  {'no-op s':>7}  {'floor s':>7}  {'no-op/floor':>11}  {'dvc.yaml KiB':>12}"
          f"  {'dvc.lock KiB':>12}", flush=True)
    rows, stand_ins = {}, {}
    for sessions in counts:
        if sessions == build:
            rows[sessions] = real_builds(workdir, sessions, floor, repeats)
        else:
            stand_ins[sessions], rows[sessions] = stand_in(workdir, sessions, floor, repeats)
        r = rows[sessions]
        print(f"{sessions:>8}  {r['plan']:7.2f}  {r['noop']:7.2f}  {r['noop_floor']:7.2f}  "
              f"{r['noop'] / r['noop_floor']:11.2f}  {r['dvc_yaml_kb']:12.1f}  {r['dvc_lock_kb']:12.1f}", flush=True)
    first, last = min(rows), max(rows)
    print(f"plan at {last} sessions / plan at {first}: {rows[last]['plan'] / rows[first]['plan']:.2f} (goal <= 3)")
    print(f"no-op / floor, worst: {max(r['noop'] / r['noop_floor'] for r in rows.values()):.2f} (goal <= 1.5)")
    if build in rows:
        r = rows[build]
        wall, job = r["stage"]
        print(f"one DVC stage ({FORCED_STAGE}) at {build} sessions: {wall:.2f} s for a {job:.2f}-s job, "
              f"overhead {wall - job:.2f} s; `dvc status {FORCED_STAGE}` alone {r['stage_status']:.2f} s")
        print(f"from nothing at {build} sessions: dvc repro {r['dvc_repro']:.0f} s, "
              f"snakemake --cores 2 all {r['snakemake_build']:.0f} s: "
              f"{r['dvc_repro'] / r['snakemake_build']:.2f}x (goal <= 1.3)")
        print(f"  the jobs' own seconds, one after another: {r['jobs_serial']:.0f} s "
              f"({r['jobs_serial'] / r['snakemake_build']:.2f}x snakemake's wall, the least a serial run needs)")
        print(f"  artifacts identical: {not r['differ']}" + (f" (differ: {r['differ'][:5]})" if r["differ"] else ""))
        print(f"  after dvc repro: snakemake -n clean {r['clean_after_repro'][0]}, "
              f"dvc status clean {r['clean_after_repro'][1]}", flush=True)
    return stand_ins


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sessions", type=int, nargs="*", default=[7, 30, 99], help="none: no planning rows")
    parser.add_argument("--build", type=int, default=7, help="the session count built for real")
    # the twin's schema allows at most 99 sessions
    parser.add_argument("--status-sessions", type=int, default=99, help="0: no lineage and status timing")
    parser.add_argument("--slurm-sessions", type=int, default=20, help="0: no SLURM comparison")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--workdir", type=Path, help="keep the projects here (default: a temp dir)")
    args = parser.parse_args()
    workdir = args.workdir or Path(tempfile.mkdtemp(prefix="visrssi-many-sessions-"))
    workdir.mkdir(parents=True, exist_ok=True)
    floor = floor_project(workdir / "floor")
    stand_ins = session_rows(workdir, args.sessions, args.build, floor, args.repeats) if args.sessions else {}
    if args.status_sessions:
        status_root = stand_ins.get(args.status_sessions) or stand_in(workdir, args.status_sessions, floor, 1)[0]
        status = bookkeeping(status_root, args.repeats)
        print(f"at {args.status_sessions} sessions: visrssi lineage {status['lineage']:.2f} s, "
              f"dvc status {status['status']:.2f} s")
    if args.slurm_sessions:
        r = slurm_against_local(workdir, args.slurm_sessions)
        print(f"at {args.slurm_sessions} sessions: through profiles/slurm {r['slurm']:.0f} s, locally "
              f"{r['local']:.0f} s: {r['slurm'] / r['local']:.2f}x (goal <= 1.3); {r['submissions']} SLURM jobs "
              f"for {r['jobs']} Snakemake jobs; artifacts identical: {not r['differ']}"
              + (f" (differ: {r['differ'][:5]})" if r["differ"] else ""))
        print(f"  per-job figures: .ci/slurm run .venv/bin/python benchmarks/slurm_jobs.py {r['project']}")
    print(f"projects kept under {workdir}")


if __name__ == "__main__":
    main()
