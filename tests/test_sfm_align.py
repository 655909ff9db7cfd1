"""The alignment gates: too few registered reference images, and an RMSE past align.max_error_m."""

import json

import numpy as np
import pycolmap
import pytest

from visrssi.sfm.align import AlignmentError, align, read_locations

SETTINGS = {"align.min_common_images": 3, "align.max_error_m": 0.25, "align.max_outlier_fraction": 0.2}
# World positions of four reference cameras, and a world-from-model Sim3 (scale 2, 90 deg about z).
SURVEY = {"r1.jpg": [1.0, 1.0, 1.2], "r2.jpg": [9.0, 1.0, 1.2], "r3.jpg": [9.0, 7.0, 1.2], "r4.jpg": [2.0, 6.0, 1.5],
          "r5.jpg": [14.0, 2.0, 1.2], "r6.jpg": [12.0, 9.0, 1.3]}
FOUR = ["r1.jpg", "r2.jpg", "r3.jpg", "r4.jpg"]
WORLD_FROM_MODEL = pycolmap.Sim3d(2.0, pycolmap.Rotation3d(np.array([0, 0, np.sqrt(0.5), np.sqrt(0.5)])),
                                  np.array([3.0, -1.0, 0.5]))


def write_model(folder, references, session_images=2):
    """A model whose reference cameras sit where WORLD_FROM_MODEL maps them onto their survey."""
    model_from_world = WORLD_FROM_MODEL.inverse()
    rec = pycolmap.Reconstruction()
    rec.add_camera_with_trivial_rig(pycolmap.Camera.create_from_model_name(1, "PINHOLE", 500.0, 640, 480))
    names = [f"reference/images/{r}" for r in references]
    names += [f"sessions/s01/images/{i:06d}.jpg" for i in range(session_images)]
    for image_id, name in enumerate(names, start=1):
        world_centre = np.array(SURVEY.get(name.rsplit("/", 1)[-1], [5.0, 5.0, 1.2]))
        centre = model_from_world * world_centre
        # Identity rotation: the centre -R^T t is then simply -t.
        pose = pycolmap.Rigid3d(pycolmap.Rotation3d(), -centre)
        rec.add_image_with_trivial_frame(pycolmap.Image(name=name, camera_id=1, image_id=image_id), pose)
    folder.mkdir()
    rec.write(folder)
    return folder


def write_locations(path, survey):
    path.write_text("".join(f"{name} {x} {y} {z}\n" for name, (x, y, z) in survey.items()))
    return path


def run_align(tmp_path, references, survey=SURVEY):
    sparse = write_model(tmp_path / "sparse", references)
    locations = write_locations(tmp_path / "locations.txt", survey)
    return align(sparse, locations, "s01", tmp_path / "aligned", tmp_path / "align.json", SETTINGS)


def test_alignment_recovers_the_sim3_and_writes_a_model_in_world_metres(tmp_path):
    report = run_align(tmp_path, ["r1.jpg", "r2.jpg", "r3.jpg", "r4.jpg"])
    assert report["scale"] == pytest.approx(2.0, rel=1e-6)
    assert report["rmse_m"] < 1e-6
    assert report["registered_references"] == [f"reference/images/r{i}.jpg" for i in range(1, 5)]
    aligned = pycolmap.Reconstruction(tmp_path / "aligned")
    centre = aligned.find_image_with_name("reference/images/r3.jpg").projection_center()
    np.testing.assert_allclose(centre, SURVEY["r3.jpg"], atol=1e-6)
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


def test_two_references_of_six_far_off_still_fail(tmp_path):
    wrong = dict(SURVEY, **{"r4.jpg": [2.0, 9.0, 1.5], "r5.jpg": [14.0, 5.0, 1.2]})
    with pytest.raises(AlignmentError, match=r"leaving out 1 "):
        run_align(tmp_path, sorted(SURVEY), wrong)


def test_locations_file_with_a_bad_line_names_the_line(tmp_path):
    path = tmp_path / "locations.txt"
    path.write_text("r1.jpg 1 2 3\nr2.jpg 1 two 3\n")
    with pytest.raises(ValueError, match=r"locations.txt:2: expected '<image name> X Y Z'"):
        read_locations(path)
