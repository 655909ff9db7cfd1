"""Chunked (hierarchical) mapping against the single-model path on the tiny twin's own database,
and a stretch of keyframes that cannot register, named by its range."""

import shutil
from dataclasses import replace
import sqlite3

import numpy as np
import pandas as pd
import pycolmap
import pytest

from visrssi.core import config
from visrssi.sfm import align, mapping, poses
from visrssi.sfm.settings import MapSettings, PoseSettings

# Small chunks, so that the tiny session's 60 keyframes are mapped in 3 overlapping chunks.
CHUNKS = {"mapper": "hierarchical", "chunk_images": 25, "chunk_overlap": 10}


def chunked_settings(run) -> MapSettings:
    return replace(MapSettings.from_config(config.load(run.path("config.yaml"))), **CHUNKS)


def map_session(run, database, out, settings) -> dict:
    raw, sfm = run.path("data/raw"), run.path("results/sfm/s01")
    return mapping.main(database=database, image_root=raw, keyframes_path=sfm / "keyframes.parquet",
                        locations_path=raw / "reference/locations.txt", session="s01", sparse_dir=out / "sparse",
                        report_path=out / "map.json", settings=settings, num_threads=1)


@pytest.mark.e2e
def test_chunked_labels_agree_with_the_single_model_to_a_centimetre_or_two(tiny_run, tmp_path):
    raw, sfm = tiny_run.path("data/raw"), tiny_run.path("results/sfm/s01")
    settings = chunked_settings(tiny_run)
    report = map_session(tiny_run, sfm / "database.db", tmp_path, settings)
    assert report["mapper"] == "hierarchical"
    align.main(sparse_dir=tmp_path / "sparse", locations_path=raw / "reference/locations.txt",
               keyframes_path=sfm / "keyframes.parquet", session="s01", aligned_dir=tmp_path / "aligned",
               report_path=tmp_path / "align.json", settings=settings.align)
    pose_settings = PoseSettings.from_config(config.load(tiny_run.path("config.yaml")))
    chunked = poses.sfm_poses(tmp_path / "aligned", sfm / "keyframes.parquet", "s01", pose_settings, tmp_path / "sparse")
    single = pd.read_parquet(tiny_run.path("results/poses/s01.parquet"))
    both = chunked.merge(single, on="image", suffixes=("_chunked", "_single"))
    both = both.loc[both["registered_chunked"] & both["registered_single"]]
    assert len(both) >= 0.9 * len(single)
    apart = np.hypot(both["x_chunked"] - both["x_single"], both["y_chunked"] - both["y_single"])
    # Medians measured: 7.4 to 10.5 mm on different machines of one kind (docs/measurements/tests.md),
    # 10.5 mm here once leftover registration adds a reference to the chunked model; OpenBLAS's kernel
    # choice changes the bits but not these figures. 1.5 cm leaves that 3.1 mm spread above the highest.
    assert np.median(apart) <= 0.015, f"median {np.median(apart) * 1000:.2f} mm"
    assert np.quantile(apart, 0.9) <= 0.025, f"p90 {np.quantile(apart, 0.9) * 1000:.2f} mm"
    # Each about a centimetre from the truth (the chunked model registers a reference image more,
    # as a leftover, and aligns 6 mm median against the single model's 10 mm): as good as it.
    truth = pd.read_parquet(raw / "truth/s01.parquet")
    both = both.merge(truth.loc[truth["kind"] == "image", ["image", "x", "y"]], on="image")
    error = {label: np.hypot(both[f"x_{label}"] - both["x"], both[f"y_{label}"] - both["y"])
             for label in ("chunked", "single")}
    assert np.median(error["chunked"]) <= np.median(error["single"]) + 0.005


@pytest.mark.e2e
def test_a_stretch_that_does_not_register_is_named_by_its_keyframe_range(tiny_run, tmp_path):
    # Cut the last 10 keyframes off from every other image, as a chunk that found no match would be.
    database = shutil.copyfile(tiny_run.path("results/sfm/s01/database.db"), tmp_path / "database.db")
    db = pycolmap.Database.open(database)
    ids = {image.name: image.image_id for image in db.read_all_images()}
    db.close()
    keyframes = pd.read_parquet(tiny_run.path("results/sfm/s01/keyframes.parquet"))
    cut = [f"sessions/s01/{image}" for image in keyframes.loc[keyframes["keyframe"], "image"].iloc[-10:]]
    pair_ids = [pycolmap.image_pair_to_pair_id(ids[a], ids[b]) for a in cut for b in ids if a != b]
    db = sqlite3.connect(database)
    with db:
        db.executemany("DELETE FROM two_view_geometries WHERE pair_id = ?", [(int(p),) for p in pair_ids])
    db.close()  # closing folds SQLite's write-ahead log into the file that mapping copies
    report = map_session(tiny_run, database, tmp_path, chunked_settings(tiny_run))
    first, last = cut[0].removeprefix("sessions/s01/"), cut[-1].removeprefix("sessions/s01/")
    assert [first, last] in report["unregistered_keyframes"]
