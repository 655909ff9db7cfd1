"""Keyframe selection and the image checks that skip bad images with a reason."""

from dataclasses import replace

import cv2
import numpy as np
import pandas as pd
import pytest

from visrssi.sfm.keyframes import nearest_to_grid, select_keyframes
from visrssi.sfm.settings import KeyframeSettings

S = 1_000_000_000
SETTINGS = KeyframeSettings(select="time", interval_s=1.0, min_flow_px=12, max_interval_s=10.0)


def test_time_grid_picks_the_image_nearest_each_interval_despite_jitter():
    # 5 Hz with POST jitter; multiples of 1 s from t0 = 0 are nearest to 0.0, 1.02, 1.97 and 3.01 s.
    t = (np.array([0.0, 0.21, 0.39, 0.62, 0.8, 1.02, 1.2, 1.4, 1.61, 1.79, 1.97, 2.2, 3.01]) * S).astype(np.int64)
    assert nearest_to_grid(t, S).tolist() == [0, 5, 10, 12]


def test_time_grid_keeps_every_image_when_the_camera_is_slower_than_the_interval():
    t = np.arange(6) * 2 * S
    assert nearest_to_grid(t, S).tolist() == list(range(6))


@pytest.fixture
def texture():
    rng = np.random.default_rng(0)
    return cv2.GaussianBlur((rng.random((240, 400)) * 255).astype(np.uint8), (0, 0), 2.0)


def write_session(folder, frames):
    (folder / "images").mkdir(parents=True)
    names = []
    for i, frame in enumerate(frames):
        name = f"images/{i:06d}.jpg"
        cv2.imwrite(str(folder / name), frame)
        names.append(name)
    return pd.DataFrame({"image": names, "t": np.arange(len(frames)) * (S // 5)})


def test_bad_images_are_skipped_with_a_reason_and_never_become_keyframes(tmp_path, texture):
    frames = [texture[:120, i * 4:i * 4 + 160] for i in range(6)]
    images = write_session(tmp_path, frames)
    (tmp_path / "images/000001.jpg").write_bytes(b"\xff\xd8 not a jpeg \xff\xd9")
    (tmp_path / "images/000003.jpg").unlink()
    cv2.imwrite(str(tmp_path / "images/000004.jpg"), texture[:60, :80])
    table = select_keyframes(images, tmp_path, replace(SETTINGS, select="all"), (160, 120))
    reasons = dict(zip(table["image"], table["reason"]))
    assert reasons["images/000001.jpg"].startswith("unreadable")
    assert reasons["images/000003.jpg"].startswith("missing")
    assert reasons["images/000004.jpg"] == "size 80x60 differs from the site.json camera 160x120"
    assert table["usable"].tolist() == [True, False, True, False, False, True]
    assert table["keyframe"].tolist() == table["usable"].tolist()


def test_motion_selection_adds_a_keyframe_once_the_view_has_moved_enough(tmp_path, texture):
    # The camera pans 5 px per image; with min_flow_px 12 every third image is a keyframe.
    frames = [texture[40:160, i * 5:i * 5 + 200] for i in range(10)]
    images = write_session(tmp_path, frames)
    table = select_keyframes(images, tmp_path, replace(SETTINGS, select="motion"))
    assert np.flatnonzero(table["keyframe"]).tolist() == [0, 3, 6, 9]


def test_motion_selection_still_adds_keyframes_when_the_robot_stands_still(tmp_path, texture):
    images = write_session(tmp_path, [texture[:120, :160]] * 12)  # 5 Hz for 2.2 s
    settings = replace(SETTINGS, select="motion", max_interval_s=1.0)
    table = select_keyframes(images, tmp_path, settings)
    assert np.flatnonzero(table["keyframe"]).tolist() == [0, 5, 10]
