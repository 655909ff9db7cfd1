"""The whole test suite idle, then with a CPU load beside it: pass/fail counts and times.

The README's test command must be green on a busy machine too (issue 27). This runs it twice:
once idle, once with a busy loop on `--load-cores` cores (default 1 of the 2) for as long as the
suite runs. The load stops with the suite, and by itself at `--limit-s` in any case.

    .venv/bin/python benchmarks/suite_under_load.py                 # the suite in this checkout
    .venv/bin/python benchmarks/suite_under_load.py --fresh-clone   # CI=true bash .ci/run in a fresh clone of HEAD
    .venv/bin/python benchmarks/suite_under_load.py --only load -- tests/test_locate_live.py

It prints one line per run: which, the counts from pytest's closing line, the exit status, the
wall time, and the 1-minute load average before and after.
"""

from __future__ import annotations

import argparse
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[1]
# A busy loop that ends itself at its deadline, should its parent die without stopping it.
BUSY_LOOP = "import sys, time\nend = time.monotonic() + float(sys.argv[1])\nwhile time.monotonic() < end: pass\n"
COUNTS = re.compile(r"(\d+) (passed|failed|errors?|skipped|deselected|xfailed|xpassed)")


def start_load(cores: int, limit_s: float) -> list[subprocess.Popen]:
    return [subprocess.Popen([sys.executable, "-c", BUSY_LOOP, str(limit_s)], start_new_session=True)
            for _ in range(cores)]


def stop_load(loops: list[subprocess.Popen]) -> None:
    for loop in loops:
        if loop.poll() is None:
            os.killpg(loop.pid, signal.SIGKILL)
        loop.wait()


def suite_command(fresh_clone: bool, pytest_args: list[str]) -> tuple[list[str], Path, dict]:
    if not fresh_clone:
        return [sys.executable, "-m", "pytest", "-q", *pytest_args], REPO_ROOT, dict(os.environ)
    clone = Path(tempfile.mkdtemp(prefix="visrssi-clone-")) / "visrssi"
    subprocess.run(["git", "clone", "-q", str(REPO_ROOT), str(clone)], check=True)
    # CI's machine has no VIRTUAL_ENV of ours: .ci/run makes its own.
    env = {k: v for k, v in os.environ.items() if k not in ("VIRTUAL_ENV", "PYTHONPATH")}
    return ["bash", ".ci/run"], clone, {**env, "CI": "true"}


def run_suite(name: str, loaded: bool, args: argparse.Namespace) -> dict:
    command, cwd, env = suite_command(args.fresh_clone, args.pytest_args)
    load_before = os.getloadavg()[0]
    loops = start_load(args.load_cores, args.limit_s) if loaded else []
    started = time.monotonic()
    log = Path(tempfile.mkstemp(prefix=f"suite-{name}-", suffix=".log")[1])
    try:
        with open(log, "w") as out:
            try:
                code = subprocess.run(command, cwd=cwd, env=env, stdout=out, stderr=subprocess.STDOUT,
                                      timeout=args.limit_s).returncode
            except subprocess.TimeoutExpired:
                code = "timeout"
    finally:
        stop_load(loops)
    seconds = time.monotonic() - started
    counts: dict[str, int] = {}
    for line in log.read_text(errors="replace").splitlines():  # each pytest run's closing line adds up
        if re.search(r"\d+ (passed|failed)", line) and " in " in line:
            for number, kind in COUNTS.findall(line):
                kind = "error" if kind.startswith("error") else kind
                counts[kind] = counts.get(kind, 0) + int(number)
    return {"run": name, "counts": counts, "exit": code, "wall_s": round(seconds), "log": str(log),
            "load_before": round(load_before, 2), "load_after": round(os.getloadavg()[0], 2)}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--only", choices=["idle", "load"], help="run only this one of the two")
    parser.add_argument("--load-cores", type=int, default=1, help="busy loops beside the loaded run")
    parser.add_argument("--limit-s", type=float, default=5400, help="the most one run may take (CI's limit)")
    parser.add_argument("--fresh-clone", action="store_true", help="CI=true bash .ci/run in a fresh clone of HEAD")
    parser.add_argument("pytest_args", nargs="*", help="after --: passed to pytest (not with --fresh-clone)")
    args = parser.parse_args()
    runs = [("idle", False), (f"load-{args.load_cores}-core", True)]
    failed = False
    for name, loaded in runs:
        if args.only and args.only != ("load" if loaded else "idle"):
            continue
        result = run_suite(name, loaded, args)
        failed |= result["exit"] != 0
        print(result, flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
