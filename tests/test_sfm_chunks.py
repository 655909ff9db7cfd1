"""Chunked mapping (each chunk mapped on its own, then merged) against the single-model path on
the tiny twin's own database; a chunk whose end turned off, which the later chunks do not follow;
keyframes that overlapping chunks put apart, registered afresh; and a stretch of keyframes that
cannot register, named by its range; and the stretch of a chunk that a reference far off its survey
disputes, taken out."""

import shutil
from dataclasses import replace
import sqlite3

import numpy as np
import pandas as pd
import pycolmap
import pytest

from visrssi.core import config
from visrssi.sfm import align, audit, chunk_mapping, chunks, mapping, merge, poses
from visrssi.sfm.names import session_images
from visrssi.sfm.settings import KeyframeSettings, MapSettings, PoseSettings
from visrssi.testing.sfm_toy import (ALIGN_SETTINGS, FOUR, SURVEY, TRACK, session_image, write_keyframes,
                                     write_model)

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


def turn_the_first_chunks_end(chunk_name, model_dir):
    """Turn the keyframes that the first chunk shares with the second by 15 degrees about the first
    of them, in the plane of the chunk's camera centres: a joint inside the chunk that neither its
    references (seen before it) nor its join with the next chunk shows, as chunk c00 held at 900 s
    (docs/measurements/sfm.md)."""
    if chunk_name != "c01":
        return
    rec = pycolmap.Reconstruction(model_dir.parent / "c00")
    shared = {rec.image(i).name for i, _ in rec.find_common_reg_image_ids(pycolmap.Reconstruction(model_dir))
              if rec.image(i).name.startswith("sessions/")}
    session = sorted(i for i in rec.reg_image_ids() if rec.image(i).name.startswith("sessions/"))
    centres = np.array([rec.image(i).projection_center() for i in session])
    normal = np.linalg.svd(centres - centres.mean(axis=0))[2][2]
    turn = pycolmap.Rotation3d(normal * np.deg2rad(15))
    turned = sorted((rec.image(i).name, i) for i in session if rec.image(i).name in shared)
    pivot = rec.image(turned[0][1]).projection_center()
    for _, image_id in turned:
        image = rec.image(image_id)
        centre = pivot + turn.matrix() @ (image.projection_center() - pivot)
        rotation = image.cam_from_world().rotation * turn.inverse()
        rec.frame(image.frame_id).set_cam_from_world(image.camera_id,
                                                     pycolmap.Rigid3d(rotation, -(rotation.matrix() @ centre)))
    rec.write(model_dir.parent / "c00")
    (model_dir.parent / "turned.txt").write_text("\n".join(name for name, _ in turned[1:]))


# How much further from the truth than the single model's the chunked labels may lie (median). The
# median of chunked minus single, measured: -4 mm on the machine that wrote the chunking (6 against
# 10 mm, docs/sfm.md), +11.2 mm on another of the same kind (21.2 against 10.0 mm,
# docs/measurements/tests.md). 2 cm holds both with room, and still fails a chunk merged out of place.
MARGIN_M = 0.02


@pytest.mark.e2e
def test_chunked_labels_meet_the_label_targets_and_are_no_worse_than_the_single_models(tiny_run, tmp_path):
    raw, sfm = tiny_run.path("data/raw"), tiny_run.path("results/sfm/s01")
    settings = chunked_settings(tiny_run)
    report = map_session(tiny_run, sfm / "database.db", tmp_path, settings, turn_the_first_chunks_end)
    assert report["mapper"] == "chunks"
    assert all(join["placed_by"] is not None for join in report["merge"]["joins"])
    align.main(sparse_dir=tmp_path / "sparse", locations_path=raw / "reference/locations.txt",
               keyframes_path=sfm / "keyframes.parquet", session="s01", aligned_dir=tmp_path / "aligned",
               report_path=tmp_path / "align.json", settings=settings.align)
    pose_settings = PoseSettings.from_config(config.load(tiny_run.path("config.yaml")))
    chunked = poses.sfm_poses(tmp_path / "aligned", sfm / "keyframes.parquet", "s01", pose_settings, tmp_path / "sparse",
                              tmp_path / "map.json")
    # The keyframes the first chunk turned off are registered afresh and labelled, not flagged.
    turned = [name.removeprefix("sessions/s01/") for name in (tmp_path / "chunks" / "turned.txt").read_text().split()]
    assert turned and chunked.set_index("image").loc[turned, "source"].eq("sfm").all()
    # Found either where the chunks put them apart, or by a reference seen from there, which lies off.
    disputed = sum(stretch["images"] for stretch in report["merge"]["disputed"])
    assert report["merge"]["keyframes_apart"] + disputed >= len(turned) // 2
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


def model(centres: dict[str, tuple[float, float, float]]) -> pycolmap.Reconstruction:
    """A model of images (named, ids by name) looking along +z from the given camera centres."""
    rec = pycolmap.Reconstruction()
    camera = pycolmap.Camera.create_from_model_id(1, pycolmap.CameraModelId.SIMPLE_PINHOLE, 100.0, 100, 100)
    rec.add_camera_with_trivial_rig(camera)
    for name, centre in centres.items():
        image = pycolmap.Image(name=name, camera_id=1, image_id=int(name[1:]))
        rec.add_image_with_trivial_frame(image, pycolmap.Rigid3d(pycolmap.Rotation3d(), -np.asarray(centre, float)))
    return rec


def test_a_keyframe_that_overlapping_chunks_put_apart_keeps_neither_pose():
    # Two chunks along x, one keyframe step (1 unit) apart, sharing k4-k6; the second puts k5 two steps off.
    first = model({f"k{i}": (i, 0, 0) for i in range(1, 7)})
    second = model({f"k{i}": (i, 2 if i == 5 else 0, 0) for i in range(4, 10)})
    times = {f"k{i}": float(i) for i in range(1, 10)}
    chosen, centres = merge.chosen_poses([first, second], [0, 1], times, [3.5, 6.5])
    assert "k5" not in chosen and set(centres) == {"k4", "k5", "k6"}
    assert chosen["k4"][0] == 0 and chosen["k6"][0] == 1  # the chunk whose middle lies nearest
    # Registered afresh where the first chunk had it: the chunks lie 2 apart, the label agrees with one.
    merged = model({f"k{i}": (i, 0, 0) for i in range(1, 10)})
    agreement = {row["name"]: row for row in merge.agreement(merged, centres)}
    assert agreement["k5"]["apart"] == pytest.approx(2) and agreement["k5"]["spread"] == pytest.approx(0)
    assert agreement["k4"]["apart"] == pytest.approx(0)


# The toy chunk in world metres: the 12-image track, and references seen from images 0-1, 5-6 and 10-11.
TOY_REFERENCES = {"r1.jpg": [0, 1], "r2.jpg": [5, 6], "r4.jpg": [10, 11]}


def toy_chunk(tmp_path) -> pycolmap.Reconstruction:
    in_world = dict.fromkeys([*range(len(TRACK)), *TOY_REFERENCES], pycolmap.Sim3d())
    return pycolmap.Reconstruction(write_model(tmp_path / "chunk", list(TOY_REFERENCES), world_from_model=in_world,
                                               shared=TOY_REFERENCES))


def toy_survey(r2_off_m: float) -> dict[str, np.ndarray]:
    return {f"reference/images/{r}": np.asarray(SURVEY[r]) + [0.0, r2_off_m if r == "r2.jpg" else 0.0, 0.0]
            for r in TOY_REFERENCES}


def test_the_stretch_a_reference_far_off_its_survey_disputes_is_taken_out_of_its_chunk(tmp_path):
    # r2, seen from image 5, lies 2 m off: the images nearer in time to it than to r1 (0) or r4 (10) go.
    rec = toy_chunk(tmp_path)
    keyframes = pd.read_parquet(write_keyframes(tmp_path / "keyframes.parquet"))
    taken = merge.without_disputed_stretches(rec, keyframes, toy_survey(2.0), "s01", ALIGN_SETTINGS)
    assert taken == [{"reference": "reference/images/r2.jpg", "images": 5, "first_image": session_image(3),
                      "last_image": session_image(7)}]
    assert {name for _, name, _ in session_images(rec, "s01")} == {session_image(i) for i in (0, 1, 2, 8, 9, 10, 11)}
    assert not rec.find_image_with_name("reference/images/r2.jpg").has_pose
    assert rec.find_image_with_name("reference/images/r1.jpg").has_pose


def test_a_disputed_stretch_keeps_the_images_another_chunk_holds_too(tmp_path):
    # Images 3-4 lie in the overlap with a neighbour: there the two chunks' agreement decides.
    rec = toy_chunk(tmp_path)
    keyframes = pd.read_parquet(write_keyframes(tmp_path / "keyframes.parquet"))
    taken = merge.without_disputed_stretches(rec, keyframes, toy_survey(2.0), "s01", ALIGN_SETTINGS,
                                             {session_image(3), session_image(4)})
    assert [(stretch["images"], stretch["first_image"], stretch["last_image"]) for stretch in taken] == [
        (3, session_image(5), session_image(7))]
    assert rec.find_image_with_name(f"sessions/s01/{session_image(3)}").has_pose


def test_a_chunk_its_references_all_confirm_keeps_every_image(tmp_path):
    rec = toy_chunk(tmp_path)
    keyframes = pd.read_parquet(write_keyframes(tmp_path / "keyframes.parquet"))
    assert merge.without_disputed_stretches(rec, keyframes, toy_survey(0.1), "s01", ALIGN_SETTINGS) == []
    assert rec.num_reg_images() == len(TRACK) + len(TOY_REFERENCES)


def test_a_reference_far_off_its_survey_is_unregistered_and_named(tmp_path):
    rec = toy_chunk(tmp_path)
    off = merge.without_references_off_survey(rec, toy_survey(2.0), ALIGN_SETTINGS.max_error_m)
    assert off == {"reference/images/r2.jpg": pytest.approx(2.0)}
    assert not rec.find_image_with_name("reference/images/r2.jpg").has_pose
    assert rec.num_reg_images() == len(TRACK) + len(TOY_REFERENCES) - 1


def test_a_chunk_that_one_of_four_references_disputes_is_placed_by_the_other_three(tmp_path):
    # With 4 references the align step may leave none out: r2 1.6 m off fails it (RMSE 0.8 m).
    rec = pycolmap.Reconstruction(write_model(tmp_path / "chunk", FOUR))
    keyframes = pd.read_parquet(write_keyframes(tmp_path / "keyframes.parquet"))
    survey = {f"reference/images/{r}": np.asarray(SURVEY[r]) + [0.0, 1.6 if r == "r2.jpg" else 0.0, 0.0] for r in FOUR}
    with pytest.raises(align.AlignmentError, match="RMSE"):
        align.align_model(rec, survey, keyframes, "s01", ALIGN_SETTINGS)
    parts, _, report = merge.align_chunk(rec, survey, keyframes, "s01", ALIGN_SETTINGS)
    assert report["left_out_references"] == ["reference/images/r2.jpg"] and report["rmse_m"] < 1e-6
    assert report["kept_keyframes"] == len(TRACK)


def synthetic_session(tmp_path, frames: int = 12):
    """pycolmap's synthetic scene in a database (every pair matched), and its true model."""
    options = pycolmap.SyntheticDatasetOptions(num_rigs=1, num_cameras_per_rig=1, num_frames_per_rig=frames,
                                               num_points3D=400, camera_has_prior_focal_length=True)
    db = pycolmap.Database.open(tmp_path / "database.db")
    try:
        truth = pycolmap.synthesize_dataset(options, db)
    finally:
        db.close()
    return tmp_path / "database.db", truth


def test_the_merged_model_registers_what_it_lacks_against_its_own_points_with_its_poses_fixed(tmp_path):
    database, truth = synthetic_session(tmp_path)
    ids = sorted(truth.reg_image_ids())
    posed, lacking = ids[:8], ids[8:]
    rec = pycolmap.Reconstruction()
    db = pycolmap.Database.open(database)
    for image_id in posed:
        image = truth.image(image_id)
        if not rec.exists_camera(image.camera_id):
            rec.add_camera_with_trivial_rig(truth.camera(image.camera_id))
        rec.add_image_with_trivial_frame(pycolmap.Image(name=image.name, keypoints=db.read_keypoints(image_id)[:, :2]
                                                        .astype(np.float64), camera_id=image.camera_id,
                                                        image_id=image_id), image.cam_from_world())
    db.close()
    names = [truth.image(i).name for i in ids]
    options = mapping.incremental_options(MapSettings.from_config(config.load()), 1, True, names)
    mapper = pycolmap.IncrementalMapper(merge.database_cache(database, options, names))
    mapper.begin_reconstruction(rec)
    merge.triangulate(mapper, rec, options)
    assert rec.num_points3D() > 100
    registered = merge.register_locally(mapper, rec, options)
    mapper.end_reconstruction(False)
    assert sorted(registered) == sorted(truth.image(i).name for i in lacking)
    for image_id in ids:
        moved = np.linalg.norm(rec.image(image_id).projection_center() - truth.image(image_id).projection_center())
        # The posed images stay where they were put; the others land where the scene puts them.
        assert moved < (1e-9 if image_id in posed else 0.01), image_id


def test_the_images_registered_into_the_merged_model_are_adjusted_together_with_its_poses_fixed(tmp_path):
    database, truth = synthetic_session(tmp_path)
    rec = pycolmap.Reconstruction(truth)
    ids = sorted(rec.reg_image_ids())
    registered, fixed = ids[8:], ids[:8]
    # Each registered image off by a few centimetres, as a run of them registered one at a time drifts.
    for k, image_id in enumerate(registered):
        pose = rec.image(image_id).cam_from_world()
        rec.frame(rec.image(image_id).frame_id).set_cam_from_world(
            rec.image(image_id).camera_id, pycolmap.Rigid3d(pose.rotation, pose.translation + 0.03 * (k + 1)))
    options = mapping.incremental_options(MapSettings.from_config(config.load()), 1, True, [])
    merge.adjust_registered(rec, registered, options)
    for image_id in ids:
        off = np.linalg.norm(rec.image(image_id).projection_center() - truth.image(image_id).projection_center())
        assert off < (1e-9 if image_id in fixed else 0.01), image_id
