"""Every image of a 5 Hz tiny twin gets a position, registered or interpolated, and the audit covers them all."""

import json

import numpy as np
import pandas as pd
import pytest
from visrssi.testing.project import REPO_ROOT, project_copy, run

FIVE_HZ_CONFIG = REPO_ROOT / "tests" / "configs" / "five_hz.yaml"


@pytest.fixture(scope="module")
def five_hz_run(tmp_path_factory):
    root = project_copy(tmp_path_factory.mktemp("five-hz"), FIVE_HZ_CONFIG)
    run(["snakemake", "--cores", "2", "results/sfm/s01/audit.json"], root)
    return root


@pytest.mark.e2e
def test_every_image_at_5_hz_is_labelled_and_audited(five_hz_run):
    images = pd.read_parquet(five_hz_run / "results/images/s01.parquet")
    poses = pd.read_parquet(five_hz_run / "results/poses/s01.parquet")
    keyframes = pd.read_parquet(five_hz_run / "results/sfm/s01/keyframes.parquet")
    audit = json.loads((five_hz_run / "results/sfm/s01/audit.json").read_text())
    # An image with each POST that comes within a frame's time (twin/writer.py): over 3 a second.
    assert len(images) >= 3 * audit["keyframes"] and sorted(poses["image"]) == sorted(images["image"])
    assert audit["images"] == len(images) and sum(audit["images_by_source"].values()) == len(images)
    # Most images are no keyframe: they are interpolated, flagged as such.
    assert audit["images_by_source"]["interpolated"] >= 0.6 * len(images)
    labelled = poses["source"].isin(["sfm", "interpolated", "extrapolated"])
    assert labelled.mean() >= 0.95 and audit["labelled_fraction"] == pytest.approx(labelled.mean())
    # The images after the last keyframe are covered, within poses.max_gap_s of it.
    last = keyframes.loc[keyframes["keyframe"], "t"].max()
    after = poses.loc[poses["t"] > last]
    assert len(after) and after["source"].isin(["sfm", "interpolated", "extrapolated"]).all()
    interpolated = audit["error_2d_by_source"]["interpolated"]
    assert interpolated["p95_m"] <= 0.25
    errors = pd.read_parquet(five_hz_run / "results/sfm/s01/audit.parquet")
    assert np.isfinite(errors.loc[errors["source"].isin(["sfm", "interpolated", "extrapolated"]), "error_2d_m"]).all()
