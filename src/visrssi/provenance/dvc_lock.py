"""Keep dvc.lock in step with what Snakemake built, and free of stages dvc.yaml no longer has."""

from __future__ import annotations

import sys
from pathlib import Path

import yaml

from visrssi.provenance.code_digests import CODE_STAGE, write_digests
from visrssi.provenance.dvc_yaml import GUARD_STAGE, expand_stages, stage_files, stage_name


def commit_built(dag_jobs, root: Path = Path(".")) -> None:
    """Record the finished jobs of a Snakemake run in dvc.lock, as `dvc commit --force` would.

    Called from the Snakefile's `onsuccess`, so that after `snakemake` DVC sees exactly what was
    built. Stages DVC runs itself run no hooks (`visrssi run-job`), so this never runs inside `dvc repro`.
    """
    if not (root / ".dvc").is_dir() or not (root / "dvc.yaml").is_file():
        return
    stages = expand_stages(yaml.safe_load((root / "dvc.yaml").read_text()))
    if CODE_STAGE in stages:  # the jobs ran the code as it is now, and their stages read its digests
        write_digests(root)
    names = set()
    for job in dag_jobs:
        name = stage_name(job.rule.name, dict(job.wildcards_dict))
        if name in stages and all((root / p).exists() for p in stage_files(stages[name])):
            names.add(name)
    if not names:
        return
    if GUARD_STAGE in stages:  # the run's onstart synced dvc.yaml: the session list is in step
        names.add(GUARD_STAGE)
    if CODE_STAGE in stages:
        names.add(CODE_STAGE)
    try:
        commit_stages(root, names)
    except Exception as error:  # the run itself succeeded; only the lock lags, so warn, don't fail
        print(f"VisRSSI: recording the run in dvc.lock failed, so it lags behind: {error}\n"
              "Run `dvc commit --force` to record it.", file=sys.stderr)


def commit_stages(root: Path, names: set[str]) -> None:
    """`dvc commit --force --no-relink` of the named stages, parsing and writing dvc.lock once.

    The CLI handles each target on its own, re-reading dvc.yaml and rewriting dvc.lock every time
    (about 1 s per stage here), which made the hook cost more than the jobs of a small run.
    --no-relink leaves the workspace files alone: relinking rewrites them in DVC's order, and a dep
    rewritten after its consumer's outputs looks newer to Snakemake, which would rerun it.
    """
    from dvc.repo import Repo, lock_repo  # DVC takes a second to import; only this hook needs it

    with Repo(str(root)) as repo, lock_repo(repo):
        chosen = [stage for stage in repo.index.stages if stage.addressing in names]
        for stage in chosen:
            stage.save()
            stage.commit(relink=False)
        for dvcfile in {stage.dvcfile.path: stage.dvcfile for stage in chosen}.values():
            dvcfile.dump_stages([s for s in chosen if s.dvcfile.path == dvcfile.path],
                                update_pipeline=False)


def prune_lock(root: Path, stage_names: set[str]) -> None:
    """Drop the dvc.lock entries of stages that dvc.yaml no longer has (e.g. a removed session).

    DVC keeps such entries forever; without them dvc.lock describes exactly the current pipeline.
    """
    path = root / "dvc.lock"
    if not path.is_file():
        return
    lock = yaml.safe_load(path.read_text()) or {}
    stages = lock.get("stages", {})
    kept = {name: entry for name, entry in stages.items() if name in stage_names}
    if kept != stages:
        path.write_text(yaml.safe_dump({**lock, "stages": kept}, sort_keys=False, width=100))
