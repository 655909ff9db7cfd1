"""Keep dvc.yaml a faithful mirror of the Snakemake DAG, and dvc.lock in step with what was built.

The Snakefile is the source of truth. Each Snakemake rule becomes one DVC stage; a rule with
wildcards becomes a `foreach` stage over the wildcard values. A stage's `cmd` asks Snakemake for
exactly that job's outputs, its `deps` are the job's inputs plus the rule script and every package
module that script imports, and its `params` are the dotted config keys the rule declares through
`params: settings=settings(...)`.
"""

from __future__ import annotations

import ast
import os
import re
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from visrssi.paths import REPO_ROOT

CONFIG_FILE = "config.yaml"
HEADER = ("# Generated from the Snakefile by `visrssi dvc-sync`; do not edit by hand.\n"
          "# tests/test_dvc_sync.py fails whenever this file and the Snakefile drift apart.\n")
SNAKEMAKE_CMD = "snakemake --cores all --no-hooks --force --allowed-rules {rule} --"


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


@dataclass
class Stage:
    name: str
    jobs: list[Job] = field(default_factory=list)


def snakemake_jobs(workdir: Path = REPO_ROOT, configfiles: list[Path] | None = None,
                   config: dict | None = None, targets: tuple[str, ...] = ("all",)) -> list[Job]:
    """Every job in the DAG for `targets`, built without running anything."""
    from snakemake.api import SnakemakeApi
    from snakemake.io import is_flagged
    from snakemake.settings.types import (ConfigSettings, DAGSettings, OutputSettings,
                                          ResourceSettings)
    from snakemake.settings.enums import Quietness

    workdir = Path(workdir).resolve()
    settings = ConfigSettings(configfiles=[Path(f).resolve() for f in (configfiles or [])],
                              config=config or {})
    cwd = Path.cwd()
    try:
        with SnakemakeApi(OutputSettings(quiet={Quietness.ALL})) as api:
            workflow_api = api.workflow(resource_settings=ResourceSettings(cores=1),
                                        config_settings=settings,
                                        snakefile=workdir / "Snakefile", workdir=workdir)
            workflow_api.dag(DAGSettings(targets=set(targets), forceall=True))
            workflow = workflow_api._workflow
            workflow._prepare_dag(forceall=True, ignore_incomplete=True, lock_warn_only=True)
            workflow._build_dag()
            jobs = []
            for job in workflow.dag.jobs:
                if job.rule.name in targets:
                    continue
                script = job.rule.script
                if script is not None:
                    script = os.path.relpath(Path(job.rule.basedir.get_path_or_uri(secret_free=True)) / script, workdir)
                settings_param = dict(job.params.items()).get("settings", {})
                jobs.append(Job(
                    rule=job.rule.name,
                    wildcards=dict(job.wildcards_dict),
                    inputs=sorted(set(map(str, job.input))),
                    outputs=[str(f) for f in job.output],
                    directories={str(f) for f in job.output if is_flagged(f, "directory")},
                    params=sorted(settings_param),
                    script=script,
                ))
    finally:
        os.chdir(cwd)
    return sorted(jobs, key=lambda j: (j.rule, sorted(j.wildcards.items())))


def module_deps(script: Path, package_root: Path = REPO_ROOT / "src") -> list[str]:
    """The `visrssi` modules a script imports, followed transitively, as paths."""
    found: set[Path] = set()
    pending = [script]
    while pending:
        tree = ast.parse(pending.pop().read_text())
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
            for name in names:
                if name.split(".")[0] != "visrssi":
                    continue
                base = package_root.joinpath(*name.split("."))
                for candidate in (base.with_suffix(".py"), base / "__init__.py"):
                    if candidate.is_file() and candidate not in found:
                        found.add(candidate)
                        pending.append(candidate)
    # importing a module runs its package's __init__ too
    inits = {p.parent / "__init__.py" for p in found if (p.parent / "__init__.py").is_file()}
    return sorted({os.path.relpath(p, REPO_ROOT) for p in found | inits})


def _template(text: str, wildcards: dict[str, str], single: bool) -> str:
    for name, value in sorted(wildcards.items(), key=lambda kv: -len(kv[1])):
        placeholder = "${item}" if single else "${item.%s}" % name
        text = re.sub(rf"(?<![A-Za-z0-9]){re.escape(value)}(?![A-Za-z0-9])", placeholder, text)
    return text


def _stage_body(job: Job, single: bool) -> dict:
    t = lambda s: _template(s, job.wildcards, single) if job.wildcards else s  # noqa: E731
    code = [job.script, *module_deps(REPO_ROOT / job.script)] if job.script else []
    targets = " ".join(t(o) for o in job.outputs)
    body: dict = {"cmd": f"{SNAKEMAKE_CMD.format(rule=job.rule)} {targets}",
                  "deps": [t(d) for d in job.inputs] + code}
    if job.params:
        body["params"] = [{CONFIG_FILE: [t(p) for p in job.params]}]
    outs, metrics, plots = [], [], []
    for out in job.outputs:
        name = Path(out).name
        bucket = metrics if name.endswith("metrics.json") else plots if name == "rec.csv" else outs
        bucket.append(t(out))
    for key, paths in (("outs", outs), ("metrics", metrics), ("plots", plots)):
        if paths:
            body[key] = paths
    return body


def build_dvc_yaml(jobs: list[Job]) -> dict:
    """The dvc.yaml content for these jobs."""
    by_rule: dict[str, list[Job]] = {}
    for job in jobs:
        by_rule.setdefault(job.rule, []).append(job)
    stages = {}
    for rule, rule_jobs in by_rule.items():
        names = sorted(rule_jobs[0].wildcards)
        if not names:
            stages[rule] = _stage_body(rule_jobs[0], single=True)
            continue
        single = len(names) == 1
        bodies = [_stage_body(j, single) for j in rule_jobs]
        if any(b != bodies[0] for b in bodies):
            raise ValueError(f"rule {rule}: its jobs differ beyond their wildcards, so it cannot be "
                             "one foreach stage; make its inputs depend only on the wildcards")
        keys = [stage_name(rule, j.wildcards).split("@", 1)[1] for j in rule_jobs]
        foreach = keys if single else {k: dict(j.wildcards) for k, j in zip(keys, rule_jobs)}
        stages[rule] = {"foreach": foreach, "do": bodies[0]}
    plots = sorted({p for body in stages.values() for p in (body.get("do", body).get("plots") or [])})
    document: dict = {"stages": stages}
    if plots:
        document["plots"] = [{p: {"x": "error_m", "y": "fraction"}} for p in plots]
    return document


def render(document: dict) -> str:
    return HEADER + yaml.safe_dump(document, sort_keys=False, width=100)


def stage_name(rule: str, wildcards: dict[str, str]) -> str:
    """The DVC stage name of a job: the rule, plus `@` and the wildcard values for foreach stages."""
    if not wildcards:
        return rule
    return f"{rule}@" + "-".join(wildcards[n] for n in sorted(wildcards))


def expand_stages(document: dict) -> dict[str, dict]:
    """Expanded stage name (e.g. parse@s01) -> its body with `${item}` resolved."""
    expanded = {}
    for name, body in document["stages"].items():
        if "foreach" not in body:
            expanded[name] = body
            continue
        items = body["foreach"]
        pairs = items.items() if isinstance(items, dict) else ((i, i) for i in items)
        for key, item in pairs:
            text = yaml.safe_dump(body["do"])
            for k, v in (item.items() if isinstance(item, dict) else [(None, item)]):
                text = text.replace("${item.%s}" % k if k else "${item}", v)
            expanded[f"{name}@{key}"] = yaml.safe_load(text)
    return expanded


def stage_files(body: dict) -> list[str]:
    return [p for key in ("deps", "outs", "metrics", "plots") for p in body.get(key, [])]


def commit_built(dag_jobs, root: Path = Path(".")) -> None:
    """Record the finished jobs of a Snakemake run in dvc.lock with `dvc commit`.

    Called from the Snakefile's `onsuccess`, so that after `snakemake` DVC sees exactly what was
    built. Stages DVC runs itself pass --no-hooks, so this never runs inside `dvc repro`.
    """
    if not (root / ".dvc").is_dir() or not (root / "dvc.yaml").is_file():
        return
    stages = expand_stages(yaml.safe_load((root / "dvc.yaml").read_text()))
    names = []
    for job in dag_jobs:
        name = stage_name(job.rule.name, dict(job.wildcards_dict))
        if name in stages and all((root / p).exists() for p in stage_files(stages[name])):
            names.append(name)
    if not names:
        return
    result = subprocess.run(["dvc", "commit", "--force", "--quiet", *sorted(set(names))], cwd=root,
                            capture_output=True, text=True)
    if result.returncode != 0:
        print(f"VisRSSI: `dvc commit` failed, so dvc.lock lags behind:\n{result.stderr}",
              file=sys.stderr)


def sync(check: bool = False, root: Path = REPO_ROOT) -> bool:
    """Regenerate dvc.yaml from the Snakefile; with check=True only report drift."""
    text = render(build_dvc_yaml(snakemake_jobs(root)))
    path = root / "dvc.yaml"
    current = path.read_text() if path.exists() else ""
    if check:
        return current == text
    path.write_text(text)
    return True


def register(subparsers) -> None:
    parser = subparsers.add_parser("dvc-sync", help="regenerate dvc.yaml from the Snakefile")
    parser.add_argument("--check", action="store_true",
                        help="exit 1 if dvc.yaml differs from what the Snakefile implies")
    parser.set_defaults(func=_run)


def _run(args) -> int:
    in_step = sync(check=args.check)
    if args.check and not in_step:
        print("dvc.yaml is out of step with the Snakefile: run `visrssi dvc-sync`", file=sys.stderr)
        return 1
    return 0
