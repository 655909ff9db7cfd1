"""`visrssi add-session` / `remove-session`: one command each, after which DVC alone builds the rest."""

import json
import shutil
from pathlib import Path

import pytest
import yaml

from visrssi.provenance.session_folders import SessionError, add_sessions, remove_sessions
from visrssi.testing.project import project_copy, run


pytestmark = pytest.mark.e2e
RECORDED = {"source": "recorded", "train": {"max_epochs": 2}}


def foreach_sessions(root: Path) -> list[str]:
    return yaml.safe_load((root / "dvc.yaml").read_text())["stages"]["parse"]["foreach"]


@pytest.fixture(scope="module")
def recorded(tiny_run, tmp_path_factory) -> tuple[Path, Path]:
    """A recorded project holding the tiny twin's site, references and s01, and s02 outside it."""
    base = tmp_path_factory.mktemp("sessions")
    root = project_copy(base / "project")
    raw = tiny_run.path("data/raw")
    for name in ("site.json", "reference", "sessions/s01"):
        copy = shutil.copytree if (raw / name).is_dir() else shutil.copy
        (root / "data/raw" / name).parent.mkdir(parents=True, exist_ok=True)
        copy(raw / name, root / "data/raw" / name)
    for session in ("s02", "s03"):  # the tiny twin's second session, under two names
        shutil.copytree(raw / "sessions/s02", base / "incoming" / session)
    (root / "config.yaml").write_text(yaml.safe_dump(RECORDED))
    run(["visrssi", "dvc-sync"], root)  # the twin's stages, which wrote these files, go
    run(["dvc", "add", "data/raw/site.json", "data/raw/reference", "data/raw/sessions/s01"], root)
    return root, base / "incoming" / "s02"


def test_only_the_networks_depend_on_the_pretraining_windows_and_settings(recorded):
    # recorded data pretrains the networks (the schema's default); the other models read the seeds only
    root, _ = recorded
    stages = yaml.safe_load((root / "dvc.yaml").read_text())["stages"]
    networks, others = stages["train"]["do"], stages["fit"]["do"]
    params = {name: [p for entry in body.get("params", []) for p in entry["config.yaml"]]
              for name, body in (("train", networks), ("fit", others))}
    assert "results/pretrain/windows.parquet" in networks["deps"]
    assert "train.max_epochs" in params["train"]  # RECORDED writes it
    assert "results/pretrain/windows.parquet" not in others["deps"]
    assert not any(p.startswith(("pretrain", "train.max_epochs")) for p in params["fit"])
    assert {"knn", "random_forest"} <= set(stages["fit"]["foreach"])
    assert {"mlp", "per_gateway_lstm"} <= set(stages["train"]["foreach"])


def test_add_session_tracks_the_folder_and_brings_dvc_yaml_in_step(recorded):
    root, incoming = recorded
    assert foreach_sessions(root) == ["s01"]
    result = run(["visrssi", "add-session", str(incoming)], root)
    assert "data/raw/sessions/s02.dvc" in result.stdout
    assert (root / "data/raw/sessions/s02/payloads.jsonl").read_bytes() == \
        (incoming / "payloads.jsonl").read_bytes()
    assert foreach_sessions(root) == ["s01", "s02"]
    # DVC alone now sees the new session's stages, and its guard lets `dvc repro` through
    assert "parse@s02" in json.loads(run(["dvc", "status", "--json"], root).stdout)
    run(["dvc", "repro", "sessions_in_step"], root)
    assert "s02" in (root / "data/raw/sessions/s02.dvc").read_text()


def test_a_folder_added_by_hand_without_the_sync_still_fails_loudly(recorded):
    root, incoming = recorded
    by_hand = root / "data/raw/sessions/s09"
    shutil.copytree(incoming, by_hand)
    run(["dvc", "add", str(by_hand.relative_to(root))], root)
    result = run(["dvc", "repro", "sessions_in_step"], root, check=False)
    assert result.returncode != 0 and "run `visrssi dvc-sync`" in result.stderr
    run(["visrssi", "remove-session", "s09"], root)
    assert not by_hand.exists() and "s09" not in foreach_sessions(root)


def test_remove_session_untracks_it_deletes_its_results_and_drops_it_from_dvc_yaml(recorded):
    root, incoming = recorded
    if not (root / "data/raw/sessions/s02").exists():
        run(["visrssi", "add-session", str(incoming)], root)
    run(["dvc", "repro", "--single-item", "parse@s01", "parse@s02"], root)
    results = {s: [p for p in (root / "results").rglob(f"{s}.*")] for s in ("s01", "s02")}
    # the parse job's outputs, log and benchmark
    assert len(results["s02"]) == len(results["s01"]) >= 6
    run(["visrssi", "remove-session", "s02"], root)
    assert not (root / "data/raw/sessions/s02").exists()
    assert not (root / "data/raw/sessions/s02.dvc").exists()
    assert "/s02" not in (root / "data/raw/sessions/.gitignore").read_text()
    assert not any(p.exists() for p in results["s02"]) and all(p.exists() for p in results["s01"])
    assert foreach_sessions(root) == ["s01"]
    run(["visrssi", "dvc-sync", "--check"], root)


def test_several_sessions_come_and_go_in_one_command_each(recorded):
    root, incoming = recorded
    folders = [str(incoming.with_name(s)) for s in ("s02", "s03")]
    result = run(["visrssi", "add-session", *folders], root)
    assert "s02.dvc" in result.stdout and "s03.dvc" in result.stdout
    assert foreach_sessions(root) == ["s01", "s02", "s03"]
    run(["visrssi", "remove-session", "s02", "s03"], root)
    assert foreach_sessions(root) == ["s01"]
    assert not (root / "data/raw/sessions/s03").exists()


def test_what_cannot_be_added_or_removed_is_refused_with_the_fix(recorded, tmp_path):
    root, incoming = recorded
    (tmp_path / "empty").mkdir()
    with pytest.raises(SessionError, match="no payloads.jsonl"):
        add_sessions([tmp_path / "empty"], root)
    # one bad folder among good ones adds none of them
    with pytest.raises(SessionError, match="no payloads.jsonl"):
        add_sessions([incoming, tmp_path / "empty"], root)
    assert not (root / "data/raw/sessions" / incoming.name).exists()
    shutil.copytree(incoming, tmp_path / "bad name")
    with pytest.raises(SessionError, match="--id"):
        add_sessions([tmp_path / "bad name"], root)
    with pytest.raises(SessionError, match="exists already"):
        add_sessions([incoming], root, session="s01")
    with pytest.raises(SessionError, match="one session"):
        add_sessions([incoming, incoming.with_name("s03")], root, session="s09")
    with pytest.raises(SessionError, match="no such session"):
        remove_sessions(["s01", "s77"], root)
    assert (root / "data/raw/sessions/s01").exists()
    twin = root.parent / "twin"
    shutil.copytree(root, twin, symlinks=True)
    (twin / "config.yaml").write_text(yaml.safe_dump({"source": "twin"}))
    with pytest.raises(SessionError, match="twin.sessions"):
        add_sessions([incoming], twin)
