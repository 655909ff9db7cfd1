"""Incremental builds: adding a session against a full rebuild, and the no-op checks of both tools.

    .venv/bin/python benchmarks/incremental.py [--sessions 4] [--noop-sessions 7] [--workdir DIR]

1. A full build of N twin sessions from scratch is the baseline. Adding session N+1 must take at
   most (1/N + 0.1) of it, and rerun no job of the first N sessions. The add's job seconds are
   printed per rule, for the new session's jobs and for the cross-session ones.
2. Grown to --noop-sessions sessions, a no-op `snakemake -n all` (goal <= 2 s) and a no-op
   `dvc status` are timed (median of 3).
The twin is the end-to-end tests' tiny one (tests/configs/tiny.yaml: rendered images, SfM, every
model, 60-s sessions) unless --config names another file, such as the built-in default
(`--config config.yaml`, 150-s sessions). The times include
recording each build in dvc.lock.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import yaml

from visrssi.core.config import merge
from visrssi.testing.project import TINY_CONFIG, project_copy, run


def timed(command: list[str], root: Path) -> float:
    start = time.perf_counter()
    run(command, root)
    return time.perf_counter() - start


def set_sessions(root: Path, count: int) -> None:
    path = root / "config.yaml"
    config = merge(yaml.safe_load(path.read_text()), {"twin": {"sessions": count}})
    path.write_text(yaml.safe_dump(config, sort_keys=False))


def benchmark_times(root: Path) -> dict[Path, int]:
    return {p: p.stat().st_mtime_ns for p in (root / "results" / "benchmarks").rglob("*.tsv")}


def job_seconds(benchmark: Path) -> float:
    """The wall-clock seconds Snakemake measured for one job (its benchmark file's `s` column)."""
    header, values = benchmark.read_text().splitlines()[:2]
    return float(values.split("\t")[header.split("\t").index("s")])


def by_rule(benchmarks: list[Path]) -> str:
    """Job seconds summed per rule (results/benchmarks/<rule>/<job>.tsv), largest first."""
    seconds: dict[str, float] = {}
    for path in benchmarks:
        seconds[path.parent.name] = seconds.get(path.parent.name, 0.0) + job_seconds(path)
    return ", ".join(f"{rule} {s:.1f}" for rule, s in sorted(seconds.items(), key=lambda kv: -kv[1]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sessions", type=int, default=4)
    parser.add_argument("--noop-sessions", type=int, default=7)
    parser.add_argument("--config", type=Path, default=TINY_CONFIG)
    parser.add_argument("--workdir", type=Path, help="keep the project here (default: a temp dir)")
    args = parser.parse_args()
    workdir = args.workdir or Path(tempfile.mkdtemp(prefix="visrssi-incremental-"))
    root = workdir / "project"
    root.mkdir(parents=True)
    project_copy(root, args.config)
    build = ["snakemake", "--cores", "2", "all"]
    n = args.sessions

    set_sessions(root, n)
    full = timed(build, root)
    before = benchmark_times(root)
    set_sessions(root, n + 1)
    added = timed(build, root)
    old_sessions = {f"s{i:02d}" for i in range(1, n + 1)}
    changed = [p for p, mtime in benchmark_times(root).items() if before.get(p) != mtime]
    rerun = sorted(str(p.relative_to(root)) for p in changed if p.stem in old_sessions)
    new_session = [p for p in changed if p.stem == f"s{n + 1:02d}"]
    shared = [p for p in changed if p.stem != f"s{n + 1:02d}"]

    set_sessions(root, args.noop_sessions)
    run(build, root)
    noop_snakemake = statistics.median(timed(["snakemake", "-n", "all"], root) for _ in range(3))
    noop_dvc = statistics.median(timed(["dvc", "status"], root) for _ in range(3))

    goal = 1 / n + 0.1
    print(f"config: {args.config}, project: {root}")
    print(f"full build, {n} sessions:               {full:8.1f} s  (baseline)")
    print(f"add session s{n + 1:02d}:                      {added:8.1f} s  = {added / full:.2f}x "
          f"the full build (goal <= {goal:.2f}x)")
    print(f"  of which jobs of s{n + 1:02d} / cross-session jobs: {sum(map(job_seconds, new_session)):6.1f} s / "
          f"{sum(map(job_seconds, shared)):.1f} s (job wall time, summed over 2 cores)")
    print(f"    s{n + 1:02d}'s jobs by rule: {by_rule(new_session)}")
    print(f"    cross-session jobs by rule: {by_rule(shared)}")
    print(f"jobs rerun for the first {n} sessions:    {len(rerun):8d}    (goal 0) {' '.join(rerun)}")
    print(f"no-op `snakemake -n all`, {args.noop_sessions} sessions:  {noop_snakemake:8.2f} s  (goal <= 2 s)")
    print(f"no-op `dvc status`, {args.noop_sessions} sessions:        {noop_dvc:8.2f} s")


if __name__ == "__main__":
    main()
