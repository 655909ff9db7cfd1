"""Shared helpers for the collector tests: settings, Minew bodies, a session for the twin camera."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import yaml

from visrssi.collector import settings as collector_settings
from visrssi.core.config import merge

GATEWAYS = [
    {"name": "gw1", "mac": "AC233FC001EA", "token": "tok-gw1-0123456789abcdef"},
    {"name": "gw2", "mac": "AC233FC001EB", "token": "tok-gw2-0123456789abcdef"},
]
TARGET, STATIC = "AC233FA03208", "AC233FA018E3"
SITE = {"site": "test-site", "beacons": [{"mac": TARGET, "role": "target"}, {"mac": STATIC, "role": "static"}]}


def minew_body(gateway_mac: str, timestamp: str, rssi: int, beacon: str = TARGET) -> str:
    """A JSON-LONG upload: the gateway element, then one reading."""
    return json.dumps([
        {"timestamp": timestamp, "type": "Gateway", "mac": gateway_mac, "gatewayFree": 98, "gatewayLoad": 0.05},
        {"timestamp": timestamp, "type": "iBeacon", "mac": beacon, "bleName": "", "rssi": rssi,
         "ibeaconUuid": "E2C56DB5DFFB48D2B060D0F5A71096E0", "ibeaconMajor": 1, "ibeaconMinor": 3},
    ], separators=(",", ":"))


def write_camera_session(raw_dir: Path, session: str = "cam", frames: int = 4, period_s: float = 0.05) -> None:
    """A session with `frames` small images `period_s` apart, for the `twin` camera to play back."""
    folder = raw_dir / "sessions" / session
    (folder / "images").mkdir(parents=True)
    lines = []
    for k in range(frames):
        pixels = np.full((24, 32, 3), 40 * k % 256, dtype=np.uint8)
        cv2.imwrite(str(folder / "images" / f"{k:06d}.jpg"), pixels)
        ms = int(k * period_s * 1000)
        lines.append(json.dumps({"seq": k + 1, "received_at": f"2026-12-01T10:00:{ms // 1000:02d}.{ms % 1000:03d}Z",
                                 "gateway_hint": "10.0.0.1", "image": f"images/{k:06d}.jpg", "body": "[]"}))
    (folder / "payloads.jsonl").write_text("\n".join(lines) + "\n")


def collector_settings_for(tmp_path: Path, **overrides) -> dict:
    """Validated settings: a fresh raw dir, a free port, the twin camera on a tiny session."""
    cameras = tmp_path / "camera-source"
    if not cameras.exists():
        write_camera_session(cameras)
    settings = {
        "raw_dir": str(tmp_path / "raw"), "session": "s01",
        "listen": {"host": "127.0.0.1", "port": 0},
        "site": SITE, "gateways": GATEWAYS,
        "camera": {"backend": "twin", "twin": {"raw_dir": str(cameras), "session": "cam", "speed": 1.0}},
    }
    return collector_settings.validate(merge(settings, overrides))


def write_settings(path: Path, settings: dict) -> Path:
    path.write_text(yaml.safe_dump(settings))
    return path
