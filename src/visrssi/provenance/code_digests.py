"""`visrssi code-digests`: one small file per rule script naming the code it runs, which DVC tracks.

Snakemake takes a script's package modules as the input `code` (visrssi.provenance.code_deps). Listed
as DVC deps, those 30-45 files per stage made dvc.lock hold every stage's files with their hashes
(1.9 MiB at 99 sessions), and DVC parses and rewrites the whole lock around each stage it runs.
Instead one DVC-only stage, CODE_STAGE, depends on the package and the scripts as two folders and
writes DIGEST_DIR/<script>.md5: the md5 and path of each module that script runs, as `md5sum` prints
them. A job's stage depends on its script's digest file, so an edited module changes the digests of
exactly the scripts that import it, and DVC reruns exactly their stages. Until CODE_STAGE has run,
`dvc status` names it alone. `visrssi dvc-sync` and Snakemake's record of a run write them too.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

from visrssi.provenance.code_deps import module_deps, package_source, relative

CODE_STAGE = "code_digests"
CODE_CMD = "visrssi code-digests"
SCRIPTS_DIR = "workflow/scripts"
DIGEST_DIR = "results/code"


def digest_path(script: str | Path) -> str:
    """The digest file of a rule script (relative to the project)."""
    return f"{DIGEST_DIR}/{Path(script).stem}.md5"


def scripts(root: Path) -> list[str]:
    """The project's rule scripts, relative to it: every rule's `script:` lies in SCRIPTS_DIR."""
    return sorted(f"{SCRIPTS_DIR}/{p.name}" for p in (root / SCRIPTS_DIR).glob("*.py"))


def digest(script: Path, root: Path) -> str:
    """The digest file's text: `md5  path` of each package module the script runs."""
    package_dir = package_source(root).resolve()
    lines = [f"{hashlib.md5(m.read_bytes()).hexdigest()}  {relative(m, root)}\n"
             for m in module_deps(script, package_dir)]
    return "".join(lines)


def read_digest(path: Path) -> dict[str, str]:
    """Module path -> md5, as a digest file lists them."""
    return {name: md5 for md5, name in (line.split("  ", 1) for line in path.read_text().splitlines())}


def write_digests(root: Path = Path(".")) -> None:
    """Write every script's digest, leaving unchanged ones untouched, and drop those of scripts gone."""
    root = Path(root).resolve()
    folder = root / DIGEST_DIR
    folder.mkdir(parents=True, exist_ok=True)
    wanted = {}
    for script in scripts(root):
        wanted[root / digest_path(script)] = digest(root / script, root)
    for path, text in wanted.items():
        if not path.is_file() or path.read_text() != text:
            path.write_text(text)
    for path in folder.glob("*.md5"):
        if path not in wanted:
            path.unlink()


def code_stage(root: Path, used: set[str]) -> dict:
    """The dvc.yaml body of CODE_STAGE. `used` are the jobs' scripts, which must lie in SCRIPTS_DIR."""
    listed = scripts(root)
    outside = sorted(used - set(listed))
    if outside:
        raise ValueError(f"rule scripts outside {SCRIPTS_DIR}/: {', '.join(outside)}; move them "
                         f"there, where the DVC stage {CODE_STAGE} reads the scripts")
    package = relative(package_source(root).resolve(), Path(root).resolve())
    # cached like every other output, so that `dvc pull` in a fresh clone restores them and the
    # clone's status is clean (git ignores results/)
    return {"cmd": CODE_CMD, "deps": [package, SCRIPTS_DIR], "outs": [digest_path(s) for s in listed]}


def register(subparsers) -> None:
    what = "write the digest of the code each rule script runs (the command of the DVC stage code_digests)"
    parser = subparsers.add_parser("code-digests", help=what,
                                   description=what[0].upper() + what[1:] + " (docs/lineage.md).")
    parser.set_defaults(func=lambda args: write_digests(Path.cwd()))
