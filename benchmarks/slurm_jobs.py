"""Per-job figures of a finished `snakemake --profile profiles/slurm` run, and what a site costs.

    .ci/slurm run .venv/bin/python benchmarks/slurm_jobs.py PROJECT [--sessions 100]
        [--nodes 1 2 4 8] [--cores-per-node 32]

PROJECT is the folder the run built (tests/test_slurm.py's, or your own). SLURM's accounting gives
each job's elapsed time, CPUs and peak memory; Snakemake's benchmark file gives the time the rule's
own work took inside it, so their ratio is the per-job overhead (start-up of the job step, the
Snakefile parsed again). Then a model for --sessions sessions on N nodes: the per-session jobs
spread over all cores, the longest session chain and the cross-session tail run as measured.
"""

from __future__ import annotations

import argparse
import csv
import re
import subprocess
from collections import defaultdict
from datetime import datetime
from pathlib import Path


def slurm_jobs(project: Path) -> list[dict]:
    """The COMPLETED SLURM jobs whose working directory is `project`, with their rule and wildcards."""
    fields = "JobID,Submit,Start,End,ElapsedRaw,AllocCPUS,WorkDir,State,SubmitLine"
    out = subprocess.run(["sacct", "-X", "-n", "-P", "-S", "now-1days", "-o", fields],
                         capture_output=True, text=True, check=True).stdout
    jobs = []
    for line in out.splitlines():
        row = dict(zip(fields.split(","), line.split("|", len(fields.split(",")) - 1)))
        if row["WorkDir"] != str(project) or row["State"] != "COMPLETED":
            continue
        comment = re.search(r"--comment (\S+)", row["SubmitLine"]).group(1)
        rule, _, wildcards = comment.removeprefix("rule_").partition("_wildcards_")
        when = {k: datetime.fromisoformat(row[k]) for k in ("Submit", "Start", "End")}
        jobs.append({"rule": rule, "wildcards": wildcards, "elapsed": int(row["ElapsedRaw"]),
                     "cpus": int(row["AllocCPUS"]), "wait": (when["Start"] - when["Submit"]).seconds,
                     **when})
    return jobs


def in_job_seconds(project: Path) -> dict[str, list[float]]:
    """Per rule, the seconds of each job's own work (Snakemake's benchmark files)."""
    seconds = defaultdict(list)
    for path in (project / "results" / "benchmarks").rglob("*.tsv"):
        with open(path) as f:
            seconds[path.parent.name].append(float(next(csv.DictReader(f, delimiter="\t"))["s"]))
    return seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("project", type=Path)
    parser.add_argument("--sessions", type=int, default=100)
    parser.add_argument("--nodes", type=int, nargs="+", default=[1, 2, 4, 8])
    parser.add_argument("--cores-per-node", type=int, default=32)
    args = parser.parse_args()
    project = args.project.resolve()
    jobs = slurm_jobs(project)
    work = in_job_seconds(project)
    if not jobs:
        raise SystemExit(f"{project}: no completed SLURM jobs ran there in the last day")

    by_rule = defaultdict(list)
    for job in jobs:
        by_rule[job["rule"]].append(job)
    print(f"{len(jobs)} SLURM jobs; wall {(max(j['End'] for j in jobs) - min(j['Submit'] for j in jobs)).seconds} s "
          "from the first submit to the last end")
    print(f"{'rule':16} {'jobs':>4} {'cpus':>4} {'in-job s':>9} {'SLURM s':>8} {'ratio':>6} {'wait s':>7}")
    for rule, rule_jobs in sorted(by_rule.items(), key=lambda kv: -sum(j["elapsed"] for j in kv[1])):
        inside = sum(work.get(rule, [0.0])) / max(len(work.get(rule, [])), 1)
        elapsed = sum(j["elapsed"] for j in rule_jobs) / len(rule_jobs)
        wait = sum(j["wait"] for j in rule_jobs) / len(rule_jobs)
        ratio = f"{elapsed / inside:6.2f}" if inside else "     -"
        print(f"{rule:16} {len(rule_jobs):4d} {rule_jobs[0]['cpus']:4d} {inside:9.1f} {elapsed:8.1f} {ratio} {wait:7.1f}")

    sessions = {p.name for p in (project / "data" / "raw" / "sessions").iterdir() if p.is_dir()}
    session_jobs = [j for j in jobs if j["wildcards"] in sessions]
    core_s_per_session = sum(j["elapsed"] * j["cpus"] for j in session_jobs) / len(sessions)
    chain = max(sum(j["elapsed"] for j in session_jobs if j["wildcards"] == s) for s in sessions)
    # what runs once after the sessions: from the submit of `split`, their barrier, to the last end
    barrier = min(j["Submit"] for j in jobs if j["rule"] == "split")
    tail = (max(j["End"] for j in jobs if j["wildcards"] not in sessions) - barrier).seconds
    print(f"\nper session: {core_s_per_session:.0f} core-seconds of SLURM jobs; longest session chain "
          f"{chain} s; cross-session tail {tail} s (from the first tail submit to the last end)")
    print(f"{args.sessions} sessions, {args.cores_per_node} cores a node (tail as measured; it grows "
          "with the data, see docs/scaling.md):")
    for nodes in args.nodes:
        spread = core_s_per_session * args.sessions / (nodes * args.cores_per_node)
        wall = max(spread, chain) + tail
        print(f"  {nodes:2d} node(s): sessions {max(spread, chain):7.0f} s + tail {tail} s = {wall / 60:6.1f} min")


if __name__ == "__main__":
    main()
