"""Labels that flag themselves, and the images beyond the last registered one, on hand-made tracks."""

from dataclasses import replace

import numpy as np
import pandas as pd
import pycolmap

from visrssi.sfm.audit import flag_report
from visrssi.sfm.flags import chunk_spread_m, image_evidence, label_flags, off_floor_flags
from visrssi.sfm.poses import extrapolate_ends
from visrssi.sfm.settings import PoseSettings
from visrssi.testing.project import defaults

# The schema's defaults, with the alignment bounds of the toy tracks (visrssi.testing.sfm_toy).
SETTINGS = replace(defaults(PoseSettings, max_off_floor_m=0.15, min_points=15, max_reprojection_px=2.0),
                   max_speed_m_s=1.0, max_error_m=0.25)
S = 1_000_000_000


def track(n=20, speed=0.4, height=1.2):
    """A robot driving east at `speed` m/s, one image a second, camera at `height`."""
    return pd.DataFrame({"image": [f"images/{i:06d}.jpg" for i in range(n)], "t": np.arange(n) * S,
                         "x": speed * np.arange(n), "y": np.full(n, 4.0), "z": np.full(n, height)})


def evidence(table, points=200, error=0.5, chunk_spread_m=np.nan):
    return pd.DataFrame({"image": table["image"], "points": points, "reprojection_px": error,
                         "chunk_spread_m": chunk_spread_m})


def test_good_labels_are_not_flagged():
    table = track()
    assert (label_flags(table, evidence(table), SETTINGS) == "").all()


def test_a_label_metres_off_its_neighbours_is_flagged_as_a_jump_and_only_it():
    table = track()
    table.loc[7, ["x", "y"]] = [2.8 + 3.1, 4.0]  # 3.1 m ahead of where the robot was
    flags = label_flags(table, evidence(table), SETTINGS)
    assert flags[7] == "jump" and (flags.drop(7) == "").all()


def test_a_label_half_a_metre_off_at_walking_pace_is_flagged_though_no_step_is_too_fast():
    table = track()
    table.loc[7, "y"] += 0.6  # its steps (0.72 m in 1 s) stay under the 1.25 m the speed test allows
    flags = label_flags(table, evidence(table), SETTINGS)
    assert flags[7] == "jump" and (flags.drop(7) == "").all()


def test_two_misplaced_labels_together_are_both_flagged():
    table = track()
    table.loc[[10, 11], "y"] = 7.0
    flags = label_flags(table, evidence(table), SETTINGS)
    assert flags[[10, 11]].tolist() == ["jump", "jump"] and (flags.drop([10, 11]) == "").all()


def test_a_camera_off_the_floor_plane_is_flagged_even_on_a_tilted_plane():
    table = track()
    table["z"] = 1.2 + 0.05 * table["x"]  # the alignment left the floor tilted by 3 degrees
    table.loc[5, "z"] += 0.4
    flags = label_flags(table, evidence(table), SETTINGS)
    assert flags[5] == "off_floor" and (flags.drop(5) == "").all()
    assert not off_floor_flags(table[["x", "y", "z"]].to_numpy()[:2], 0.15).any()  # too few for a plane


def test_an_image_that_no_overlapping_chunk_places_where_the_merge_does_is_flagged_chunks_and_only_it():
    table = track()
    spread = np.full(len(table), np.nan)
    spread[[8, 9, 10]] = [0.02, 0.6, 0.2]  # held by two chunks each; the merge puts 9 0.6 m from both
    flags = label_flags(table, evidence(table, chunk_spread_m=spread), SETTINGS)
    assert flags[9] == "chunks" and (flags.drop(9) == "").all()


def test_the_chunks_spread_is_scaled_to_metres_by_the_alignment():
    aligned = track(n=5)
    mapped = aligned.assign(x=aligned["x"] / 4, y=aligned["y"] / 4, z=aligned["z"] / 4)  # a model at 1/4 scale
    spread = [{"name": "sessions/s01/images/000002.jpg", "chunks": 2, "spread": 0.1},
              {"name": "reference/images/ref01.jpg", "chunks": 3, "spread": 0.3}]
    table = chunk_spread_m(spread, mapped, aligned, "s01")
    assert table["image"].tolist() == ["images/000002.jpg"]  # the reference is no label of the session
    np.testing.assert_allclose(table["chunk_spread_m"], [0.4])


def test_a_hand_held_cameras_heights_widen_the_bound_yet_a_label_far_off_is_still_flagged():
    # Camera heights spread +-0.22 m about the plane, as in a hand-held phone capture of street photos.
    table = track(n=40)
    table["z"] = 1.4 + np.random.default_rng(0).uniform(-0.22, 0.22, len(table))
    assert (label_flags(table, evidence(table), SETTINGS) == "").all()
    table.loc[20, "z"] += 1.2
    flags = label_flags(table, evidence(table), SETTINGS)
    assert flags[20] == "off_floor" and (flags.drop(20) == "").all()


def test_a_session_whose_images_all_reproject_worse_flags_only_its_outlier():
    table = track(n=40)
    errors = 2.6 + np.random.default_rng(1).normal(0, 0.1, len(table))  # above the 2 px setting, all alike
    assert (label_flags(table, evidence(table, error=errors), SETTINGS) == "").all()
    errors[12] = 6.0
    flags = label_flags(table, evidence(table, error=errors), SETTINGS)
    assert flags[12] == "reprojection" and (flags.drop(12) == "").all()


def test_weak_evidence_is_flagged_with_every_reason_that_applies():
    table = track()
    weak = evidence(table)
    weak.loc[3, "points"] = 12
    weak.loc[4, "reprojection_px"] = 3.5
    weak.loc[6, ["points", "reprojection_px"]] = [9, 2.5]
    flags = label_flags(table, weak, SETTINGS)
    assert flags[[3, 4, 6]].tolist() == ["few_points", "reprojection", "few_points+reprojection"]
    assert (flags.drop([3, 4, 6]) == "").all()


def test_rows_without_a_position_carry_no_flag():
    table = track()
    table.loc[2:4, ["x", "y", "z"]] = np.nan
    flags = label_flags(table, evidence(table), SETTINGS)
    assert (flags == "").all()


def test_reprojection_error_is_measured_against_the_observed_keypoints():
    rec = pycolmap.Reconstruction()
    rec.add_camera_with_trivial_rig(pycolmap.Camera.create_from_model_name(1, "PINHOLE", 500.0, 640, 480))
    # Two points straight ahead of a camera at the origin project to (320, 240) and (370, 240);
    # the keypoints lie 3 px and 1 px off them.
    points2D = pycolmap.Point2DList([pycolmap.Point2D(np.array([323.0, 240.0])),
                                     pycolmap.Point2D(np.array([370.0, 241.0])),
                                     pycolmap.Point2D(np.array([100.0, 100.0]))])
    rec.add_image_with_trivial_frame(pycolmap.Image(name="sessions/s01/images/000001.jpg", points2D=points2D,
                                                    camera_id=1, image_id=1), pycolmap.Rigid3d())
    for index, xyz in enumerate(([0.0, 0.0, 5.0], [0.5, 0.0, 5.0])):
        point = pycolmap.Track()
        point.add_element(1, index)
        rec.add_point3D(np.array(xyz), point)
    table = image_evidence(rec, "s01")
    assert table["image"].tolist() == ["images/000001.jpg"] and table["points"].tolist() == [2]
    np.testing.assert_allclose(table["reprojection_px"], [2.0])


def test_images_after_the_last_registered_one_are_extrapolated_within_the_gap():
    t = np.array([0.0, 0.2, 1.0, 2.0, 2.4, 2.8, 9.0]) * S
    known = np.array([False, False, True, True, False, False, False])
    xyz = np.full((7, 3), np.nan)
    xyz[2], xyz[3] = [1.0, 0.0, 1.2], [1.5, 0.0, 1.2]  # 0.5 m/s east
    out, filled = extrapolate_ends(t, known, xyz, max_gap_s=5)
    np.testing.assert_allclose(out[[0, 1, 4, 5], 0], [0.5, 0.6, 1.7, 1.9])
    assert filled.tolist() == [True, True, False, False, True, True, False]  # 9 s is 7 s past the last
    assert np.isnan(out[6]).all()
    np.testing.assert_array_equal(out[known], xyz[known])


def test_one_registered_image_holds_its_position_within_the_gap():
    t = np.array([0.0, 1.0, 2.0]) * S
    xyz = np.full((3, 3), np.nan)
    xyz[1] = [1.0, 2.0, 1.2]
    out, filled = extrapolate_ends(t, np.array([False, True, False]), xyz, max_gap_s=5)
    assert filled.tolist() == [True, False, True]
    np.testing.assert_allclose(out, [[1.0, 2.0, 1.2]] * 3)


def test_the_audit_counts_flags_per_reason_and_scores_what_they_catch_and_lose():
    table = pd.DataFrame({
        "source": ["sfm", "sfm", "flagged", "flagged", "flagged", "interpolated", "sfm"],
        "flag": ["", "", "jump", "off_floor+reprojection", "few_points", "", ""],
        "error_2d_m": [0.01, 0.9, 3.1, 0.02, 0.7, 0.6, np.nan]})
    report = flag_report(table)
    assert report["by_reason"] == {"jump": 1, "off_floor": 1, "reprojection": 1, "few_points": 1, "chunks": 0}
    # Of the model's labels with a reference, 3 are over 0.5 m off (0.9 kept, 3.1 and 0.7 caught)
    # and 2 are good (0.01 kept, 0.02 lost); the interpolated image is no label of the model.
    assert (report["flagged"], report["bad_labels"], report["bad_caught"]) == (3, 3, 2)
    assert (report["good_labels"], report["good_lost"]) == (2, 1)
