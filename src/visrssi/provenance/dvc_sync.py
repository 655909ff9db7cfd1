"""`visrssi dvc-sync`: regenerate dvc.yaml from the Snakemake DAG and drop what dvc.lock no longer needs.

The Snakefile is the source of truth: visrssi.provenance.dag reads its jobs, visrssi.provenance.dvc_yaml turns them into
stages, visrssi.provenance.dvc_lock keeps the lock in step.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from visrssi.provenance.code_digests import write_digests
from visrssi.provenance.dag import jobs_of, loaded_workflow
from visrssi.provenance.dvc_lock import prune_lock
from visrssi.provenance.dvc_yaml import build_dvc_yaml, expand_stages, render
from visrssi.provenance.job_plan import write_plan

OUT_OF_STEP = ("dvc.yaml is out of step with the Snakefile (sessions added or removed, or a config "
               "key written for the first time, since the last sync): run `visrssi dvc-sync`, then "
               "`dvc repro` again")


def sync(check: bool = False, root: Path = Path(".")) -> bool:
    """Regenerate dvc.yaml from the Snakefile; with check=True only report drift.

    It also writes the code digests, so that a stage run on its own (`dvc repro --single-item`)
    finds the digest it depends on in a project where the code stage has not run yet, and the
    plan of each job that its stage's `visrssi run-job` runs (visrssi.provenance.job_plan).
    """
    root = Path(root).resolve()
    with loaded_workflow(root) as workflow:
        jobs = jobs_of(workflow, root)
        write_plan(workflow, root)
    document = build_dvc_yaml(jobs, root)
    text = render(document)
    path = root / "dvc.yaml"
    current = path.read_text() if path.exists() else ""
    if check:
        return current == text
    if text != current:
        path.write_text(text)
    write_digests(root)
    prune_lock(root, set(expand_stages(document)))
    return True


def keep_in_step(root: Path = Path(".")) -> None:
    """Regenerate dvc.yaml before Snakemake runs jobs, so that a session added or removed since
    (a new `dvc add`-ed folder, a changed twin.sessions) reaches DVC without a manual step.

    Called from the Snakefile's `onstart`. It runs `visrssi dvc-sync` in a subprocess because
    building a second DAG inside the running workflow would disturb Snakemake's global state.
    """
    if not (root / ".dvc").is_dir():
        return
    command = [sys.executable, "-m", "visrssi.cli", "dvc-sync"]
    result = subprocess.run(command, cwd=root, capture_output=True, text=True)
    if result.returncode != 0:
        print(f"VisRSSI: `visrssi dvc-sync` failed, so dvc.yaml may lag behind:\n{result.stderr}",
              file=sys.stderr)


def register(subparsers) -> None:
    what = "regenerate dvc.yaml from the Snakemake workflow, so `dvc repro` and `dvc status` see its stages"
    parser = subparsers.add_parser("dvc-sync", help=what, description=what[0].upper() + what[1:] + " (docs/lineage.md).")
    parser.add_argument("--check", action="store_true",
                        help="exit 1 if dvc.yaml differs from what the Snakefile implies")
    parser.set_defaults(func=_run)


def _run(args) -> int:
    # like git, dvc and snakemake, act on the project in the current directory
    in_step = sync(check=args.check, root=Path.cwd())
    if args.check and not in_step:
        print(OUT_OF_STEP, file=sys.stderr)
        return 1
    return 0
