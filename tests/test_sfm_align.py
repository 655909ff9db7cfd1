"""Alignment: the Sim3 from the reference images, its gates, and the parts of a model that grew
across a weak joint (two scales, or a wrong stretch that no reference confirms)."""

import json

import numpy as np
import pycolmap
import pytest

from visrssi.sfm import align
from visrssi.sfm.align import AlignmentError
from visrssi.testing.sfm_toy import (ALIGN_SETTINGS, FOUR, OTHER_WORLD_FROM_MODEL, SURVEY, TRACK, TWO_PARTS,
                                     aligned_centres, session_image, write_keyframes, write_locations, write_model)


def run_align(tmp_path, references, survey=SURVEY, settings=ALIGN_SETTINGS, **model):
    sparse = write_model(tmp_path / "sparse", references, **model)
    locations = write_locations(tmp_path / "locations.txt", survey)
    keyframes = write_keyframes(tmp_path / "keyframes.parquet")
    return align.main(sparse_dir=sparse, locations_path=locations, keyframes_path=keyframes, session="s01",
                      aligned_dir=tmp_path / "aligned", report_path=tmp_path / "align.json", settings=settings)


def test_alignment_recovers_the_sim3_and_writes_a_model_in_world_metres(tmp_path):
    report = run_align(tmp_path, ["r1.jpg", "r2.jpg", "r3.jpg", "r4.jpg"])
    assert report["scale"] == pytest.approx(2.0, rel=1e-6)
    assert report["rmse_m"] < 1e-6
    assert report["registered_references"] == [f"reference/images/r{i}.jpg" for i in range(1, 5)]
    aligned = pycolmap.Reconstruction(tmp_path / "aligned")
    centre = aligned.find_image_with_name("reference/images/r3.jpg").projection_center()
    np.testing.assert_allclose(centre, SURVEY["r3.jpg"], atol=1e-6)
    centres = aligned_centres(tmp_path)
    np.testing.assert_allclose(np.array([centres[i] for i in range(len(TRACK))]), TRACK, atol=1e-6)
    assert len(report["parts"]) == 1 and report["dropped_images"] == [] and report["kept_keyframe_fraction"] == 1.0
    assert json.loads((tmp_path / "align.json").read_text())["residual_m"].keys() == report["residual_m"].keys()


def test_alignment_fails_naming_the_references_when_too_few_are_registered(tmp_path):
    with pytest.raises(AlignmentError, match=r"only 2 reference images.*r1\.jpg.*r2\.jpg.*needs 3.*r3\.jpg.*r4\.jpg"):
        run_align(tmp_path, ["r1.jpg", "r2.jpg"])
    assert not (tmp_path / "align.json").exists()


def test_alignment_fails_when_a_surveyed_reference_is_off_by_more_than_max_error(tmp_path):
    wrong = dict(SURVEY, **{"r4.jpg": [2.0, 7.5, 1.5]})  # r4 surveyed 1.5 m off
    with pytest.raises(AlignmentError, match=r"RMSE.*above align.max_error_m=0.25.*leaving out 0.*r4\.jpg 1\.5"):
        run_align(tmp_path, FOUR, wrong)


def test_one_reference_of_six_far_off_is_left_out_and_named(tmp_path):
    wrong = dict(SURVEY, **{"r4.jpg": [2.0, 9.0, 1.5]})  # as if r4 matched the wrong wall
    report = run_align(tmp_path, sorted(SURVEY), wrong)
    assert report["left_out_references"] == ["reference/images/r4.jpg"]
    assert report["rmse_m"] < 1e-6
    assert report["rmse_all_m"] > 1.0
    assert report["scale"] == pytest.approx(2.0, rel=1e-6)


def test_two_parts_at_different_scales_are_each_aligned_by_their_own_references(tmp_path):
    report = run_align(tmp_path, sorted(SURVEY), **TWO_PARTS)
    assert sorted(part["scale"] for part in report["parts"]) == pytest.approx([2.0, 10.0], rel=1e-6)
    assert sorted((p["first_image"], p["last_image"]) for p in report["parts"]) == [
        (session_image(0), session_image(5)), (session_image(6), session_image(11))]
    assert report["dropped_images"] == [] and report["left_out_references"] == []
    centres = aligned_centres(tmp_path)
    np.testing.assert_allclose(np.array([centres[i] for i in range(len(TRACK))]), TRACK, atol=1e-6)
    # Every 3-D point follows the part whose images see it.
    aligned = pycolmap.Reconstruction(tmp_path / "aligned")
    for point in aligned.points3D.values():
        seen_from = [aligned.image(el.image_id).projection_center() for el in point.track.elements]
        assert np.linalg.norm(point.xyz - seen_from[-1]) < 1e-6


def test_a_stretch_no_reference_confirms_is_left_unregistered_and_reported(tmp_path):
    # Images 8-11 grew on at another scale and no reference confirms them: r5, which sees image 8
    # but more of 5-7, registered through them and sits at the joint, far from its survey.
    other = {i: OTHER_WORLD_FROM_MODEL for i in range(8, 12)} | {"r5.jpg": OTHER_WORLD_FROM_MODEL}
    shared = {r: range(8) for r in FOUR} | {"r5.jpg": [5, 6, 7, 8]}
    report = run_align(tmp_path, [*FOUR, "r5.jpg"], world_from_model=other, shared=shared)
    assert len(report["parts"]) == 1
    assert report["dropped_images"] == [[session_image(8), session_image(11)]]
    assert report["kept_keyframes"] == 8 and report["kept_keyframe_fraction"] == pytest.approx(8 / 12)
    assert report["left_out_references"] == ["reference/images/r5.jpg"]
    assert report["parts"][0]["references_at_joint"] == ["reference/images/r5.jpg"]
    assert report["rmse_m"] < 1e-6
    centres = aligned_centres(tmp_path)
    assert sorted(centres) == list(range(8))
    np.testing.assert_allclose(np.array([centres[i] for i in range(8)]), TRACK[:8], atol=1e-6)


def test_too_little_on_a_confirmed_part_fails_the_session_naming_the_images(tmp_path):
    other = {i: OTHER_WORLD_FROM_MODEL for i in range(4, 12)}
    shared = {r: range(4) for r in FOUR}
    with pytest.raises(AlignmentError, match=r"session s01: only 4 of 12 keyframes.*min_kept_fraction=0\.5"
                                             r".*000004\.jpg.*000011\.jpg"):
        run_align(tmp_path, FOUR, world_from_model=other, shared=shared)
    assert not (tmp_path / "align.json").exists()
