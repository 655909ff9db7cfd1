"""The SfM chain through real Snakemake: labels of the tiny twin against its truth, and the DAG."""

import filecmp
import json
import re
import sqlite3
import subprocess
import sys
from contextlib import closing

import numpy as np
import pandas as pd
import pycolmap
import pytest
import yaml

from visrssi.core import config
from visrssi.sfm import features, mapping, matching
from visrssi.sfm.settings import FeatureSettings, MapSettings, MatchSettings
from visrssi.testing.project import PROJECT_CONFIG, REPO_ROOT


SFM_RULES = {"keyframes", "features", "match", "map", "align"}


@pytest.mark.e2e
@pytest.mark.parametrize("session", ["s01", "s02"])
def test_tiny_twin_sessions_register_align_and_label_within_centimetres(tiny_run, session):
    # A minute-long session sees only 3-5 reference images and has one or two hard turns, so the
    # bounds are looser than the default twin's targets (docs/sfm.md), but far below a failure.
    alignment = json.loads(tiny_run.path(f"results/align/{session}.json").read_text())
    kept = set(alignment["registered_references"]) - set(alignment["left_out_references"])
    assert len(kept) >= 3
    assert len(alignment["left_out_references"]) <= 0.2 * len(alignment["registered_references"])
    assert max(alignment["residual_m"][name] for name in kept) < 0.2
    audit = json.loads(tiny_run.path(f"results/sfm/{session}/audit.json").read_text())
    assert audit["registered_keyframe_fraction"] >= 0.75
    assert audit["error_2d"]["median_m"] <= 0.15
    assert audit["error_2d"]["p95_m"] <= 0.25
    # The aligned model is a standard COLMAP folder, and the poses are its camera centres.
    model = pycolmap.Reconstruction(tiny_run.path(f"results/sfm/{session}/aligned"))
    table = pd.read_parquet(tiny_run.path(f"results/poses/{session}.parquet"))
    images = pd.read_parquet(tiny_run.path(f"results/images/{session}.parquet"))
    assert sorted(table["image"]) == sorted(images["image"])
    assert set(table["source"]) <= {"sfm", "flagged", "interpolated", "extrapolated", "none"}
    row = table.loc[table["source"] == "sfm"].iloc[0]
    centre = model.find_image_with_name(f"sessions/{session}/{row['image']}").projection_center()
    np.testing.assert_allclose(row[["x", "y", "z"]].to_numpy(float), centre)


def job_threads(log: str, rule: str) -> set[int]:
    """The threads each job of `rule` ran on, from Snakemake's job listing (`threads:` is left out
    for one thread)."""
    blocks = re.findall(rf"^(?:local)?rule {rule}:\n((?:    .*\n)*)", log, re.M)
    return {int(m.group(1)) if (m := re.search(r"^    threads: (\d+)$", b, re.M)) else 1 for b in blocks}


@pytest.mark.e2e
def test_deterministic_sfm_repeats_the_workflow_to_the_byte(tiny_run, tmp_path):
    # The tiny run used sfm.deterministic (the default: match and map on one thread; features on
    # two, their database rewritten in key order): the same steps again on one thread must give the
    # same database bytes and the same model, pose for pose.
    cfg = config.load(tiny_run.path("config.yaml"))
    assert cfg["sfm"]["deterministic"]
    assert job_threads(tiny_run.result.stderr, "features") == {2}
    raw, built = tiny_run.path("data/raw"), tiny_run.path("results/sfm/s01")
    features.main(raw_dir=raw, session="s01", keyframes_path=built / "keyframes.parquet",
                  database=tmp_path / "features.db", settings=FeatureSettings.from_config(cfg), num_threads=1)
    assert filecmp.cmp(tmp_path / "features.db", built / "features.db", shallow=False)
    with closing(sqlite3.connect(tmp_path / "features.db")) as connection:  # the same bytes of something
        assert connection.execute("SELECT COUNT(*) FROM descriptors").fetchone()[0] > 50
    matching.main(features_db=tmp_path / "features.db", keyframes_path=built / "keyframes.parquet", session="s01",
                  database=tmp_path / "database.db", pairs_path=tmp_path / "pairs.txt",
                  settings=MatchSettings.from_config(cfg), num_threads=1)
    assert filecmp.cmp(tmp_path / "database.db", built / "database.db", shallow=False)
    mapping.main(database=tmp_path / "database.db", image_root=raw, keyframes_path=built / "keyframes.parquet",
                 locations_path=raw / "reference/locations.txt", session="s01", sparse_dir=tmp_path / "sparse",
                 report_path=tmp_path / "map.json", settings=MapSettings.from_config(cfg), num_threads=1)
    again, before = pycolmap.Reconstruction(tmp_path / "sparse"), pycolmap.Reconstruction(built / "sparse")
    centres = lambda rec: {image.name: image.projection_center() for image in rec.images.values()  # noqa: E731
                           if image.has_pose}
    assert centres(again).keys() == centres(before).keys()
    for name, centre in centres(before).items():
        np.testing.assert_array_equal(centres(again)[name], centre)
    for part in ("cameras.bin", "images.bin", "points3D.bin"):
        assert filecmp.cmp(tmp_path / "sparse" / part, built / "sparse" / part, shallow=False), part


def dry_run_rules(tmp_path, overrides: dict, *targets: str) -> set[str]:
    """The rules Snakemake would run for `targets` (dry run, nothing is built)."""
    config = yaml.safe_load(PROJECT_CONFIG.read_text())
    for section, values in overrides.items():
        config.setdefault(section, {}).update(values)
    config["raw_dir"] = str(tmp_path / "raw")
    (tmp_path / "config.yaml").write_text(yaml.safe_dump(config))
    done = subprocess.run([sys.executable, "-m", "snakemake", "-s", str(REPO_ROOT / "Snakefile"), "-d",
                           str(tmp_path), "-n", "--quiet", "rules", "--", *targets],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-3000:]
    return {line.split()[0] for line in done.stdout.splitlines() if line.strip()}


def test_truth_poses_need_no_sfm_rule(tmp_path):
    rules = dry_run_rules(tmp_path, {"poses": {"source": "truth"}}, "results/poses/s01.parquet")
    assert "poses" in rules and not rules & SFM_RULES


def test_sfm_poses_need_every_sfm_rule(tmp_path):
    rules = dry_run_rules(tmp_path, {}, "results/poses/s01.parquet")
    assert SFM_RULES | {"poses"} <= rules
