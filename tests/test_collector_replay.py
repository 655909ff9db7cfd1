"""`visrssi replay`: gateway attribution, exact bodies, pacing, and a round trip through the real service."""

from __future__ import annotations

import asyncio
import base64
import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

import cv2
import pytest

from visrssi.collector.replay import Post, load_posts, replay
from visrssi.collector.settings import validate
from visrssi.core import config as pipeline_config
from visrssi.parse import parse_session
from visrssi.parse.settings import ParseSettings
from visrssi.testing.collector import GATEWAYS, collector_settings_for, minew_body, write_settings
from visrssi.testing.project import defaults
from visrssi.testing.service import ServiceProcess
from visrssi.twin import writer
from visrssi.twin.settings import TwinSessionSettings

TOKENS = {g["name"]: g["token"] for g in GATEWAYS}
MAC1, MAC2 = GATEWAYS[0]["mac"], GATEWAYS[1]["mac"]


def write_payloads(path: Path, records: list[dict]) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("".join(json.dumps(r) + "\n" for r in records))
    return path


def record(seq: int, second: float, hint: str, body: str, **extra) -> dict:
    return {"seq": seq, "received_at": f"2026-12-01T10:00:{second:06.3f}Z", "gateway_hint": hint,
            "image": None, "body": body, **extra}


def parse_unbounded(raw_dir: Path, session: str = "s01"):
    """Parse with the session-span check off: replayed bodies keep their original timestamps."""
    folder = raw_dir / "sessions" / session
    return parse_session(folder / "payloads.jsonl", folder / "session.json", raw_dir / "site.json",
                         defaults(ParseSettings, session_slack_s=1e9))


def test_posts_are_attributed_by_gateway_element_then_by_sender(tmp_path):
    raw = b"\xff not text"
    path = write_payloads(tmp_path / "p.jsonl", [
        record(1, 0.0, "10.0.0.1", minew_body(MAC1, "2026-12-01T10:00:00Z", -60)),
        record(2, 0.5, "10.0.0.2", minew_body(MAC2.lower(), "2026-12-01T10:00:00Z", -70)),
        record(3, 1.0, "10.0.0.1", "[broken"),
        record(4, 1.5, "10.0.0.2", "\\xff not text", body_base64=base64.b64encode(raw).decode()),
        record(5, 2.0, "10.0.0.9", "[]"),
    ])
    with open(path, "a") as f:
        f.write('{"seq": 6, "received_at": "2026-12\n')
    posts, skipped = load_posts(path, GATEWAYS)
    assert [(p.line, p.gateway) for p in posts] == [(1, "gw1"), (2, "gw2"), (3, "gw1"), (4, "gw2")]
    assert [p.offset_s for p in posts] == [0.0, 0.5, 1.0, 1.5]
    assert posts[2].body == b"[broken" and posts[3].body == raw
    assert skipped == {"gateway_not_configured": 1, "line_unreadable": 1}


def test_replay_keeps_the_original_pace_divided_by_speed(tmp_path):
    settings = collector_settings_for(tmp_path)
    collector = ServiceProcess.collector(write_settings(tmp_path / "collector.yaml", settings))
    try:
        posts = [Post(1, "gw1", b"[1]", 0.0), Post(2, "gw1", b"[2]", 0.6), Post(3, "gw2", b"[3]", 0.6)]
        began = time.monotonic()
        result = asyncio.run(replay(posts, collector.url, TOKENS, speed=2.0))
        elapsed = time.monotonic() - began
    finally:
        collector.stop()
    assert len(result.acknowledged) == 3 and elapsed >= 0.3
    assert result.summary()["by_status"] == {"200": 3}


def test_a_session_replayed_through_the_service_parses_to_the_same_readings(tmp_path):
    source = tmp_path / "source"
    sent = [(hint, minew_body(mac, f"2026-12-01T10:00:{s:02d}Z", -50 - s, beacon))
            for s in range(6) for hint, mac in (("10.0.0.1", MAC1), ("10.0.0.2", MAC2))
            for beacon in ("AC233FA03208", "AC233FA018E3")]
    sent += [("10.0.0.1", '{"not": "an array"}'), ("10.0.0.9", minew_body("AC233FC0FFFF", "2026-12-01T10:00:01Z", -60))]
    write_payloads(source / "sessions/s01/payloads.jsonl",
                   [record(i + 1, i * 0.01, hint, body) for i, (hint, body) in enumerate(sent)])
    (source / "sessions/s01/session.json").write_text(json.dumps(
        {"session": "s01", "start_time": "2026-12-01T10:00:00Z", "end_time": "2026-12-01T10:00:10Z",
         "camera": {}, "notes": ""}))
    settings = collector_settings_for(tmp_path, limits={"rate_per_s": 1000, "burst": 1000})
    collector = ServiceProcess.collector(write_settings(tmp_path / "collector.yaml", settings))
    try:
        site = Path(settings["raw_dir"]) / "site.json"
        (source / "site.json").write_text(site.read_text())
        posts, skipped = load_posts(source / "sessions/s01/payloads.jsonl", settings["gateways"])
        result = asyncio.run(replay(posts, collector.url, TOKENS, speed=0))
    finally:
        assert collector.stop() == 0
    assert skipped == {"gateway_not_configured": 1} and len(result.acknowledged) == len(sent) - 1

    parsed = [parse_unbounded(root) for root in (source, Path(settings["raw_dir"]))]
    compared = ["session", "gateway", "beacon", "t", "rssi"]  # seq, received_at, image: the collector's own
    original, stored = (p.readings[compared].sort_values(compared).reset_index(drop=True) for p in parsed)
    assert len(original) == 24
    assert original.equals(stored)
    assert parsed[1].report["lines"]["by_reason"]["body_not_array"] == 1


@pytest.mark.e2e
def test_a_twin_session_replayed_through_the_service_gives_the_twin_readings(tmp_path):
    """Done-when test: twin -> `visrssi replay` -> `visrssi collect` (twin camera) -> parse."""
    twin = TwinSessionSettings.from_config(
        pipeline_config.load(overrides={"twin": {"duration_s": 10, "render": True}}))
    twin_raw, collected = tmp_path / "twin", tmp_path / "collected"
    writer.write_session(twin, "s01", twin_raw)
    site = writer.Twin(twin).site_json()
    (twin_raw / "site.json").write_text(json.dumps(site))
    collected.mkdir()
    shutil.copy(twin_raw / "site.json", collected / "site.json")
    speed = 20
    settings = validate({
        "raw_dir": str(collected), "session": "s01", "listen": {"host": "127.0.0.1", "port": 0},
        "gateways": [{**g, "token": f"token-of-{g['name']}-0123456789"} for g in site["gateways"]],
        "limits": {"rate_per_s": 4 * speed, "burst": 4 * speed},
        "camera": {"backend": "twin", "twin": {"raw_dir": str(twin_raw), "session": "s01", "speed": speed}},
    })
    settings_file = write_settings(tmp_path / "collector.yaml", settings)
    service = ServiceProcess.collector(settings_file)
    try:
        replayed = subprocess.run(
            [sys.executable, "-m", "visrssi.cli", "replay", str(twin_raw / "sessions/s01/payloads.jsonl"),
             "--config", str(settings_file), "--url", service.url, "--speed", str(speed)],
            capture_output=True, text=True, timeout=60)
    finally:
        assert service.stop() == 0
    assert replayed.returncode == 0, replayed.stderr
    summary = json.loads(replayed.stdout)
    source_lines = (twin_raw / "sessions/s01/payloads.jsonl").read_text().count("\n")
    assert summary["acknowledged"] == summary["sent"] == source_lines and not summary["skipped"]

    original, stored = parse_unbounded(twin_raw), parse_unbounded(collected)
    # seq, received_at and image are assigned by the collector; everything the gateways said must match.
    compared = ["session", "gateway", "beacon", "t", "rssi"]
    expected, got = (p.readings[compared].sort_values(compared).reset_index(drop=True) for p in (original, stored))
    assert len(expected) > 100
    assert got.equals(expected)
    assert stored.report["readings"] == original.report["readings"]
    assert stored.report["lines"] == original.report["lines"]
    assert stored.report["images"]["missing"] == [] and stored.report["images"]["unreadable"] == []
    frame = cv2.imread(str(collected / "sessions/s01" / stored.readings["image"].iloc[0]))
    assert frame.shape[:2] == (site["camera"]["height"], site["camera"]["width"])
