"""A DVC stage runs its one Snakemake job as `snakemake` would, and leaves Snakemake its record.

On a copy of the radio-only build (made by `snakemake`), DVC reruns a few stages by force: a model
trained with one thread (its bytes depend on the BLAS and OpenMP thread variables Snakemake sets)
and a per-session job. Each must run that job and no other, from the plan that `snakemake` left
(without planning the workflow again), write the same bytes as Snakemake did, and leave both tools
clean; a changed input or setting is then caught by both, and makes a stage plan again.
"""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from visrssi.core.config import validate
from visrssi.models.families import family
from visrssi.provenance.dvc_yaml import expand_stages, stage_outputs
from visrssi.provenance.job_plan import PLAN_DIR, SOURCES, planned_job
from visrssi.testing.project import (NOTHING_TO_DO, TIMINGS, built_copy, changed_by_dvc, dag, dvc_is_clean,
                                     planned_by_snakemake, ran, run)


pytestmark = pytest.mark.e2e
STAGES = ("train@mlp", "window@s01")
MODEL_RULES = ("train", "fit")  # the networks' and the other models' jobs


def outputs(root: Path, stage: str) -> list[str]:
    return stage_outputs(expand_stages(yaml.safe_load((root / "dvc.yaml").read_text()))[stage])


@pytest.fixture(scope="module")
def rerun(radio_run, tmp_path_factory) -> dict:
    root = built_copy(radio_run, tmp_path_factory.mktemp("run_job") / "project")
    run(["visrssi", "dvc-sync"], root)  # the plan names the project's own paths: a copy plans anew
    # a job's benchmark file is results/benchmarks/<rule>/<wildcard value, or the rule>.tsv
    jobs = {j.rule if Path(j.benchmark).stem == j.rule else f"{j.rule}@{Path(j.benchmark).stem}": j
            for j in dag(root)}
    plan = (root / PLAN_DIR / SOURCES).stat().st_mtime_ns
    snakemake_logs = set((root / ".snakemake" / "log").iterdir())
    ran_jobs = ran(root, ["dvc", "repro", "--force", "--single-item", *STAGES])
    return {"root": root, "jobs": jobs, "ran": ran_jobs,
            "planned_again": (root / PLAN_DIR / SOURCES).stat().st_mtime_ns != plan,
            "snakemake_started": set((root / ".snakemake" / "log").iterdir()) != snakemake_logs,
            "dry_run": run(["snakemake", "-n", "all"], root).stdout, "clean": dvc_is_clean(root)}


def test_a_stage_runs_exactly_its_one_job(rerun):
    assert rerun["ran"] == {rerun["jobs"][stage].benchmark for stage in STAGES}


def test_the_stages_ran_from_the_plan_without_starting_snakemake(rerun):
    assert not rerun["planned_again"] and not rerun["snakemake_started"]


def test_its_outputs_are_the_bytes_snakemake_wrote(rerun, radio_run):
    for stage in STAGES:
        for path in outputs(rerun["root"], stage):
            if not path.endswith(TIMINGS):
                assert (rerun["root"] / path).read_bytes() == radio_run.path(path).read_bytes(), path


def test_afterwards_both_tools_are_clean(rerun):
    assert NOTHING_TO_DO in rerun["dry_run"]
    assert rerun["clean"]


def test_a_pretraining_setting_reruns_the_networks_only(rerun):
    # on the clean build (above), before the test below changes an input
    root = rerun["root"]
    config = root / "config.yaml"
    original = config.read_text()
    written = yaml.safe_load(original)
    written.setdefault("pretrain", {})["max_epochs"] = validate(written)["pretrain"]["max_epochs"] + 1
    config.write_text(yaml.safe_dump(written, sort_keys=False))
    planned = planned_by_snakemake(root)
    config.write_text(original)
    models = {name.split("@")[1] for name in rerun["jobs"] if name.split("@")[0] in MODEL_RULES}
    assert {"knn", "mlp"} <= models
    assert {name.split("@")[1] for name in planned if name.split("@")[0] in MODEL_RULES} == \
        {m for m in models if family(m).kind == "neural"}
    assert any(name.startswith("ablation@") for name in planned)  # radio.yaml's ablation model is the MLP


def test_a_changed_setting_or_input_is_caught_by_both_tools(rerun):
    root = rerun["root"]
    config = root / "config.yaml"
    written = yaml.safe_load(config.read_text())
    written["train"]["max_epochs"] += 1
    config.write_text(yaml.safe_dump(written, sort_keys=False))
    assert "train@mlp" in planned_by_snakemake(root) & changed_by_dvc(root)
    assert "window@s01" not in planned_by_snakemake(root) | changed_by_dvc(root)
    # the stage that DVC reruns for it runs the job with the new value: the plan is made again
    train = planned_job(root, "train", outputs(root, "train@mlp"))
    assert train.script["params"].settings["train.max_epochs"] == written["train"]["max_epochs"]
    written["train"]["max_epochs"] -= 1
    config.write_text(yaml.safe_dump(written, sort_keys=False))

    readings = "results/readings/s01.parquet"
    readers = {name for name, job in rerun["jobs"].items() if readings in job.inputs}
    assert readers and "train@mlp" not in readers
    (root / readings).write_bytes((root / readings).read_bytes() + b"\0")
    assert readers <= planned_by_snakemake(root) & changed_by_dvc(root)
    assert "train@mlp" not in changed_by_dvc(root)
