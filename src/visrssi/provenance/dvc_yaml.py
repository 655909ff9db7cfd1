"""dvc.yaml as a faithful mirror of the Snakemake DAG: building it from the jobs, and reading it back.

Each Snakemake rule becomes one DVC stage; a rule with wildcards becomes a `foreach` stage over the
wildcard values. A stage's `cmd` has Snakemake run exactly that job (`visrssi run-job`), its `deps` are the
job's inputs, the rule script and the digest of the package modules it imports
(visrssi.provenance.code_digests), and its `params` are the dotted config keys the rule declares
through `params: settings=settings(...)`. Two more stages exist only in DVC: CODE_STAGE writes those
digests, and GUARD_STAGE stops `dvc repro` when dvc.yaml has fallen out of step with the session list.
"""

from __future__ import annotations

import hashlib
import re
from pathlib import Path

import yaml

from visrssi.core import config as visrssi_config
from visrssi.provenance.code_digests import CODE_STAGE, code_stage, digest_path
from visrssi.provenance.dag import Job

CONFIG_FILE = "config.yaml"
HEADER = ("# Generated from the Snakefile by `visrssi dvc-sync`; do not edit by hand.\n"
          "# tests/test_dvc_sync.py fails whenever this file and the Snakefile drift apart.\n"
          "# A cmd ends in `# deps <digest>` of its dep list: DVC reruns a stage for a changed cmd,\n"
          "# but not for a dep that left dvc.yaml (a removed session). Outs `persist`, which turns\n"
          "# off DVC's run-cache: a run-cache restore would leave Snakemake's metadata behind.\n")
# Snakemake runs the job (visrssi.provenance.run_job), so that it leaves Snakemake its record.
RUN_JOB_CMD = "visrssi run-job {rule} --"
# A DVC-only stage that fails `dvc repro` when the session list changed since the last sync.
# DVC runs no hooks, and a stale dvc.yaml's foreach lists would otherwise make it build nothing
# for a new session, and say nothing. It has no outs, so passing it reruns nothing downstream.
GUARD_STAGE = "sessions_in_step"
GUARD_CMD = "visrssi dvc-sync --check"


def _template(text: str, wildcards: dict[str, str], single: bool) -> str:
    for name, value in sorted(wildcards.items(), key=lambda kv: -len(kv[1])):
        placeholder = "${item}" if single else "${item.%s}" % name
        text = re.sub(rf"(?<![A-Za-z0-9]){re.escape(value)}(?![A-Za-z0-9])", placeholder, text)
    return text


def _is_written(config: dict, parts: list[str]) -> bool:
    node = config
    for part in parts:
        if not isinstance(node, dict) or part not in node:
            return False
        node = node[part]
    return True


# How tracked_params cuts a key at the first part that is a wildcard value, tried in this order until
# every job of a foreach stage tracks the same keys: not at all, after the value (`models.knn.window_s`
# -> `models.knn`: jobs whose classes read other keys of their own section), or before it (`models`:
# config.yaml writes only some jobs' sections).
CUTS = (None, "after", "before")


def tracked_params(job: Job, written: dict, cut: str | None = None) -> list[str]:
    """The config keys DVC tracks for a job: those it reads that config.yaml writes down.

    DVC refuses a param missing from its file, and a key left to its schema default cannot change
    without being written. Tracking an ancestor instead would be too coarse (all of `twin` holds
    `twin.sessions`, and adding a session must not touch the others), so a newly written key reaches
    DVC with the next `visrssi dvc-sync`, which every `snakemake` run does first. `cut` (one of CUTS)
    cuts keys at the first wildcard value, so that every job of a foreach stage tracks the same keys.
    """
    tracked = set()
    for key in job.params:
        parts = key.split(".")
        if cut:
            values = set(job.wildcards.values())
            at = next((i for i, p in enumerate(parts) if p in values), len(parts))
            parts = parts[:at + 1 if cut == "after" else at]
        if parts and _is_written(written, parts):
            tracked.add(".".join(parts))
    # a key inside another tracked key adds nothing
    return sorted(k for k in tracked if not any(k.startswith(f"{o}.") for o in tracked))


def _stage_body(job: Job, single: bool, written: dict, cut: str | None = None) -> dict:
    t = lambda s: _template(s, job.wildcards, single) if job.wildcards else s  # noqa: E731
    targets = " ".join(t(o) for o in job.outputs)
    # the script's package modules are one digest file: listing them made dvc.lock large
    code = [job.script, digest_path(job.script)] if job.script else []
    deps = [t(d) for d in job.inputs] + code
    digest = hashlib.md5("\n".join(sorted(deps)).encode()).hexdigest()[:12]
    body: dict = {"cmd": f"{RUN_JOB_CMD.format(rule=job.rule)} {targets}  # deps {digest}",
                  "deps": deps}
    params = tracked_params(job, written, cut)
    if params:
        body["params"] = [{CONFIG_FILE: [t(p) for p in params]}]
    outs, metrics, plots = [], [], []
    for out in job.outputs:
        name = Path(out).name
        bucket = metrics if name.endswith("metrics.json") else plots if name == "rec.csv" else outs
        bucket.append({t(out): {"persist": True}})
    for key, paths in (("outs", outs), ("metrics", metrics), ("plots", plots)):
        if paths:
            body[key] = paths
    return body


def build_dvc_yaml(jobs: list[Job], root: Path = Path(".")) -> dict:
    """The dvc.yaml content for these jobs, with params from the project's config.yaml."""
    by_rule: dict[str, list[Job]] = {}
    for job in jobs:
        by_rule.setdefault(job.rule, []).append(job)
    config_file = root / CONFIG_FILE
    written = (yaml.safe_load(config_file.read_text()) if config_file.is_file() else None) or {}
    stages = {}
    for rule, rule_jobs in by_rule.items():
        names = sorted(rule_jobs[0].wildcards)
        if not names:
            stages[rule] = _stage_body(rule_jobs[0], True, written)
            continue
        single = len(names) == 1
        for cut in CUTS:
            bodies = [_stage_body(j, single, written, cut) for j in rule_jobs]
            if all(b == bodies[0] for b in bodies):
                break
        else:
            raise ValueError(f"rule {rule}: its jobs differ beyond their wildcards, so it cannot be "
                             "one foreach stage; make its inputs depend only on the wildcards")
        keys = [stage_name(rule, j.wildcards).split("@", 1)[1] for j in rule_jobs]
        foreach = keys if single else {k: dict(j.wildcards) for k, j in zip(keys, rule_jobs)}
        stages[rule] = {"foreach": foreach, "do": bodies[0]}
    stages[CODE_STAGE] = code_stage(root, {j.script for j in jobs if j.script})
    stages[GUARD_STAGE] = guard_stage(written)
    document: dict = {"stages": stages}
    # top-level plots take no ${item}, so they name every expanded stage's plot file
    plots = sorted({entry_path(p) for body in expand_stages(document).values()
                    for p in body.get("plots", [])})
    if plots:
        document["plots"] = [{p: {"x": "error_m", "y": "fraction"}} for p in plots]
    return document


def guard_stage(written: dict) -> dict:
    """The guard's deps: whatever sets the session list, so that DVC runs the check when it changes.

    The twin's list is `twin.sessions` (the whole config.yaml while that key is left to its
    default: writing it changes the file); recorded sessions are the folders under the raw dir.
    """
    resolved = visrssi_config.validate(written)
    body: dict = {"cmd": GUARD_CMD}
    if resolved["source"] == "recorded":
        body["deps"] = [f"{resolved['raw_dir']}/sessions"]
    elif _is_written(written, ["twin", "sessions"]):
        body["params"] = [{CONFIG_FILE: ["twin.sessions"]}]
    else:
        body["deps"] = [CONFIG_FILE]
    return body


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


def entry_path(entry: str | dict) -> str:
    """The path of a dvc.yaml deps/outs entry, written as a plain path or as {path: options}."""
    return entry if isinstance(entry, str) else next(iter(entry))


def stage_outputs(body: dict) -> list[str]:
    return [entry_path(e) for key in ("outs", "metrics", "plots") for e in body.get(key, [])]


def stage_files(body: dict) -> list[str]:
    return body.get("deps", []) + stage_outputs(body)
