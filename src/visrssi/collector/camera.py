"""Cameras for the collector, and the feed that pairs each payload with a frame.

Back-ends (`camera.backend` in the collector settings):
- `opencv`: any `cv2.VideoCapture` device: USB/UVC webcams, including a RealSense colour stream;
- `realsense`: the colour stream through pyrealsense2, when that package is installed;
- `twin`: the frames the synthetic twin rendered along one of its trajectories (a twin session's
  images), played back at their recorded times, so that everything can be tested without hardware.
"""

from __future__ import annotations

import asyncio
import json
import logging
import threading
import time
from abc import ABC, abstractmethod
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from visrssi.collector.settings import CameraSettings

log = logging.getLogger(__name__)


class CameraError(RuntimeError):
    """The camera cannot be opened or stopped delivering frames."""


class Camera(ABC):
    """A source of BGR frames (height x width x 3, uint8)."""

    @abstractmethod
    def read(self) -> np.ndarray:
        """Block until the next frame and return it, or raise CameraError."""

    @abstractmethod
    def describe(self) -> dict[str, Any]:
        """What session.json records under `camera`."""

    def close(self) -> None:
        pass


class OpenCVCamera(Camera):
    def __init__(self, device: int | str, width: int, height: int, fps: float):
        self._device = device
        self._capture = cv2.VideoCapture(device)
        if not self._capture.isOpened():
            raise CameraError(f"OpenCV cannot open camera {device!r}; check camera.opencv.device "
                              "(an index such as 0 for /dev/video0, or a device path)")
        for prop, value in ((cv2.CAP_PROP_FRAME_WIDTH, width), (cv2.CAP_PROP_FRAME_HEIGHT, height),
                            (cv2.CAP_PROP_FPS, fps)):
            self._capture.set(prop, value)

    def read(self) -> np.ndarray:
        ok, frame = self._capture.read()
        if not ok:
            raise CameraError(f"camera {self._device!r} delivered no frame")
        return frame

    def describe(self) -> dict[str, Any]:
        return {"backend": "opencv", "device": self._device,
                "width": int(self._capture.get(cv2.CAP_PROP_FRAME_WIDTH)),
                "height": int(self._capture.get(cv2.CAP_PROP_FRAME_HEIGHT)),
                "fps": float(self._capture.get(cv2.CAP_PROP_FPS))}

    def close(self) -> None:
        self._capture.release()


class RealSenseCamera(Camera):
    """The colour stream of an Intel RealSense through pyrealsense2 (an optional package)."""

    def __init__(self, serial: str | None, width: int, height: int, fps: int):
        try:
            import pyrealsense2 as rs
        except ImportError:
            raise CameraError("camera.backend realsense needs pyrealsense2 (`pip install pyrealsense2`); "
                              "or use backend opencv, which reads the RealSense colour stream as a UVC camera") from None
        self._rs = rs
        config = rs.config()
        if serial:
            config.enable_device(serial)
        config.enable_stream(rs.stream.color, width, height, rs.format.bgr8, fps)
        self._pipeline = rs.pipeline()
        try:
            profile = self._pipeline.start(config)
        except RuntimeError as err:
            raise CameraError(f"RealSense camera {serial or '(first found)'} cannot start: {err}") from None
        stream = profile.get_stream(rs.stream.color).as_video_stream_profile()
        intr = stream.get_intrinsics()
        self._description = {
            "backend": "realsense", "serial": profile.get_device().get_info(rs.camera_info.serial_number),
            "width": intr.width, "height": intr.height, "fps": stream.fps(),
            "intrinsics": {"model": "PINHOLE", "params": [intr.fx, intr.fy, intr.ppx, intr.ppy]},
        }

    def read(self) -> np.ndarray:
        try:
            frames = self._pipeline.wait_for_frames()
        except RuntimeError as err:
            raise CameraError(f"RealSense delivered no frame: {err}") from None
        return np.asanyarray(frames.get_color_frame().get_data()).copy()

    def describe(self) -> dict[str, Any]:
        return dict(self._description)

    def close(self) -> None:
        self._pipeline.stop()


def _first_naming_times(payloads: Path) -> dict[str, str]:
    """image -> received_at of the first line that names it."""
    first: dict[str, str] = {}
    with open(payloads, encoding="utf-8", errors="replace") as f:
        for line in f:
            try:
                record = json.loads(line)
            except ValueError:
                continue
            image = record.get("image") if isinstance(record, dict) else None
            if isinstance(image, str) and isinstance(record.get("received_at"), str):
                first.setdefault(image, record["received_at"])
    return first


class TwinCamera(Camera):
    """Plays a twin (or any recorded) session's images back at their times, `speed` times faster.

    Frame k is delivered (t_k - t_0) / speed seconds after the first read; after the last frame the
    trajectory starts over, as a real camera keeps delivering frames.
    """

    def __init__(self, raw_dir: str | Path, session: str, speed: float):
        self._folder = Path(raw_dir) / "sessions" / session
        payloads = self._folder / "payloads.jsonl"
        if not payloads.is_file():
            raise CameraError(f"camera.twin: {payloads} not found; generate the twin first "
                              "or point camera.twin.raw_dir/session at a session with images")
        named = {image: t for image, t in _first_naming_times(payloads).items() if (self._folder / image).is_file()}
        if not named:
            raise CameraError(f"camera.twin: {self._folder} has no images named in its payloads.jsonl")
        stamps = np.array([t.rstrip("Z") for t in named.values()], dtype="datetime64[ns]")
        order = np.argsort(stamps, kind="stable")
        names = list(named)
        self._images = [self._folder / names[i] for i in order]
        self._offsets_s = ((stamps[order] - stamps[order[0]]) / np.timedelta64(1, "s")).tolist()
        # One lap lasts the session plus one frame period, then the trajectory starts over.
        self._lap_s = self._offsets_s[-1] + (self._offsets_s[1] if len(self._offsets_s) > 1 else 1.0)
        self._speed = speed
        self._next = 0
        self._clock_start: float | None = None
        self._shape = self._load(0).shape

    def _load(self, k: int) -> np.ndarray:
        pixels = cv2.imread(str(self._images[k]), cv2.IMREAD_COLOR)
        if pixels is None:
            raise CameraError(f"camera.twin: cannot read {self._images[k]}")
        return pixels

    def read(self) -> np.ndarray:
        if self._clock_start is None:
            self._clock_start = time.monotonic()
        k = self._next % len(self._images)
        lap = self._next // len(self._images)
        due = self._clock_start + (lap * self._lap_s + self._offsets_s[k]) / self._speed
        time.sleep(max(0.0, due - time.monotonic()))
        self._next += 1
        return self._load(k)

    def describe(self) -> dict[str, Any]:
        return {"backend": "twin", "source": str(self._folder), "frames": len(self._images),
                "speed": self._speed, "width": self._shape[1], "height": self._shape[0]}


@dataclass(frozen=True)
class Frame:
    index: int        # counts the frames the camera delivered, so a reused frame is recognised
    pixels: np.ndarray
    grabbed_at: float  # time.monotonic()


class FrameFeed:
    """Frames for payloads.

    `latest`: a thread keeps the newest frame; each payload takes it, so payloads arriving faster
    than the camera share a frame. A frame older than `max_age_s` (a stalled camera) is not given.
    `per_payload`: each payload waits for a fresh frame of its own.
    """

    def __init__(self, camera: Camera, mode: str, first_frame_timeout_s: float, max_age_s: float):
        self.camera = camera
        self.mode = mode
        self.errors = 0
        self._first_frame_timeout_s = first_frame_timeout_s
        self._max_age_s = max_age_s
        self._count = 0
        self._latest: Frame | None = None
        self._first = threading.Event()
        self._stop = threading.Event()
        self._reader = ThreadPoolExecutor(max_workers=1, thread_name_prefix="camera")
        self._grabber: threading.Thread | None = None
        if mode == "latest":
            self._grabber = threading.Thread(target=self._grab_forever, name="camera-grabber", daemon=True)
            self._grabber.start()

    def _grab(self) -> Frame:
        pixels = self.camera.read()
        self._count += 1
        return Frame(self._count, pixels, time.monotonic())

    def _grab_forever(self) -> None:
        while not self._stop.is_set():
            try:
                self._latest = self._grab()
                self._first.set()
            except CameraError as err:
                self.errors += 1
                log.error("%s; retrying", err)
                self._stop.wait(0.5)

    async def frame(self) -> Frame | None:
        """The frame for the payload being stored now, or None when the camera has none to give."""
        if self.mode == "per_payload":
            try:
                return await asyncio.get_running_loop().run_in_executor(self._reader, self._grab)
            except CameraError as err:
                self.errors += 1
                log.error("%s", err)
                return None
        if not self._first.is_set():
            await asyncio.to_thread(self._first.wait, self._first_frame_timeout_s)
        latest = self._latest
        if latest is None or time.monotonic() - latest.grabbed_at > self._max_age_s:
            return None
        return latest

    def close(self) -> None:
        self._stop.set()
        if self._grabber is not None:
            self._grabber.join(timeout=5)
        self._reader.shutdown()
        self.camera.close()


def encode_jpeg(pixels: np.ndarray, quality: int) -> bytes:
    ok, data = cv2.imencode(".jpg", pixels, [cv2.IMWRITE_JPEG_QUALITY, quality])
    if not ok:
        raise CameraError("OpenCV could not encode the frame as JPEG")
    return data.tobytes()


def open_camera(settings: CameraSettings) -> Camera:
    """The back-end named by the `camera` section of the collector settings, with its own block."""
    backend = {"opencv": OpenCVCamera, "realsense": RealSenseCamera, "twin": TwinCamera}[settings.backend]
    return backend(**vars(getattr(settings, settings.backend)))
