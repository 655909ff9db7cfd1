"""dvc.yaml mirrors the Snakefile, and dvc.lock follows what Snakemake built."""

import shutil

import pytest
import yaml

from visrssi.provenance import dag, dvc_sync, dvc_yaml
from visrssi.provenance.code_digests import CODE_STAGE, digest_path
from visrssi.testing.project import REPO_ROOT, project_copy, run


def test_dvc_yaml_is_in_step_with_the_snakefile():
    assert dvc_sync.sync(check=True, root=REPO_ROOT), "dvc.yaml drifted from the Snakefile: run `visrssi dvc-sync`"


def test_every_rule_is_a_stage_with_the_rule_outputs_and_params():
    document = yaml.safe_load((REPO_ROOT / "dvc.yaml").read_text())
    jobs = dag.snakemake_jobs(REPO_ROOT)
    assert {j.rule for j in jobs} | {dvc_yaml.GUARD_STAGE, CODE_STAGE} == set(document["stages"])
    stages = dvc_yaml.expand_stages(document)
    written = yaml.safe_load((REPO_ROOT / "config.yaml").read_text())
    for job in jobs:
        stage = stages[dvc_yaml.stage_name(job.rule, job.wildcards)]
        assert sorted(dvc_yaml.stage_outputs(stage)) == sorted(job.outputs)
        assert set(job.inputs) <= set(stage["deps"])
        assert job.script in stage["deps"] and digest_path(job.script) in stage["deps"]
        params = [p for entry in stage.get("params", []) for p in entry["config.yaml"]]
        assert params in [dvc_yaml.tracked_params(job, written, cut) for cut in dvc_yaml.CUTS]
        assert stage["cmd"].split(" -- ")[1].split("  # deps ")[0].split() == job.outputs


def test_drift_is_detected(tmp_path):
    root = project_copy(tmp_path)
    assert dvc_sync.sync(check=True, root=root)
    rules = root / "workflow" / "rules" / "parse.smk"
    rules.write_text(rules.read_text().replace('settings=settings_of(ParseSettings)',
                                               'settings=settings_of(ParseSettings, TwinSiteSettings)'))
    assert not dvc_sync.sync(check=True, root=root)
    result = run([shutil.which("visrssi") or "visrssi", "dvc-sync", "--check"], root, check=False)
    assert result.returncode == 1 and "out of step" in result.stderr


def test_wildcard_values_are_templated_only_as_whole_names():
    job = dag.Job(rule="train", wildcards={"model": "lstm"},
                       inputs=["results/dataset/train.parquet", "results/models/bilstm/x"],
                       outputs=["results/models/lstm/model.pt", "results/models/lstm/metrics.json"],
                       directories=set(), params=["models.lstm", "train"], script=None)
    body = dvc_yaml.build_dvc_yaml([job])["stages"]["train"]
    assert body["foreach"] == ["lstm"]
    assert body["do"]["deps"] == ["results/dataset/train.parquet", "results/models/bilstm/x"]
    assert dvc_yaml.stage_outputs(body["do"]) == ["results/models/${item}/model.pt",
                                                  "results/models/${item}/metrics.json"]
    assert body["do"]["params"] == [{"config.yaml": ["models.${item}", "train"]}]


def test_code_paths_stay_whole_when_a_wildcard_value_names_a_script():
    jobs = [dag.Job(rule="parse", wildcards={"session": s}, inputs=[f"raw/{s}.jsonl"],
                    outputs=[f"out/{s}.parquet"], directories=set(), params=[],
                    script="workflow/scripts/parse.py", code=["src/visrssi/parse/run.py"])
            for s in ("parse", "s02")]
    document = dvc_yaml.build_dvc_yaml(jobs, root=REPO_ROOT)
    # the modules are one digest file, which the code stage writes
    assert document["stages"]["parse"]["do"]["deps"] == [
        "raw/${item}.jsonl", "workflow/scripts/parse.py", "results/code/parse.md5"]
    assert "results/code/parse.md5" in document["stages"][CODE_STAGE]["outs"]


def test_a_rule_script_outside_the_scripts_folder_is_refused():
    job = dag.Job(rule="parse", wildcards={}, inputs=[], outputs=["out.parquet"], directories=set(),
                  params=[], script="elsewhere/parse.py")
    with pytest.raises(ValueError, match="elsewhere/parse.py"):
        dvc_yaml.build_dvc_yaml([job], root=REPO_ROOT)


def test_jobs_that_differ_beyond_their_wildcards_are_refused():
    make = lambda s, extra: dag.Job(  # noqa: E731
        rule="parse", wildcards={"session": s}, inputs=[f"raw/{s}.jsonl", *extra],
        outputs=[f"out/{s}.parquet"], directories=set(), params=[], script=None)
    with pytest.raises(ValueError, match="rule parse"):
        dvc_yaml.build_dvc_yaml([make("s01", []), make("s02", ["raw/extra"])])


def test_only_params_written_in_config_yaml_are_tracked():
    job = dag.Job(rule="train", wildcards={"model": "knn"}, inputs=[], outputs=["m/knn.pt"],
                       directories=set(), script=None,
                       params=["models.knn", "train", "twin.sessions", "twin.seed"])
    written = {"models": {"knn": {"window_s": 1}}, "twin": {"seed": 7}}
    # DVC refuses params missing from the file; `twin` as a whole would hold twin.sessions
    assert dvc_yaml.tracked_params(job, written) == ["models.knn", "twin.seed"]
    assert dvc_yaml.tracked_params(job, written, cut="after") == ["models.knn", "twin.seed"]
    assert dvc_yaml.tracked_params(job, written, cut="before") == ["models", "twin.seed"]


def test_jobs_reading_other_keys_of_their_own_section_track_that_section(tmp_path):
    make = lambda model, keys: dag.Job(  # noqa: E731
        rule="train", wildcards={"model": model}, inputs=[], outputs=[f"m/{model}.pt"], directories=set(),
        script=None, params=[f"models.{model}.{key}" for key in keys] + ["train.seed"])
    (tmp_path / "config.yaml").write_text("models: {knn: {window_s: 1}, mlp: {window_s: 3, hidden: 128}}\n"
                                          "train: {seed: 0}\n")
    jobs = [make("knn", ["window_s", "weights"]), make("mlp", ["window_s", "hidden", "lr"])]
    body = dvc_yaml.build_dvc_yaml(jobs, root=tmp_path)["stages"]["train"]["do"]
    # per model, not all of `models`: editing the MLP must not rerun KNN
    assert body["params"] == [{"config.yaml": ["models.${item}", "train.seed"]}]


def test_the_guard_stage_depends_on_what_sets_the_session_list():
    twin = {"source": "twin", "twin": {"sessions": 3}}
    assert dvc_yaml.guard_stage(twin)["params"] == [{"config.yaml": ["twin.sessions"]}]
    # left to its default, twin.sessions reaches DVC only as a change of the whole file
    assert dvc_yaml.guard_stage({"source": "twin"})["deps"] == ["config.yaml"]
    recorded = {"source": "recorded", "raw_dir": "elsewhere/raw"}
    assert dvc_yaml.guard_stage(recorded)["deps"] == ["elsewhere/raw/sessions"]
    assert all(dvc_yaml.guard_stage(c)["cmd"] == "visrssi dvc-sync --check" for c in (twin, recorded))
    assert not any({"outs", "metrics", "plots"} & set(dvc_yaml.guard_stage(c)) for c in (twin, recorded))
