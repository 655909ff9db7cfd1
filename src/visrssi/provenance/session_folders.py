"""`visrssi add-session` and `remove-session`: recorded sessions in or out of the project in one step.

Adding copies each folder under `<raw_dir>/sessions/` (unless it is there already), tracks them with
one `dvc add` and regenerates dvc.yaml once, so that `dvc repro` (or `snakemake`) then builds them.
Removing untracks and deletes the folders and what the sessions' own jobs wrote (their outputs, logs
and benchmarks, as the DAG names them), and regenerates dvc.yaml, which also drops the sessions'
dvc.lock entries. Both print the files to commit. DVC cannot list the folders itself (see docs/scaling.md),
so dvc.yaml's per-session stages name the sessions; this is the step that keeps that list right.
"""

from __future__ import annotations

import re
import shutil
import sys
from pathlib import Path

from visrssi.contract.sessions import SESSION_ID, SessionListSettings
from visrssi.core import config as visrssi_config
from visrssi.provenance import dvc_sync
from visrssi.provenance.dag import snakemake_jobs


class SessionError(ValueError):
    """The session cannot be added or removed; the message names the folder and the fix."""


def _sessions_dir(root: Path) -> Path:
    settings = SessionListSettings.from_config(visrssi_config.load(root / "config.yaml"))
    if settings.source != "recorded":
        raise SessionError("config.yaml has source: twin, whose sessions come from twin.sessions; "
                           "set source: recorded to add recorded sessions")
    return root / settings.raw_dir / "sessions"


def _to_commit(folder: Path, root: Path) -> str:
    dvc_file = folder.with_name(folder.name + ".dvc")
    files = [dvc_file, folder.parent / ".gitignore", root / "dvc.yaml", root / "dvc.lock"]
    return " ".join(str(f.relative_to(root)) for f in files if f.exists())


def _checked_target(folder: Path, sessions_dir: Path, session: str) -> Path:
    """Where `folder` goes as session `session`; raise SessionError naming what is wrong with it."""
    if not (folder / "payloads.jsonl").is_file():
        raise SessionError(f"{folder}: no payloads.jsonl, so it is not a session folder "
                           "(docs/data-format.md lists what one holds)")
    if not re.fullmatch(SESSION_ID, session):
        raise SessionError(f"{session!r}: a session id may hold only letters, digits, '_' and '-'; "
                           "pass another with --id")
    target = sessions_dir / session
    if folder != target and target.exists():
        raise SessionError(f"{target}: a session {session!r} exists already; "
                           "pass another id with --id, or remove it first")
    return target


def add_sessions(folders: list[Path], root: Path = Path("."), session: str | None = None) -> list[Path]:
    """Put each folder in the project as a session named after it (or `session`, for one folder),
    track them with one `dvc add` and bring dvc.yaml in step once. Every folder is checked before
    any is copied, so a bad one adds none."""
    from dvc.repo import Repo  # DVC takes a second to import

    root = Path(root).resolve()
    folders = [Path(f).resolve() for f in folders]
    if session and len(folders) > 1:
        raise SessionError(f"--id names one session, but {len(folders)} folders were given; "
                           "add them one at a time, or name each folder as its session")
    sessions_dir = _sessions_dir(root)
    targets = [_checked_target(f, sessions_dir, session or f.name) for f in folders]
    if len(set(targets)) < len(targets):
        raise SessionError("two of the folders have the same name, so they would be one session; "
                           "rename one, or add it on its own with --id")
    for folder, target in zip(folders, targets):
        if folder != target:
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copytree(folder, target)
    with Repo(str(root)) as repo:
        repo.add([str(t) for t in targets])
    dvc_sync.sync(root=root)
    return targets


def session_results(root: Path, sessions: set[str]) -> list[Path]:
    """The files the sessions' own jobs wrote (outputs, logs, benchmarks), as the DAG names them."""
    jobs = snakemake_jobs(root)
    paths = {root / p for job in jobs if job.wildcards.get("session") in sessions
             for p in job.outputs + job.records}
    return sorted(p for p in paths if p.exists())


def remove_sessions(sessions: list[str], root: Path = Path(".")) -> list[Path]:
    """Untrack and delete the sessions' folders and their jobs' results, then bring dvc.yaml and
    dvc.lock in step once. Every session is checked before any is touched."""
    from dvc.repo import Repo

    root = Path(root).resolve()
    sessions_dir = _sessions_dir(root)
    targets = [sessions_dir / s for s in sessions]
    for target in targets:
        if not target.exists() and not target.with_name(target.name + ".dvc").exists():
            raise SessionError(f"{target}: no such session")
    results = session_results(root, set(sessions))  # before the folders go: the DAG still has them
    dvc_files = [t.with_name(t.name + ".dvc") for t in targets]
    with Repo(str(root)) as repo:
        for dvc_file in dvc_files:
            if dvc_file.exists():
                repo.remove(str(dvc_file.relative_to(root)))
    for path in targets + results:
        if path.is_dir():
            shutil.rmtree(path)
        elif path.exists():
            path.unlink()
    dvc_sync.sync(root=root)
    return targets


def register(subparsers) -> None:
    what = "copy recorded session folders into the project, track them with DVC and bring dvc.yaml in step"
    add = subparsers.add_parser("add-session", help=what,
                                description=what[0].upper() + what[1:] + "; the next build includes them.")
    add.add_argument("folders", type=Path, nargs="+", metavar="folder",
                     help="a session folder (payloads.jsonl, session.json, images/); several at once")
    add.add_argument("--id", dest="session", help="its session id, for one folder (default: the folder's name)")
    add.set_defaults(func=_add)
    what = "untrack and delete recorded sessions and their results, and bring dvc.yaml and dvc.lock in step"
    remove = subparsers.add_parser("remove-session", help=what,
                                   description=what[0].upper() + what[1:] + "; the next build leaves them out.")
    remove.add_argument("sessions", nargs="+", metavar="session",
                        help="a session id (its folder name under <raw_dir>/sessions); several at once")
    remove.set_defaults(func=_remove)


def _add(args) -> int:
    root = Path.cwd()
    try:
        targets = add_sessions(args.folders, root, args.session)
    except SessionError as error:
        print(f"visrssi add-session: {error}", file=sys.stderr)
        return 1
    files = " ".join(_to_commit(t, root) for t in targets)
    print(f"added {len(targets)} session(s): {', '.join(t.name for t in targets)}; commit: git add {files}\n"
          "then build them: dvc repro (or snakemake --cores all all)")
    return 0


def _remove(args) -> int:
    root = Path.cwd()
    try:
        targets = remove_sessions(args.sessions, root)
    except SessionError as error:
        print(f"visrssi remove-session: {error}", file=sys.stderr)
        return 1
    dvc_files = " ".join(str(t.with_name(t.name + ".dvc").relative_to(root)) for t in targets)
    print(f"removed {len(targets)} session(s) and their results: {', '.join(t.name for t in targets)}; "
          f"commit: git add -A {_to_commit(targets[0], root)} {dvc_files}\n"
          "then rebuild what spans sessions: dvc repro (or snakemake --cores all all)")
    return 0
