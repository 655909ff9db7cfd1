"""Chunked mapping (each chunk mapped on its own, then merged) against the single-model path on
the tiny twin's own database; a chunk that disagrees about an image, flagged `chunks`; and a
stretch of keyframes that cannot register, named by its range."""

import shutil
from dataclasses import replace
import sqlite3

import numpy as np
import pandas as pd
import pycolmap
import pytest

from visrssi.core import config
from visrssi.sfm import align, audit, chunk_mapping, chunks, mapping, poses
from visrssi.sfm.settings import KeyframeSettings, MapSettings, PoseSettings

# Small chunks, so that the tiny session's 60 keyframes are mapped in 4 overlapping chunks.
CHUNKS = {"mapper": "chunks", "chunk_images": 25, "chunk_overlap": 10}


def chunked_settings(run) -> MapSettings:
    return replace(MapSettings.from_config(config.load(run.path("config.yaml"))), **CHUNKS)


def map_chunks(run, database, out, settings, move=None) -> list:
    """Each chunk mapped as the map_chunk jobs map it; `move(chunk_name, model_dir)` may change one."""
    raw, sfm = run.path("data/raw"), run.path("results/sfm/s01")
    cfg = config.load(run.path("config.yaml"))
    planned = chunks.plan(chunks.twin_recording(cfg["twin"]), KeyframeSettings.from_config(cfg), settings)
    assert len(planned) >= 3
    for chunk in planned:
        chunk_mapping.main(database=database, image_root=raw, keyframes_path=sfm / "keyframes.parquet",
                           locations_path=raw / "reference/locations.txt", session="s01", chunk=chunk,
                           sparse_dir=out / chunk.name, report_path=out / f"{chunk.name}.json", settings=settings,
                           num_threads=1)
        if move is not None:
            move(chunk.name, out / chunk.name)
    return [(chunk, out / chunk.name) for chunk in planned]


def map_session(run, database, out, settings, move=None) -> dict:
    raw, sfm = run.path("data/raw"), run.path("results/sfm/s01")
    return mapping.main(database=database, image_root=raw, keyframes_path=sfm / "keyframes.parquet",
                        locations_path=raw / "reference/locations.txt", session="s01", sparse_dir=out / "sparse",
                        report_path=out / "map.json", settings=settings, num_threads=1,
                        chunks=map_chunks(run, database, out / "chunks", settings, move))


def move_one_image(chunk_name, model_dir):
    """Put the first session image that the second chunk shares with the first three keyframe steps
    off (about 1.2 m at the twin's 0.3-0.5 m/s), as a chunk that placed it wrongly would."""
    if chunk_name != "c01":
        return
    rec = pycolmap.Reconstruction(model_dir)
    first = pycolmap.Reconstruction(model_dir.parent / "c00")
    shared = sorted(i for i, _ in rec.find_common_reg_image_ids(first) if rec.image(i).name.startswith("sessions/"))
    centres = np.array([rec.image(i).projection_center() for i in sorted(rec.reg_image_ids())
                        if rec.image(i).name.startswith("sessions/")])
    step = np.median(np.linalg.norm(np.diff(centres, axis=0), axis=1))
    image = rec.image(shared[0])
    pose = image.cam_from_world()
    moved = pycolmap.Rigid3d(pose.rotation, pose.translation + np.array([3 * step, 0.0, 0.0]))
    rec.frame(image.frame_id).set_cam_from_world(image.camera_id, moved)
    rec.write(model_dir)
    (model_dir.parent / "moved.txt").write_text(image.name)


# How much further from the truth than the single model's the chunked labels may lie (median). The
# median of chunked minus single, measured: -4 mm on the machine that wrote the chunking (6 against
# 10 mm, docs/sfm.md), +11.2 mm on another of the same kind (21.2 against 10.0 mm,
# docs/measurements/tests.md). 2 cm holds both with room, and still fails a chunk merged out of place.
MARGIN_M = 0.02


@pytest.mark.e2e
def test_chunked_labels_meet_the_label_targets_and_are_no_worse_than_the_single_models(tiny_run, tmp_path):
    raw, sfm = tiny_run.path("data/raw"), tiny_run.path("results/sfm/s01")
    settings = chunked_settings(tiny_run)
    report = map_session(tiny_run, sfm / "database.db", tmp_path, settings, move_one_image)
    assert report["mapper"] == "chunks"
    assert all(join["joined_to"] is not None for join in report["merge"]["joins"][1:])
    align.main(sparse_dir=tmp_path / "sparse", locations_path=raw / "reference/locations.txt",
               keyframes_path=sfm / "keyframes.parquet", session="s01", aligned_dir=tmp_path / "aligned",
               report_path=tmp_path / "align.json", settings=settings.align)
    pose_settings = PoseSettings.from_config(config.load(tiny_run.path("config.yaml")))
    chunked = poses.sfm_poses(tmp_path / "aligned", sfm / "keyframes.parquet", "s01", pose_settings, tmp_path / "sparse",
                              tmp_path / "map.json")
    # The image the second chunk put a metre off is flagged `chunks`; the overlap's other images,
    # on which the chunks agree, are not.
    moved = (tmp_path / "chunks" / "moved.txt").read_text().removeprefix("sessions/s01/")
    flagged = chunked.set_index("image")["flag"].str.contains("chunks")
    assert flagged[moved]
    shared = {entry["name"].removeprefix("sessions/s01/") for entry in report["chunk_spread"]} - {moved}
    assert shared and flagged.reindex(sorted(shared)).fillna(False).mean() < 0.1
    single = pd.read_parquet(tiny_run.path("results/poses/s01.parquet"))
    both = chunked.merge(single, on="image", suffixes=("_chunked", "_single"))
    both = both.loc[both["registered_chunked"] & both["registered_single"]]
    assert len(both) >= 0.9 * len(single.loc[single["registered"]])
    # Each model against the truth, not the two against each other: how far apart two solvers' models
    # of the same images lie depends on the CPU's arithmetic (7.4 to 17 mm median on machines of one
    # kind, docs/measurements/tests.md); what a user needs is labels within the targets.
    truth = pd.read_parquet(raw / "truth/s01.parquet")
    both = both.merge(truth.loc[truth["kind"] == "image", ["image", "x", "y"]], on="image")
    error = {label: np.hypot(both[f"x_{label}"] - both["x"], both[f"y_{label}"] - both["y"])
             for label in ("chunked", "single")}
    for label, metres in error.items():
        assert np.median(metres) <= audit.TARGETS["median_2d_m_max"], f"{label} median {np.median(metres):.4f} m"
        assert np.quantile(metres, 0.95) <= audit.TARGETS["p95_2d_m_max"], f"{label} p95 {np.quantile(metres, 0.95):.4f} m"
    assert np.median(error["chunked"]) <= np.median(error["single"]) + MARGIN_M, \
        f"chunked median {np.median(error['chunked']) * 1000:.2f} mm, single {np.median(error['single']) * 1000:.2f} mm"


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
