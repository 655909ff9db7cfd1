"""Per-job figures of a finished `snakemake --profile profiles/slurm` run, and what a site costs.

    .ci/slurm run .venv/bin/python benchmarks/slurm_jobs.py PROJECT [--sessions 100]
        [--nodes 1 2 4 8] [--cores-per-node 32]

PROJECT is the folder the run built (tests/test_slurm.py's, or your own). SLURM's accounting gives
each job's elapsed time, CPUs and peak memory; Snakemake's benchmark files give the time the rules'
own work took inside it, so their ratio is the per-job overhead (the submission's Snakemake
starting and parsing the Snakefile, and the outputs' checks). A job group of the profile
(profiles/slurm) is one SLURM job for several Snakemake jobs: its row gives the mean, over its
submissions, of its member jobs' summed seconds.
Then a model for --sessions sessions on N nodes: the per-session jobs spread over all cores, the
longest session chain and the cross-session tail run as measured.
"""

from __future__ import annotations

import argparse
import csv
import re
import subprocess
from collections import defaultdict
from datetime import datetime
from pathlib import Path

from visrssi.testing.slurm import profile_groups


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


def in_job_seconds(project: Path) -> dict[str, dict[str, float]]:
    """Per rule, the seconds of each job's own work by its benchmark file's name (Snakemake's
    benchmark files, named by the job's wildcards)."""
    seconds = defaultdict(dict)
    for path in (project / "results" / "benchmarks").rglob("*.tsv"):
        with open(path) as f:
            seconds[path.parent.name][path.stem] = float(next(csv.DictReader(f, delimiter="\t"))["s"])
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

    # a SLURM job is named by its rule or by its group; a group's work is its member rules' work
    groups = profile_groups()
    members = defaultdict(list)
    for rule in work:
        members[groups.get(rule, rule)].append(rule)
    by_name = defaultdict(list)
    for job in jobs:
        # the executor names a group's job by the group and its rules: session_raw_filter_parse_...
        named = [group for group in members if group not in work and job["rule"].startswith(f"{group}_")]
        job["rule"] = max(named, key=len, default=job["rule"])
        by_name[job["rule"]].append(job)
    span = (max(j["End"] for j in jobs) - min(j["Submit"] for j in jobs)).seconds
    print(f"{len(jobs)} SLURM jobs for {sum(map(len, work.values()))} Snakemake jobs; wall {span} s "
          "from the first submit to the last end")
    print(f"{'rule or group':16} {'jobs':>4} {'rules':>5} {'cpus':>4} {'in-job s':>9} {'SLURM s':>8} {'ratio':>6} "
          f"{'wait s':>7}")
    for name, named_jobs in sorted(by_name.items(), key=lambda kv: -sum(j["elapsed"] for j in kv[1])):
        inside = sum(sum(work[rule].values()) for rule in members[name]) / len(named_jobs)
        rules = sum(len(work[rule]) for rule in members[name]) / len(named_jobs)
        elapsed = sum(j["elapsed"] for j in named_jobs) / len(named_jobs)
        wait = sum(j["wait"] for j in named_jobs) / len(named_jobs)
        ratio = f"{elapsed / inside:6.2f}" if inside else "     -"
        print(f"{name:16} {len(named_jobs):4d} {rules:5.1f} {named_jobs[0]['cpus']:4d} {inside:9.1f} {elapsed:8.1f} "
              f"{ratio} {wait:7.1f}")

    sessions = {p.name for p in (project / "data" / "raw" / "sessions").iterdir() if p.is_dir()}
    # a group whose members' jobs are all per session holds sessions: one of its submissions lies on
    # each session's chain
    session_groups = {name for name, rules in members.items() if name in by_name and name not in work
                      and all(set(work[rule]) <= sessions for rule in rules)}
    session_jobs = [j for j in jobs if j["wildcards"] in sessions or j["rule"] in session_groups]
    core_s_per_session = sum(j["elapsed"] * j["cpus"] for j in session_jobs) / len(sessions)
    in_groups = sum(sum(j["elapsed"] for j in by_name[name]) / len(by_name[name]) for name in session_groups)
    chain = in_groups + max(sum(j["elapsed"] for j in jobs if j["wildcards"] == s) for s in sessions)
    # what runs once after the sessions: from the submit of `split`'s job, their barrier, to the last end
    barrier = min(j["Submit"] for j in by_name[groups.get("split", "split")])
    tail = (max(j["End"] for j in jobs if j not in session_jobs) - barrier).seconds
    print(f"\nper session: {core_s_per_session:.0f} core-seconds of SLURM jobs; longest session chain "
          f"{chain:.0f} s; cross-session tail {tail} s (from the first tail submit to the last end)")
    print(f"{args.sessions} sessions, {args.cores_per_node} cores a node (tail as measured; it grows "
          "with the data, see docs/scaling.md):")
    for nodes in args.nodes:
        spread = core_s_per_session * args.sessions / (nodes * args.cores_per_node)
        wall = max(spread, chain) + tail
        print(f"  {nodes:2d} node(s): sessions {max(spread, chain):7.0f} s + tail {tail} s = {wall / 60:6.1f} min")


if __name__ == "__main__":
    main()
