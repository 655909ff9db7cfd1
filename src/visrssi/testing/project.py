"""A fresh copy of this checkout to run the workflow in, with the tools a user has, and what its runs did.

The tests and the benchmarks run the real Snakemake and DVC on such copies (never on the checkout).
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import sysconfig
import venv
from dataclasses import dataclass
from pathlib import Path

from filelock import FileLock

from visrssi.core import config
from visrssi.provenance import dvc_sync
from visrssi.provenance.dag import loaded_workflow
from visrssi.provenance.dvc_yaml import stage_name

# This module lives in the checkout's src/visrssi/testing/: the tests run from a checkout.
REPO_ROOT = Path(__file__).resolve().parents[3]
PROJECT_CONFIG = REPO_ROOT / "config.yaml"
TINY_CONFIG = REPO_ROOT / "tests" / "configs" / "tiny.yaml"
RADIO_CONFIG = REPO_ROOT / "tests" / "configs" / "radio.yaml"
VENV_BIN = str(Path(sys.executable).parent)


def defaults(cls, **section):
    """A step's settings from the schema's defaults, with `section` overriding keys of its section."""
    return cls.from_config(config.validate({cls.section: section}))


def tool_env() -> dict:
    """The environment a user has after activating the venv: snakemake and dvc on PATH."""
    return {**os.environ, "PATH": VENV_BIN + os.pathsep + os.environ["PATH"]}


def run(command: list[str], cwd: Path, check: bool = True) -> subprocess.CompletedProcess:
    result = subprocess.run(command, cwd=cwd, env=tool_env(), capture_output=True, text=True)
    if check:
        succeeded(result)
    return result


def succeeded(result: subprocess.CompletedProcess) -> subprocess.CompletedProcess:
    if result.returncode != 0:
        raise AssertionError(f"{' '.join(result.args)} failed ({result.returncode}):\n"
                             f"{result.stdout[-4000:]}\n{result.stderr[-6000:]}")
    return result


def layered_venv(dest: Path) -> Path:
    """A new venv that sees the test's own site-packages (this checkout's editable install included)
    after its own: what is installed into it comes first, the rest is shared. Returns its python."""
    venv.create(dest)
    python = dest / "bin" / "python"
    purelib = subprocess.run([python, "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"],
                             capture_output=True, text=True, check=True).stdout.strip()
    shared = sysconfig.get_path("purelib")
    Path(purelib, "test-dependencies.pth").write_text(f"import site; site.addsitedir({shared!r})\n")
    return python


def project_copy(dest: Path, config: Path = TINY_CONFIG) -> Path:
    """A fresh git + DVC clone of the working tree with `config` as its config.yaml."""
    listed = subprocess.run(["git", "ls-files", "-co", "--exclude-standard", "-z"], cwd=REPO_ROOT,
                            capture_output=True, text=True, check=True).stdout.split("\0")
    for name in filter(None, listed):
        source = REPO_ROOT / name
        if source.is_file():
            target = dest / name
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source, target)
    shutil.copy(config, dest / "config.yaml")
    git = ["git", "-c", "user.name=test", "-c", "user.email=test@example.invalid"]
    run(["git", "init", "-q"], dest)
    dvc_sync.sync(root=dest)
    run(["git", "add", "-A"], dest)
    run([*git, "commit", "-qm", "tiny twin"], dest)
    return dest


@dataclass
class WorkflowRun:
    root: Path
    result: subprocess.CompletedProcess

    def path(self, relative: str) -> Path:
        return self.root / relative


def shared_build(shared_dir: Path, name: str, config: Path) -> WorkflowRun:
    """`snakemake --cores 2 all` on a fresh copy with `config`, once per test run however many
    pytest processes (xdist workers) share `shared_dir`: the first to ask builds it under a lock, the
    others wait for it and read the same build and its recorded output."""
    root, record = shared_dir / name, shared_dir / f"{name}.json"
    with FileLock(shared_dir / f"{name}.lock"):
        if not record.exists():
            result = run(["snakemake", "--cores", "2", "all"], project_copy(root, config), check=False)
            record.write_text(json.dumps(vars(result)))
    return WorkflowRun(root=root, result=succeeded(subprocess.CompletedProcess(**json.loads(record.read_text()))))


def built_copy(built: WorkflowRun, dest: Path) -> Path:
    """A copy of a built project (git, DVC cache, Snakemake metadata, mtimes kept) to change freely."""
    shutil.copytree(built.root, dest, symlinks=True)
    return dest


NOTHING_TO_DO = "Nothing to be done"
# Files whose content is when and how long a job ran, not what it made: logs, benchmarks, and the
# models' timing.json (their fit and scoring seconds). Reports such as map.json carry a `seconds`
# key beside their content, which is compared without it.
NOT_ARTIFACTS = ("results/logs/", "results/benchmarks/")
TIMINGS = "timing.json"


def artifacts(root: Path) -> list[str]:
    """What a build made under data/ and results/, as paths relative to `root`."""
    return sorted(str(p.relative_to(root)) for top in ("data", "results") for p in (root / top).rglob("*")
                  if p.is_file() and p.name != TIMINGS and not str(p.relative_to(root)).startswith(NOT_ARTIFACTS))


def _without_seconds(node):
    if isinstance(node, dict):
        return {k: _without_seconds(v) for k, v in node.items() if "seconds" not in k}
    if isinstance(node, list):
        return [_without_seconds(v) for v in node]
    return node


def _same_artifact(a: Path, b: Path) -> bool:
    if a.read_bytes() == b.read_bytes():
        return True
    return a.suffix == ".json" and _without_seconds(json.loads(a.read_text())) == _without_seconds(json.loads(b.read_text()))


def differing_artifacts(a: Path, b: Path) -> list[str]:
    """The artifacts that one build of `a` and `b` made and the other did not, or made otherwise."""
    made, other = artifacts(a), artifacts(b)
    return sorted(set(made) ^ set(other)) + [name for name in made if name in set(other)
                                              and not _same_artifact(a / name, b / name)]


@dataclass(frozen=True)
class DagJob:
    rule: str
    session: str | None
    params: frozenset[str]
    inputs: frozenset[str]
    outputs: frozenset[str]
    benchmark: str


def dag(root: Path) -> list[DagJob]:
    with loaded_workflow(root) as workflow:
        return [DagJob(rule=job.rule.name, session=job.wildcards_dict.get("session"),
                       params=frozenset(dict(job.params.items()).get("settings", {})),
                       inputs=frozenset(map(str, job.input)), outputs=frozenset(map(str, job.output)),
                       benchmark=str(job.benchmark))
                for job in workflow.dag.jobs if job.benchmark]


def with_downstream(jobs: list[DagJob], seeds: set[DagJob]) -> set[DagJob]:
    chosen, made = set(seeds), set().union(*(j.outputs for j in seeds))
    grew = True
    while grew:
        grew = False
        for job in jobs:
            if job not in chosen and job.inputs & made:
                chosen.add(job)
                made |= job.outputs
                grew = True
    return chosen


def benchmarks(root: Path) -> dict[str, int]:
    return {str(p.relative_to(root)): p.stat().st_mtime_ns
            for p in (root / "results" / "benchmarks").rglob("*.tsv")}


def ran(root: Path, command: list[str]) -> set[str]:
    """The benchmark files of the jobs that `command` ran."""
    before = benchmarks(root)
    run(command, root)
    return {path for path, mtime in benchmarks(root).items() if before.get(path) != mtime}


def dvc_is_clean(root: Path) -> bool:
    return "up to date" in run(["dvc", "status"], root).stdout


def planned_by_snakemake(root: Path) -> set[str]:
    """The jobs `snakemake -n` would run (those with a benchmark: every rule's job but `all`).

    Its `reason:` names one cause only (a job whose code changed and that also sits downstream of
    another such job reads "Input files updated by another job"), so callers compare the plan as a whole.
    """
    names = set()
    dry_run = run(["snakemake", "-n", "all"], root).stdout
    for rule, body in re.findall(r"^(?:local)?rule (\w+):\n((?:    .*\n?)*)", dry_run, re.M):
        fields = dict(re.findall(r"^    (\w+): (.*)$", body, re.M))
        if "benchmark" not in fields:
            continue
        wildcards = dict(p.split("=", 1) for p in fields["wildcards"].split(", ")) \
            if "wildcards" in fields else {}
        names.add(stage_name(rule, wildcards))
    return names


def changed_by_dvc(root: Path) -> set[str]:
    """The stages `dvc status` names as changed."""
    return set(json.loads(run(["dvc", "status", "--json"], root).stdout))
