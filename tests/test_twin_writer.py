"""The twin writes the raw contract exactly, deterministically, and renders usable frames."""

import json
import re
from datetime import datetime

import cv2
import numpy as np
import pandas as pd
import pytest

from visrssi.core import config
from visrssi.twin import writer
from visrssi.twin.settings import TwinSessionSettings

ISO_MS = re.compile(r"^\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\.\d{3}Z$")
ISO_ANY = re.compile(r"^\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d(\.\d{3})?Z$")
# OpenCV SIFT keypoints (default settings): the default twin's 300 degraded frames have at least 165
# (median 849 and 1206 per session), its reference images at least 675; see docs/twin.md.
SIFT_FLOOR = 150


def twin_settings(**twin):
    return TwinSessionSettings.from_config(config.load(overrides={"twin": twin}))


def parse_iso(text):
    return datetime.fromisoformat(text.replace("Z", "+00:00"))


@pytest.fixture(scope="module")
def payload_only(tmp_path_factory):
    raw = tmp_path_factory.mktemp("raw")
    cfg = twin_settings(duration_s=40.0, render=False)
    writer.write_site(cfg, raw)
    writer.write_session(cfg, "s01", raw)
    return raw


def test_site_json_lists_gateways_beacons_and_camera(payload_only):
    site = json.loads((payload_only / "site.json").read_text())
    assert [g["name"] for g in site["gateways"]] == ["gw1", "gw2", "gw3", "gw4", "gw5"]
    assert all(re.fullmatch(r"[0-9A-F]{12}", g["mac"]) and len(g["position"]) == 3 for g in site["gateways"])
    roles = [b["role"] for b in site["beacons"]]
    assert roles.count("target") == 3 and roles.count("static") == 7
    assert site["camera"]["model"] == "PINHOLE" and site["camera"]["width"] == 640
    lines = (payload_only / "reference" / "locations.txt").read_text().splitlines()
    assert len(lines) >= 5
    assert all((payload_only / "reference" / "images" / line.split()[0]).is_file() for line in lines)


def test_payloads_follow_the_contract(payload_only):
    folder = payload_only / "sessions" / "s01"
    meta = json.loads((folder / "session.json").read_text())
    start, end = parse_iso(meta["start_time"]), parse_iso(meta["end_time"])
    assert (end - start).total_seconds() == 40.0 and meta["session"] == "s01"
    site = json.loads((payload_only / "site.json").read_text())
    gateway_macs = [g["mac"] for g in site["gateways"]]
    lines = [json.loads(line) for line in (folder / "payloads.jsonl").read_text().splitlines()]
    assert [p["seq"] for p in lines] == list(range(1, len(lines) + 1))
    assert len(lines) > 5 * 30  # about one upload per gateway and second, a few missed
    received = [parse_iso(p["received_at"]) for p in lines]
    assert received == sorted(received) and start <= received[0] and received[-1] <= end
    assert all(ISO_MS.match(p["received_at"]) for p in lines)
    images = [p["image"] for p in lines]
    assert images == sorted(images) and all(re.fullmatch(r"images/\d{6}\.jpg", i) for i in images)
    stamp_kinds, types = set(), set()
    for p in lines:
        body = json.loads(p["body"])
        head = body[0]
        assert head["type"] == "Gateway" and head["mac"] == gateway_macs[int(p["gateway_hint"][-1]) - 1]
        for reading in body[1:]:
            types.add(reading["type"])
            assert isinstance(reading["rssi"], int) and -100 <= reading["rssi"] < 0
            assert ISO_ANY.match(reading["timestamp"])
            stamp_kinds.add("." in reading["timestamp"])
    assert types == {"iBeacon", "Unknown"} and stamp_kinds == {True, False}


def test_truth_has_every_image_and_second(payload_only):
    truth = pd.read_parquet(payload_only / "truth" / "s01.parquet")
    assert list(truth.columns) == ["kind", "t", "image", "x", "y", "z", "yaw"]
    assert truth["t"].dtype == np.int64 and truth["x"].dtype == np.float64
    frames, seconds = truth[truth.kind == "image"], truth[truth.kind == "second"]
    assert 38 <= len(frames) <= 40 and len(seconds) == 41 and seconds["image"].isna().all()
    assert frames["image"].iloc[0] == "images/000001.jpg" and frames["image"].is_unique
    # The contract's image time is the received_at of the first POST naming it.
    lines = [json.loads(line) for line in
             (payload_only / "sessions" / "s01" / "payloads.jsonl").read_text().splitlines()]
    first_post = {}
    for p in lines:
        first_post.setdefault(p["image"], parse_iso(p["received_at"]))
    for name, t in zip(frames["image"], frames["t"]):
        assert first_post[name] == pd.Timestamp(t, tz="UTC").to_pydatetime()
    assert np.all(np.diff(seconds["t"]) == 1_000_000_000)
    # Rendering off: the folder exists, empty, and session.json says so.
    assert list((payload_only / "sessions" / "s01" / "images").iterdir()) == []


def test_same_seed_gives_byte_identical_payloads(tmp_path):
    def payloads(name, **twin):
        raw = tmp_path / name
        writer.write_session(twin_settings(duration_s=20.0, render=False, **twin), "s02", raw)
        return (raw / "sessions" / "s02" / "payloads.jsonl").read_bytes()

    first = payloads("a")
    assert payloads("b") == first
    assert payloads("c", sessions=9) == first  # more sessions never change an existing one
    assert payloads("d", seed=8) != first


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    raw = tmp_path_factory.mktemp("rendered")
    cfg = twin_settings(duration_s=6.0)
    writer.write_site(cfg, raw, threads=2)
    writer.write_session(cfg, "s01", raw, threads=2)
    return cfg, raw


def test_rendered_frames_are_deterministic_across_thread_counts(rendered, tmp_path):
    cfg, raw = rendered
    writer.write_session(cfg, "s01", tmp_path, threads=1)
    names = sorted(p.name for p in (raw / "sessions" / "s01" / "images").iterdir())
    assert names == [f"{k:06d}.jpg" for k in range(1, len(names) + 1)] and len(names) >= 5
    for name in names:
        assert (tmp_path / "sessions" / "s01" / "images" / name).read_bytes() == \
            (raw / "sessions" / "s01" / "images" / name).read_bytes()


def test_degraded_frames_keep_enough_sift_features(rendered):
    _, raw = rendered
    sift = cv2.SIFT_create()
    frames = sorted((raw / "sessions" / "s01" / "images").glob("*.jpg"))
    frames += sorted((raw / "reference" / "images").glob("*.jpg"))
    for path in frames:
        gray = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
        assert gray.shape == (480, 640)
        assert len(sift.detect(gray, None)) >= SIFT_FLOOR, path.name


def test_degradation_adds_noise_and_blur(rendered):
    cfg, _ = rendered
    twin = writer.Twin(cfg)
    pose = (8.0, 3.5, 1.2, 0.5)
    clean = (twin.renderer.render(*pose) * 255).astype(np.float32)
    moving = writer.FrameMotion(0.4, np.radians(20), 0.0, (1.0, 1.0, 1.0))
    degraded = twin.degrader.apply(twin.renderer.render(*pose), moving, np.random.default_rng(0))
    diff = degraded.astype(np.float32) - clean
    assert 2.0 < diff.std() < 40.0
    # Turning blurs sideways: horizontal gradients drop more than vertical ones.
    gx = lambda im: np.abs(np.diff(im.mean(axis=2), axis=1)).mean()  # noqa: E731
    gy = lambda im: np.abs(np.diff(im.mean(axis=2), axis=0)).mean()  # noqa: E731
    still = twin.degrader.apply(twin.renderer.render(*pose), writer.STILL, np.random.default_rng(0))
    assert gx(degraded) / gx(still) < gy(degraded) / gy(still)
