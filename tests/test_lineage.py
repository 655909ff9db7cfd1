"""`visrssi lineage`: from an artifact back to the raw inputs, with the lock's hashes and STALE flags."""

import json
import shutil

import pytest
import yaml

from visrssi.provenance import lineage
from visrssi.testing.project import built_copy, run


VISRSSI = shutil.which("visrssi") or "visrssi"


def lock_entry(root, stage):
    return yaml.safe_load((root / "dvc.lock").read_text())["stages"][stage]


def lock_md5(root, stage, kind, path):
    return next(e["md5"] for e in lock_entry(root, stage)[kind] if e["path"] == path)


@pytest.fixture
def tracked_folder(tmp_path):
    """A two-stage DVC project over a `dvc add`-ed session folder, as a recorded session is kept."""
    run(["git", "init", "-q"], tmp_path)
    run(["dvc", "init", "-q"], tmp_path)
    session = tmp_path / "data" / "raw" / "sessions" / "s01"
    session.mkdir(parents=True)
    (session / "payloads.jsonl").write_text('{"seq": 1}\n')
    (tmp_path / "src" / "visrssi").mkdir(parents=True)
    (tmp_path / "src" / "visrssi" / "step.py").write_text("STEP = 1\n")
    (tmp_path / "config.yaml").write_text("parse:\n  rssi_min_dbm: -110\n")
    run(["dvc", "add", "-q", "data/raw/sessions/s01"], tmp_path)
    (tmp_path / "dvc.yaml").write_text(yaml.safe_dump({"stages": {
        "parse": {"cmd": "cp data/raw/sessions/s01/payloads.jsonl readings.txt",
                  "deps": ["data/raw/sessions/s01/payloads.jsonl", "src/visrssi/step.py"],
                  "params": [{"config.yaml": ["parse.rssi_min_dbm"]}], "outs": ["readings.txt"]},
        "window": {"cmd": "cp readings.txt windows.txt", "deps": ["readings.txt"],
                   "outs": ["windows.txt"]}}}))
    run(["dvc", "repro", "-q"], tmp_path)
    return tmp_path


def test_chain_reaches_the_dvc_added_folder(tracked_folder):
    trace = lineage.trace("windows.txt", cwd=tracked_folder)
    assert [s.name for s in trace.stages] == ["window", "parse"]
    parse = trace.stages[1]
    assert [c.path for c in parse.code] == ["src/visrssi/step.py"]
    assert [(p.key, p.value) for p in parse.params] == [("parse.rssi_min_dbm", -110)]
    payloads = parse.deps[0]
    assert payloads.path == "data/raw/sessions/s01/payloads.jsonl"
    assert payloads.produced_by == ["data/raw/sessions/s01.dvc"]
    assert payloads.md5 == lock_md5(tracked_folder, "parse", "deps", payloads.path)
    assert [r.path for r in trace.raw_inputs] == ["data/raw/sessions/s01"]
    assert not trace.stale


def test_changed_raw_data_code_and_params_are_flagged(tracked_folder):
    (tracked_folder / "data/raw/sessions/s01/payloads.jsonl").write_text('{"seq": 2}\n')
    (tracked_folder / "src/visrssi/step.py").write_text("STEP = 2\n")
    (tracked_folder / "config.yaml").write_text("parse:\n  rssi_min_dbm: -100\n")
    (tracked_folder / "windows.txt").unlink()
    trace = lineage.trace("windows.txt", cwd=tracked_folder)
    window, parse = trace.stages
    assert window.outs[0].state == "deleted"
    assert parse.deps[0].state == "modified" and parse.code[0].state == "modified"
    assert parse.params[0].state == "modified" and parse.params[0].value == -110
    assert trace.raw_inputs[0].stale and trace.stale


def test_a_model_search_choice_shows_under_its_stage(tmp_path):
    run(["git", "init", "-q"], tmp_path)
    run(["dvc", "init", "-q"], tmp_path)
    chosen = {"lr": 0.0007, "hidden": 32}
    (tmp_path / "trained.json").write_text(json.dumps({"search": {"chosen": chosen, "trials": []}}))
    (tmp_path / "dvc.yaml").write_text(yaml.safe_dump({"stages": {"train": {
        "cmd": "cp trained.json metrics.json", "deps": ["trained.json"],
        "metrics": [{"metrics.json": {"cache": False}}]}}}))
    run(["dvc", "repro", "-q"], tmp_path)
    trace = lineage.trace("metrics.json", cwd=tmp_path)
    assert trace.stages[0].selected == chosen
    assert "  chosen  hidden = 32  (search on val)\n          lr = 0.0007  (search on val)" in lineage.format_text(trace)
    assert trace.to_dict()["stages"][0]["selected"] == chosen


@pytest.mark.e2e
def test_metrics_of_a_model_trace_back_to_the_payloads(tiny_run):
    root = tiny_run.root
    stages = yaml.safe_load((root / "dvc.yaml").read_text())["stages"]
    model = stages["train"]["foreach"][0]
    artifact = f"results/models/{model}/metrics.json"
    result = run([VISRSSI, "lineage", artifact, "--json"], root)
    report = json.loads(result.stdout)
    assert report["artifact"] == artifact and not report["stale"]
    by_name = {s["name"]: s for s in report["stages"]}
    # the chain runs through every stage family between the model and the raw payloads
    families = {name.split("@")[0] for name in by_name}
    assert {"train", "normalize", "split", "interpolate", "window", "poses", "parse",
            "twin_session"} <= families
    parse = by_name["parse@s01"]
    payloads = next(d for d in parse["deps"] if d["path"].endswith("s01/payloads.jsonl"))
    assert payloads["md5"] == lock_md5(root, "parse@s01", "deps", payloads["path"])
    assert payloads["produced_by"] == ["twin_session@s01"]
    train = by_name[f"train@{model}"]
    script = next(c for c in train["code"] if c["path"].startswith("workflow/scripts/"))
    assert script["md5"] == lock_md5(root, f"train@{model}", "deps", script["path"])
    assert any(c["path"].startswith("src/visrssi/models/") for c in train["code"])
    params = {p["key"]: p["value"] for p in train["params"]}
    locked = lock_entry(root, f"train@{model}")["params"]["config.yaml"]
    assert params["train.max_epochs"] == locked["train.max_epochs"] == 2  # tests/configs/tiny.yaml
    targets = train["cmd"].split(" -- ")[1].split("  # deps ")[0].split()
    assert sorted(targets) == sorted(o["path"] for o in train["outs"])  # Snakemake makes these
    assert report["git_revision"] == run(["git", "rev-parse", "HEAD"], root).stdout.strip()

    text = run([VISRSSI, "lineage", artifact], root).stdout
    assert f"stage train@{model}" in text and "stage parse@s01" in text
    assert "STALE" not in text


@pytest.mark.e2e
def test_a_changed_artifact_is_stale_downstream(tiny_run, tmp_path):
    root = built_copy(tiny_run, tmp_path / "copy")
    stages = yaml.safe_load((root / "dvc.yaml").read_text())["stages"]
    model = stages["train"]["foreach"][0]
    filled = root / "results" / "filled" / "s01.parquet"
    filled.write_bytes(filled.read_bytes() + b"\0")
    trace = lineage.trace(f"results/models/{model}/metrics.json", cwd=root)
    assert trace.stale
    stale = {(s.name, f.path) for s in trace.stages for f in s.deps + s.outs if f.stale}
    assert ("interpolate@s01", "results/filled/s01.parquet") in stale
    assert all(path == "results/filled/s01.parquet" for _, path in stale)
    text = run([VISRSSI, "lineage", f"results/models/{model}/metrics.json"], root).stdout
    assert "results/filled/s01.parquet" in text and "STALE (modified)" in text


@pytest.mark.e2e
@pytest.mark.parametrize("path", ["README.md", "results/nothing_here.json", "../elsewhere.txt"])
def test_a_path_that_is_not_an_artifact_is_refused(tiny_run, path):
    result = run([VISRSSI, "lineage", path], tiny_run.root, check=False)
    assert result.returncode == 2
    assert path in result.stderr and ("not an artifact" in result.stderr
                                      or "outside the project" in result.stderr)
    assert "Traceback" not in result.stderr
