"""`visrssi add-session` / `remove-session`: one command each, after which DVC alone builds the rest."""

import json
import shutil
from pathlib import Path

import pytest
import yaml

from visrssi.provenance.session_folders import SessionError, add_session, remove_session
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
    shutil.copytree(raw / "sessions/s02", base / "incoming" / "s02")
    (root / "config.yaml").write_text(yaml.safe_dump(RECORDED))
    run(["visrssi", "dvc-sync"], root)  # the twin's stages, which wrote these files, go
    run(["dvc", "add", "data/raw/site.json", "data/raw/reference", "data/raw/sessions/s01"], root)
    return root, base / "incoming" / "s02"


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


def test_remove_session_untracks_it_and_drops_it_from_dvc_yaml(recorded):
    root, incoming = recorded
    if not (root / "data/raw/sessions/s02").exists():
        run(["visrssi", "add-session", str(incoming)], root)
    run(["visrssi", "remove-session", "s02"], root)
    assert not (root / "data/raw/sessions/s02").exists()
    assert not (root / "data/raw/sessions/s02.dvc").exists()
    assert "/s02" not in (root / "data/raw/sessions/.gitignore").read_text()
    assert foreach_sessions(root) == ["s01"]
    run(["visrssi", "dvc-sync", "--check"], root)


def test_what_cannot_be_added_or_removed_is_refused_with_the_fix(recorded, tmp_path):
    root, incoming = recorded
    (tmp_path / "empty").mkdir()
    with pytest.raises(SessionError, match="no payloads.jsonl"):
        add_session(tmp_path / "empty", root)
    shutil.copytree(incoming, tmp_path / "bad name")
    with pytest.raises(SessionError, match="--id"):
        add_session(tmp_path / "bad name", root)
    with pytest.raises(SessionError, match="exists already"):
        add_session(incoming, root, session="s01")
    with pytest.raises(SessionError, match="no such session"):
        remove_session("s77", root)
    twin = root.parent / "twin"
    shutil.copytree(root, twin, symlinks=True)
    (twin / "config.yaml").write_text(yaml.safe_dump({"source": "twin"}))
    with pytest.raises(SessionError, match="twin.sessions"):
        add_session(incoming, twin)
