"""The camera back-ends: OpenCV on a real capture source, the twin playback, the optional RealSense."""

from __future__ import annotations

import importlib.util
import time

import cv2
import numpy as np
import pytest

from visrssi.collector import settings as collector_settings
from visrssi.collector.camera import CameraError, OpenCVCamera, TwinCamera, encode_jpeg, open_camera
from visrssi.testing.collector import write_camera_session

GATEWAY = {"mac": "AC233FC001EA", "name": "gw1", "token": "a-token-of-16-chars"}


def camera_settings(**camera) -> collector_settings.CameraSettings:
    """The collector settings' `camera` block with the schema's defaults and `camera` over them."""
    validated = collector_settings.validate({"gateways": [GATEWAY], "camera": camera})
    return collector_settings.CameraSettings.from_mapping(validated["camera"])


def opencv(device: str) -> OpenCVCamera:
    defaults = camera_settings().opencv
    return OpenCVCamera(device, defaults.width, defaults.height, defaults.fps)


def test_opencv_backend_reads_frames_from_a_capture_source(tmp_path):
    video = tmp_path / "walk.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 10, (64, 48))
    for level in (30, 120, 210):
        writer.write(np.full((48, 64, 3), level, dtype=np.uint8))
    writer.release()
    camera = opencv(str(video))
    try:
        levels = [int(camera.read().mean().round(-1)) for _ in range(3)]
        assert levels == [30, 120, 210]
        assert camera.describe()["width"] == 64
        with pytest.raises(CameraError, match="delivered no frame"):
            camera.read()
    finally:
        camera.close()


def test_opencv_backend_names_a_device_it_cannot_open(tmp_path):
    with pytest.raises(CameraError, match="camera.opencv.device"):
        opencv(str(tmp_path / "no-such-camera"))


def test_twin_backend_plays_frames_at_their_times_and_loops(tmp_path):
    write_camera_session(tmp_path, "cam", frames=3, period_s=0.1)
    camera = TwinCamera(tmp_path, "cam", speed=2.0)
    began = time.monotonic()
    levels = [int(camera.read().mean().round()) for _ in range(4)]
    elapsed = time.monotonic() - began
    assert levels == [0, 40, 80, 0]
    assert elapsed >= 0.15 - 0.01  # the 4th frame starts lap 2: (0.2 + 0.1) s at speed 2
    assert camera.describe() == {"backend": "twin", "source": str(tmp_path / "sessions/cam"), "frames": 3,
                                 "speed": 2.0, "width": 32, "height": 24}


def test_twin_backend_needs_a_session_with_images(tmp_path):
    with pytest.raises(CameraError, match="generate the twin first"):
        TwinCamera(tmp_path, "missing", speed=1.0)


@pytest.mark.skipif(importlib.util.find_spec("pyrealsense2") is not None, reason="pyrealsense2 is installed")
def test_realsense_backend_without_its_package_says_what_to_install():
    with pytest.raises(CameraError, match="pip install pyrealsense2"):
        open_camera(camera_settings(backend="realsense"))


def test_frames_are_encoded_as_jpeg():
    data = encode_jpeg(np.zeros((8, 8, 3), dtype=np.uint8), quality=80)
    assert data[:2] == b"\xff\xd8" and data[-2:] == b"\xff\xd9"
