"""Pose maths of the SfM chain against hand-computed values: camera centres, Sim3, interpolation."""

from dataclasses import replace

import numpy as np
import pycolmap
import pytest

from visrssi.core import config
from visrssi.sfm.poses import camera_centres, interpolate_by_time
from visrssi.sfm.settings import MapSettings

# 90 degrees about z: R = [[0, -1, 0], [1, 0, 0], [0, 0, 1]], so R (x, y, z) = (-y, x, z).
QUARTER_TURN_Z = pycolmap.Rotation3d(np.array([0.0, 0.0, np.sqrt(0.5), np.sqrt(0.5)]))


def model_with_images(cam_from_world: dict[str, pycolmap.Rigid3d]) -> pycolmap.Reconstruction:
    rec = pycolmap.Reconstruction()
    rec.add_camera_with_trivial_rig(pycolmap.Camera.create_from_model_name(1, "PINHOLE", 500.0, 640, 480))
    for image_id, (name, pose) in enumerate(cam_from_world.items(), start=1):
        rec.add_image_with_trivial_frame(pycolmap.Image(name=name, camera_id=1, image_id=image_id), pose)
    return rec


def test_camera_centre_is_minus_r_transpose_t_and_only_session_images_are_listed():
    # R^T (1, 2, 3) = (2, -1, 3), so the centre -R^T t is (-2, 1, -3).
    rec = model_with_images({
        "sessions/s01/images/000001.jpg": pycolmap.Rigid3d(QUARTER_TURN_Z, np.array([1.0, 2.0, 3.0])),
        "reference/images/r1.jpg": pycolmap.Rigid3d(),
        "sessions/s02/images/000001.jpg": pycolmap.Rigid3d(),
    })
    centres = camera_centres(rec, "s01")
    assert centres["image"].tolist() == ["images/000001.jpg"]
    np.testing.assert_allclose(centres[["x", "y", "z"]].to_numpy()[0], [-2.0, 1.0, -3.0], atol=1e-12)


def test_sim3_transform_moves_the_camera_centre_to_s_r_c_plus_t():
    # Centre c = (-2, 1, -3); R c = (-1, -2, -3); 2 R c + (10, 0, 0) = (8, -4, -6).
    rec = model_with_images({
        "sessions/s01/images/000001.jpg": pycolmap.Rigid3d(QUARTER_TURN_Z, np.array([1.0, 2.0, 3.0])),
    })
    rec.transform(pycolmap.Sim3d(2.0, QUARTER_TURN_Z, np.array([10.0, 0.0, 0.0])))
    centre = camera_centres(rec, "s01")[["x", "y", "z"]].to_numpy()[0]
    np.testing.assert_allclose(centre, [8.0, -4.0, -6.0], atol=1e-12)


def test_interpolation_is_linear_in_time_and_stops_at_long_gaps_and_the_ends():
    s = 1_000_000_000
    t = np.array([0, 1, 2, 4, 5, 20, 30]) * s
    known = np.array([False, True, False, True, True, False, True])
    xyz = np.full((7, 3), np.nan)
    xyz[1], xyz[3], xyz[4], xyz[6] = [0, 0, 0], [3, 6, 9], [4, 0, 0], [0, 0, 0]
    out, filled = interpolate_by_time(t, known, xyz, max_gap_s=5)
    # t=2 lies between t=1 (0,0,0) and t=4 (3,6,9): a third of the way.
    np.testing.assert_allclose(out[2], [1, 2, 3])
    assert filled.tolist() == [False, False, True, False, False, False, False]
    assert np.isnan(out[0]).all()  # before the first registered image: no extrapolation
    assert np.isnan(out[5]).all()  # 5 s -> 30 s is a 25 s gap, beyond max_gap_s
    np.testing.assert_array_equal(out[known], xyz[known])


def test_interpolation_with_nothing_registered_fills_nothing():
    out, filled = interpolate_by_time(np.arange(3), np.zeros(3, bool), np.full((3, 3), np.nan), 5)
    assert not filled.any() and np.isnan(out).all()
