"""`visrssi add-session` and `remove-session`: a recorded session in or out of the project in one step.

Adding copies the folder under `<raw_dir>/sessions/` (unless it is there already), tracks it with
`dvc add` and regenerates dvc.yaml, so that `dvc repro` (or `snakemake`) then builds it. Removing
untracks and deletes the folder and regenerates dvc.yaml, which also drops the session's dvc.lock
entries. Both print the files to commit. DVC cannot list the folders itself (see docs/scaling.md),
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


def add_session(folder: Path, root: Path = Path("."), session: str | None = None) -> Path:
    """Put `folder` in the project as session `session` (default: the folder's name), track it."""
    from dvc.repo import Repo  # DVC takes a second to import

    folder, root = Path(folder).resolve(), Path(root).resolve()
    if not (folder / "payloads.jsonl").is_file():
        raise SessionError(f"{folder}: no payloads.jsonl, so it is not a session folder "
                           "(docs/data-format.md lists what one holds)")
    session = session or folder.name
    if not re.fullmatch(SESSION_ID, session):
        raise SessionError(f"{session!r}: a session id may hold only letters, digits, '_' and '-'; "
                           "pass another with --id")
    target = _sessions_dir(root) / session
    if folder != target:
        if target.exists():
            raise SessionError(f"{target}: a session {session!r} exists already; "
                               "pass another id with --id, or remove it first")
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copytree(folder, target)
    with Repo(str(root)) as repo:
        repo.add(str(target))
    dvc_sync.sync(root=root)
    return target


def remove_session(session: str, root: Path = Path(".")) -> Path:
    """Untrack and delete session `session`'s folder and bring dvc.yaml and dvc.lock in step."""
    from dvc.repo import Repo

    root = Path(root).resolve()
    target = _sessions_dir(root) / session
    dvc_file = target.with_name(target.name + ".dvc")
    if not target.exists() and not dvc_file.exists():
        raise SessionError(f"{target}: no such session")
    if dvc_file.exists():
        with Repo(str(root)) as repo:
            repo.remove(str(dvc_file.relative_to(root)))
    shutil.rmtree(target, ignore_errors=True)
    dvc_sync.sync(root=root)
    return target


def register(subparsers) -> None:
    what = "copy a recorded session folder into the project, track it with DVC and bring dvc.yaml in step"
    add = subparsers.add_parser("add-session", help=what,
                                description=what[0].upper() + what[1:] + "; the next build includes it.")
    add.add_argument("folder", type=Path, help="the session folder (payloads.jsonl, session.json, images/)")
    add.add_argument("--id", dest="session", help="its session id (default: the folder's name)")
    add.set_defaults(func=_add)
    what = "untrack and delete a recorded session and bring dvc.yaml and dvc.lock in step"
    remove = subparsers.add_parser("remove-session", help=what,
                                   description=what[0].upper() + what[1:] + "; the next build leaves it out.")
    remove.add_argument("session", help="the session id (its folder name under <raw_dir>/sessions)")
    remove.set_defaults(func=_remove)


def _add(args) -> int:
    root = Path.cwd()
    try:
        target = add_session(args.folder, root, args.session)
    except SessionError as error:
        print(f"visrssi add-session: {error}", file=sys.stderr)
        return 1
    print(f"added session {target.name}; commit: git add {_to_commit(target, root)}\n"
          "then build it: dvc repro (or snakemake --cores all all)")
    return 0


def _remove(args) -> int:
    root = Path.cwd()
    try:
        target = remove_session(args.session, root)
    except SessionError as error:
        print(f"visrssi remove-session: {error}", file=sys.stderr)
        return 1
    print(f"removed session {target.name}; commit: git add -A {_to_commit(target, root)} "
          f"{target.with_name(target.name + '.dvc').relative_to(root)}\n"
          "then rebuild what spans sessions: dvc repro (or snakemake --cores all all)")
    return 0
