"""`visrssi lineage <artifact>`: the chain of stages from an artifact back to the raw inputs.

Everything comes from DVC: dvc.yaml says which stage writes a path, dvc.lock says with which command,
code, params and data it last ran, and DVC's own hashing says whether the file on disk still is what
the lock recorded. A file that differs is flagged STALE.
"""

from __future__ import annotations

import hashlib
import json
import sys
from collections import deque
from dataclasses import asdict, dataclass, field
from pathlib import Path

from visrssi.provenance.code_digests import DIGEST_DIR, read_digest

# Deps under these folders are the code a stage ran: its rule script, and the digest of the package
# modules it imports (visrssi.provenance.code_digests), or those modules themselves; every other
# dep is data.
CODE_PREFIXES = ("workflow/scripts/", "src/", f"{DIGEST_DIR}/")


class NotAnArtifact(ValueError):
    """The path is neither an output of a dvc.yaml stage nor tracked by a .dvc file."""


class _Checked:
    """A record whose `state` is "ok", or how it differs from dvc.lock."""

    state: str

    @property
    def stale(self) -> bool:
        return self.state != "ok"


@dataclass
class FileRecord(_Checked):
    path: str
    md5: str | None
    # "ok", or how the file on disk differs from dvc.lock: "modified", "deleted", "not recorded"
    state: str
    produced_by: list[str] = field(default_factory=list)


@dataclass
class ParamRecord(_Checked):
    key: str
    value: object
    state: str


@dataclass
class StageRecord:
    name: str
    cmd: str
    recorded: bool  # dvc.lock holds an entry for it
    command_changed: bool
    code: list[FileRecord]
    params: list[ParamRecord]
    deps: list[FileRecord]
    outs: list[FileRecord]
    # Settings a model search chose on val (metrics.json `search.chosen`), which config.yaml lacks.
    selected: dict = field(default_factory=dict)

    @property
    def stale(self) -> bool:
        entries = [*self.code, *self.params, *self.deps, *self.outs]
        return not self.recorded or self.command_changed or any(e.stale for e in entries)


@dataclass
class Lineage:
    artifact: str
    git_revision: str | None
    dirty_code: list[str]  # code files of the chain that differ from the git revision
    stages: list[StageRecord]
    raw_inputs: list[FileRecord]

    @property
    def stale(self) -> bool:
        return any(s.stale for s in self.stages) or any(r.stale for r in self.raw_inputs)

    def to_dict(self) -> dict:
        def with_stale(record) -> dict:
            return {**asdict(record), "stale": record.stale}

        return {
            "artifact": self.artifact,
            "stale": self.stale,
            "git_revision": self.git_revision,
            "dirty_code": self.dirty_code,
            "stages": [
                {"name": s.name, "cmd": s.cmd, "recorded": s.recorded,
                 "command_changed": s.command_changed, "stale": s.stale, "selected": s.selected,
                 **{key: [with_stale(r) for r in getattr(s, key)]
                    for key in ("code", "params", "deps", "outs")}}
                for s in self.stages
            ],
            "raw_inputs": [with_stale(r) for r in self.raw_inputs],
        }


def _state(status: dict) -> str:
    """DVC's workspace status of one entry, reduced to a single word."""
    if not status:
        return "ok"
    value = next(iter(status.values()))
    return "not recorded" if value == "new" else value


def _file(entry, repo, producers=()) -> FileRecord:
    return FileRecord(path=_relpath(entry, repo), md5=entry.hash_info.value if entry.hash_info else None,
                      state=_state(entry.workspace_status()), produced_by=sorted(producers))


def _relpath(entry, repo) -> str:
    return repo.fs.relpath(entry.fs_path, repo.root_dir)


def _stage_name(stage, repo) -> str:
    """The stage as `dvc repro` names it, from the project root whatever the current directory."""
    dvcfile = repo.fs.relpath(stage.path, repo.root_dir)
    name = getattr(stage, "name", None)
    if not name:
        return dvcfile
    return name if dvcfile == "dvc.yaml" else f"{dvcfile}:{name}"


def _params(stage) -> list[ParamRecord]:
    records = []
    for dep in stage.params:
        recorded = dep.hash_info.value if dep.hash_info and dep.hash_info.value else {}
        status = dep.workspace_status().get(str(dep), {})
        if isinstance(status, str):  # the whole params file is missing
            status = {key: status for key in dep.params}
        for key in dep.params:
            records.append(ParamRecord(key=key, value=recorded.get(key),
                                       state="not recorded" if key not in recorded
                                       else status.get(key, "ok")))
    return records


def _producers(repo, entry) -> list:
    """The stages whose outs hold this dep, contain it, or lie inside it."""
    from dvc.exceptions import OutputNotFoundError

    try:
        outs = repo.find_outs_by_path(entry.fs_path, strict=False, recursive=True)
    except OutputNotFoundError:
        return []
    return list({out.stage: None for out in outs})


def _stage_record(repo, stage) -> tuple[StageRecord, list]:
    """The record of one pipeline stage, and the stages its data deps come from."""
    from dvc.dependency.param import ParamsDependency

    code, deps, upstream = [], [], []
    for dep in stage.deps:
        if isinstance(dep, ParamsDependency):
            continue
        path = _relpath(dep, repo)
        if path.startswith(CODE_PREFIXES):
            code.append(_file(dep, repo))
            if path.startswith(f"{DIGEST_DIR}/"):
                code += _digested(Path(repo.root_dir), path)
            continue
        producers = _producers(repo, dep)
        upstream += producers
        deps.append(_file(dep, repo, [_stage_name(p, repo) for p in producers]))
    recorded = any(out.hash_info for out in stage.outs)
    record = StageRecord(name=_stage_name(stage, repo), cmd=stage.cmd, recorded=recorded,
                         command_changed=recorded and stage.changed_stage(), code=code,
                         params=_params(stage), deps=deps,
                         outs=[_file(out, repo) for out in stage.outs],
                         selected=_selected(Path(repo.root_dir), [_relpath(out, repo) for out in stage.outs]))
    return record, upstream


def _digested(root: Path, digest: str) -> list[FileRecord]:
    """The modules a digest file lists, each checked against the file on disk now."""
    if not (root / digest).is_file():
        return []
    records = []
    for module, md5 in read_digest(root / digest).items():
        path = root / module
        state = ("deleted" if not path.is_file()
                 else "ok" if hashlib.md5(path.read_bytes()).hexdigest() == md5 else "modified")
        records.append(FileRecord(path=module, md5=md5, state=state))
    return records


def _selected(root: Path, outs: list[str]) -> dict:
    """The values a model search chose, from the stage's metrics.json (empty without a search)."""
    for out in outs:
        if out.endswith("metrics.json") and (root / out).is_file():
            return json.loads((root / out).read_text()).get("search", {}).get("chosen", {})
    return {}


def _artifact_stage(repo, path: Path, shown: str):
    from dvc.exceptions import OutputNotFoundError

    try:
        outs = repo.find_outs_by_path(str(path), strict=False)
    except OutputNotFoundError:
        raise NotAnArtifact(
            f"{shown}: not an artifact of this pipeline: no stage in dvc.yaml writes it and no .dvc "
            "file tracks it. Give a path listed under outs/metrics/plots in dvc.yaml "
            "(e.g. results/normalized/train.parquet), or `dvc add` raw data first."
        ) from None
    return outs[0].stage


def _dirty(repo, paths: set[str]) -> list[str]:
    staged, unstaged, untracked = repo.scm.status(untracked_files="all")
    changed = {p for group in staged.values() for p in group} | set(unstaged) | set(untracked)
    return sorted(paths & changed)


def trace(artifact: str | Path, cwd: Path | None = None) -> Lineage:
    """The lineage of one artifact, from the DVC project that holds `cwd`."""
    from dvc.exceptions import NotDvcRepoError
    from dvc.repo import Repo
    from dvc.scm import NoSCM

    cwd = Path(cwd or Path.cwd()).resolve()
    path = (cwd / artifact).resolve()
    try:
        repo = Repo(str(cwd))
    except NotDvcRepoError:
        raise NotAnArtifact(f"{artifact}: {cwd} is not inside a DVC project; run this in the "
                            "VisRSSI checkout") from None
    with repo:
        root = Path(repo.root_dir).resolve()
        if not path.is_relative_to(root):
            raise NotAnArtifact(f"{artifact}: lies outside the project at {root}")
        first = _artifact_stage(repo, path, str(artifact))
        stages, raw, seen = [], {}, set()
        queue = deque([first])
        while queue:
            stage = queue.popleft()
            if stage in seen:
                continue
            seen.add(stage)
            if stage.is_data_source:  # `dvc add`-ed raw data
                for out in stage.outs:
                    raw.setdefault(_relpath(out, repo), _file(out, repo, [_stage_name(stage, repo)]))
                continue
            record, upstream = _stage_record(repo, stage)
            stages.append(record)
            queue.extend(upstream)
            for dep in record.deps:
                if not dep.produced_by:
                    raw.setdefault(dep.path, dep)
        code = {f.path for s in stages for f in s.code}
        in_git = not isinstance(repo.scm, NoSCM) and not repo.scm.no_commits
        return Lineage(artifact=str(path.relative_to(root)),
                       git_revision=repo.scm.get_rev() if in_git else None,
                       dirty_code=_dirty(repo, code) if in_git else [], stages=stages,
                       raw_inputs=sorted(raw.values(), key=lambda r: r.path))


def _mark(record) -> str:
    return f"  STALE ({record.state})" if record.stale else ""


def _files(label: str, records: list[FileRecord], arrows: bool = False) -> list[str]:
    lines = []
    for i, r in enumerate(records):
        source = f"  <- {', '.join(r.produced_by)}" if arrows and r.produced_by else ""
        lines.append(f"  {label if i == 0 else '':8}{r.path}  md5 {r.md5 or '-'}{source}{_mark(r)}")
    return lines


def format_text(lineage: Lineage) -> str:
    revision = lineage.git_revision or "no commits"
    dirty = (f"; uncommitted changes in {', '.join(lineage.dirty_code)}"
             if lineage.dirty_code else "")
    lines = [f"lineage of {lineage.artifact}",
             f"code at git {revision}{dirty}",
             "STALE: something on disk differs from dvc.lock (marked below); run `dvc status`"
             if lineage.stale else "up to date: every file matches dvc.lock"]
    for stage in lineage.stages:
        flags = [] if stage.recorded else ["STALE (never recorded in dvc.lock)"]
        flags += ["STALE (command changed)"] if stage.command_changed else []
        lines += ["", f"stage {stage.name}" + "".join(f"  {f}" for f in flags),
                  f"  {'cmd':8}{stage.cmd}"]
        lines += _files("code", stage.code)
        for i, p in enumerate(stage.params):
            value = json.dumps(p.value, sort_keys=True)
            lines.append(f"  {'params' if i == 0 else '':8}{p.key} = {value}{_mark(p)}")
        for i, (key, value) in enumerate(sorted(stage.selected.items())):
            lines.append(f"  {'chosen' if i == 0 else '':8}{key} = {json.dumps(value)}  (search on val)")
        lines += _files("deps", stage.deps, arrows=True)
        lines += _files("outs", stage.outs)
    if lineage.raw_inputs:
        lines += ["", "raw inputs"] + _files("", lineage.raw_inputs, arrows=True)
    return "\n".join(lines)


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "lineage", help="show which raw files, code and settings an output was built from",
        description="Trace an output of the pipeline back through dvc.lock to the raw files, code and "
                    "config values it was built from, and say which of them changed since (docs/lineage.md).")
    parser.add_argument("artifact", help="an output path of the pipeline, e.g. "
                                         "results/models/knn/metrics.json")
    parser.add_argument("--json", action="store_true", help="machine-readable output")
    parser.set_defaults(func=_run)


def _run(args) -> int:
    try:
        lineage = trace(args.artifact)
    except NotAnArtifact as err:
        print(f"visrssi lineage: {err}", file=sys.stderr)
        return 2
    print(json.dumps(lineage.to_dict(), indent=2) if args.json else format_text(lineage))
    return 0
