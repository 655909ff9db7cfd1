"""Sessions come and go, settings change: each tool reruns only what changed, and the two agree.

One copy of the radio-only tiny build (tests/configs/radio.yaml: the story is about which jobs run,
not about SfM) goes through the whole story, so the suite pays for a single extra session: slimmed
from three models to two (through the local profile), a third session that `dvc repro` refuses
before a sync, then added with Snakemake, removed again with DVC, a training setting changed with
DVC, then pushed and pulled into a clone.
Which jobs ran is read from the benchmark files Snakemake writes for every job, whichever tool
started it; which jobs should have run is derived from the DAG, never listed by hand.
"""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from visrssi.core.config import merge
from visrssi.models.catalogue import MODELS
from visrssi.testing.project import (NOTHING_TO_DO, DagJob, benchmarks, built_copy, dag, dvc_is_clean, ran, run,
                                     with_downstream)


pytestmark = pytest.mark.e2e

KEPT_MODELS = list(MODELS)[:2]
SLIM = {"models": {name: {"enabled": False} for name in list(MODELS)[2:]},
        "evaluate": {"ablation_model": KEPT_MODELS[0], "ablation_percents": [100]}}


def set_config(root: Path, changes: dict) -> None:
    path = root / "config.yaml"
    path.write_text(yaml.safe_dump(merge(yaml.safe_load(path.read_text()), changes), sort_keys=False))


@pytest.fixture(scope="module")
def story(radio_run, tmp_path_factory) -> dict:
    base = tmp_path_factory.mktemp("incremental")
    root = built_copy(radio_run, base / "project")
    log: dict = {"root": root}
    sessions = len({j.session for j in dag(root) if j.session})

    set_config(root, SLIM)
    log["profile_run"] = (ran(root, ["snakemake", "--profile", "profiles/local", "all"]), dag(root))
    log["clean_after_snakemake"] = dvc_is_clean(root)
    log["ran_by_noop_repro"] = ran(root, ["dvc", "repro"])

    new = f"s{sessions + 1:02d}"
    set_config(root, {"twin": {"sessions": sessions + 1}})
    before = benchmarks(root)
    log["repro_before_sync"] = (run(["dvc", "repro"], root, check=False), benchmarks(root) == before)
    grown = dag(root)
    log["add"] = (ran(root, ["snakemake", "--cores", "2", "all"]), grown, new)
    log["clean_after_add"] = dvc_is_clean(root)

    set_config(root, {"twin": {"sessions": sessions}})
    run(["visrssi", "dvc-sync"], root)
    log["remove"] = (ran(root, ["dvc", "repro"]), grown, new)
    log["dry_run_after_remove"] = run(["snakemake", "-n", "all"], root).stdout
    log["lock_after_remove"] = (root / "dvc.lock").read_text()

    # the kept models are no networks: of `train` they read the seeds only (a newly written key
    # reaches DVC with the sync)
    config = yaml.safe_load((root / "config.yaml").read_text())
    set_config(root, {"train": {"seed": config["train"].get("seed", 0) + 1}})
    run(["visrssi", "dvc-sync"], root)
    log["train_param"] = (ran(root, ["dvc", "repro"]), dag(root))
    log["dry_run_after_param"] = run(["snakemake", "-n", "all"], root).stdout
    log["clean_after_param"] = dvc_is_clean(root)
    return log


def test_a_run_through_the_local_profile_builds_and_records_in_dvc(story):
    # slimming the model list reruns the report jobs and no session's job; the run commits them
    ran_jobs, jobs = story["profile_run"]
    assert {j.benchmark for j in jobs if j.rule == "report_models"} <= ran_jobs
    assert not ran_jobs & {j.benchmark for j in jobs if j.session}
    assert story["clean_after_snakemake"]


def test_after_snakemake_dvc_repro_runs_nothing(story):
    assert story["ran_by_noop_repro"] == set()


def test_adding_a_session_runs_its_jobs_and_the_cross_session_ones_only(story):
    ran_jobs, jobs, new = story["add"]
    expected = with_downstream(jobs, {j for j in jobs if j.session == new})
    assert ran_jobs == {j.benchmark for j in expected}
    # the check means something: the new session's own chain and the shared tail both ran
    assert {j.rule for j in expected if j.session == new} == {j.rule for j in jobs if j.session}
    assert any(j.session is None for j in expected)
    assert not any(j.session not in (None, new) for j in expected)
    assert story["clean_after_add"]


def test_dvc_repro_before_the_sync_of_a_new_session_fails_loudly_and_builds_nothing(story):
    # dvc.yaml still lists the old sessions: without the guard stage DVC would call it up to date
    result, nothing_ran = story["repro_before_sync"]
    assert result.returncode != 0
    assert "run `visrssi dvc-sync`" in result.stderr
    assert nothing_ran


def consumers(jobs: list[DagJob], seeds: set[DagJob]) -> set[DagJob]:
    made = set().union(*(j.outputs for j in seeds))
    return {j for j in jobs if j not in seeds and j.inputs & made}


# DVC compares contents: a stage downstream of a rerun stays put when its deps come out identical,
# so a DVC run is bounded by the direct consumers of the change below and by the DAG's closure above.
def test_removing_a_session_with_dvc_reruns_only_the_cross_session_jobs(story):
    ran_jobs, jobs, gone = story["remove"]
    removed = {j for j in jobs if j.session == gone}
    assert {j.benchmark for j in consumers(jobs, removed)} <= ran_jobs
    assert ran_jobs <= {j.benchmark for j in with_downstream(jobs, removed) if j.session is None}
    assert NOTHING_TO_DO in story["dry_run_after_remove"]
    assert f"@{gone}" not in story["lock_after_remove"]


def test_a_training_setting_reruns_training_evaluation_and_report_only(story):
    ran_jobs, jobs = story["train_param"]
    reads_train = {j for j in jobs if any(p == "train" or p.startswith("train.") for p in j.params)}
    expected = with_downstream(jobs, reads_train)
    assert reads_train and {j.benchmark for j in reads_train} <= ran_jobs <= {j.benchmark for j in expected}
    assert not any(j.session for j in expected)
    assert not any(o.startswith(("results/split/", "results/normalized/", "results/dataset/"))
                   for j in expected for o in j.outputs)
    assert NOTHING_TO_DO in story["dry_run_after_param"]
    assert story["clean_after_param"]


def test_push_and_pull_restore_every_artifact_without_recompute(story):
    root = story["root"]
    git = ["git", "-c", "user.name=test", "-c", "user.email=test@example.invalid"]
    run(["git", "add", "-A"], root)
    run([*git, "commit", "-qm", "built"], root)
    run(["dvc", "push"], root)
    clone = root.parent / "clone"
    run(["git", "clone", "-q", str(root), str(clone)], root.parent)
    run(["dvc", "pull"], clone)
    assert dvc_is_clean(clone)
    metrics = f"results/models/{KEPT_MODELS[0]}/metrics.json"
    assert (clone / metrics).read_bytes() == (root / metrics).read_bytes()
    # the pull sets file times in no particular order; --touch puts them back in DAG order
    run(["snakemake", "--touch", "--cores", "1", "all"], clone)
    assert NOTHING_TO_DO in run(["snakemake", "-n", "all"], clone).stdout
    assert not (clone / "results" / "benchmarks").exists()  # no job ran in the clone
