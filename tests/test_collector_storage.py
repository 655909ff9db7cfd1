"""Durable storage: torn-tail repair, seq continuation, atomic files, site.json and settings checks."""

from __future__ import annotations

import asyncio
import json
from dataclasses import replace

import pytest

from visrssi.collector.settings import CollectorSettings, SettingsError, validate
from visrssi.collector.storage import PayloadLog, SessionFolder, encode_line, ensure_site, write_atomically
from visrssi.testing.collector import GATEWAYS, SITE, collector_settings_for


def line(seq: int, body: str = "[]") -> bytes:
    return encode_line({"seq": seq, "received_at": "2026-12-01T10:00:00.000Z", "gateway_hint": "10.0.0.1",
                        "image": None, "body": body})


def test_a_torn_tail_is_cut_off_kept_aside_and_seq_continues(tmp_path):
    path = tmp_path / "payloads.jsonl"
    torn = line(4)[:-9]
    path.write_bytes(line(1) + line(2) + line(3) + torn)
    log = PayloadLog(path)
    assert log.last_seq == 3 and log.take_seq() == 4
    assert path.read_bytes() == line(1) + line(2) + line(3)
    assert (tmp_path / "payloads.jsonl.torn").read_bytes() == torn + b"\n"


def test_seq_continues_past_long_lines_and_a_garbage_last_line(tmp_path):
    path = tmp_path / "payloads.jsonl"
    path.write_bytes(line(1) + line(2, "x" * 200_000) + b"\x00\x00garbage\n")
    log = PayloadLog(path)
    assert log.last_seq == 2
    assert path.read_bytes().endswith(b"garbage\n")  # whole lines stay for the parser to quarantine


def test_appends_are_whole_lines_in_seq_order_after_reopening(tmp_path):
    path = tmp_path / "payloads.jsonl"

    async def write(count):
        log = PayloadLog(path)
        futures = [log.submit(json.loads(line(log.take_seq()))) for _ in range(count)]
        await asyncio.gather(*futures)
        await log.close()

    asyncio.run(write(5))
    asyncio.run(write(3))
    assert [json.loads(x)["seq"] for x in path.read_text().splitlines()] == list(range(1, 9))


def test_write_atomically_replaces_whole_and_leaves_no_temp_files(tmp_path):
    target = tmp_path / "a.jpg"
    write_atomically(target, b"old")
    write_atomically(target, b"new")
    assert target.read_bytes() == b"new"
    assert [p.name for p in tmp_path.iterdir()] == ["a.jpg"]


def test_session_json_keeps_its_start_time_when_the_session_continues(tmp_path):
    first = SessionFolder(tmp_path, "s01")
    first.write_meta({"backend": "test"}, "first notes")
    start = json.loads((tmp_path / "sessions/s01/session.json").read_text())["start_time"]
    again = SessionFolder(tmp_path, "s01")
    again.write_meta({"backend": "test"}, "")
    meta = json.loads((tmp_path / "sessions/s01/session.json").read_text())
    assert meta["start_time"] == start and meta["notes"] == "first notes"
    assert set(meta) == {"session", "start_time", "end_time", "camera", "notes"}


def test_site_json_is_written_then_checked(tmp_path):
    settings = CollectorSettings.from_selected(collector_settings_for(tmp_path))
    path = ensure_site(tmp_path / "raw", settings)
    assert json.loads(path.read_text()) == {**SITE, "gateways": [{"mac": g["mac"], "name": g["name"]} for g in GATEWAYS]}
    ensure_site(tmp_path / "raw", replace(settings, site={}))  # an existing site needs no site section
    with pytest.raises(ValueError, match="'gateways' differs"):
        ensure_site(tmp_path / "raw", replace(settings, gateways=settings.gateways[::-1]))
    with pytest.raises(ValueError, match="'beacons' differs"):
        ensure_site(tmp_path / "raw", replace(settings, site={"beacons": []}))


def test_a_new_site_needs_its_name_and_beacons(tmp_path):
    settings = CollectorSettings.from_selected(collector_settings_for(tmp_path))
    with pytest.raises(ValueError, match="give site.beacons"):
        ensure_site(tmp_path / "other", replace(settings, site={"site": "x"}))


@pytest.mark.parametrize("change, message", [
    ({"limits": {"max_body_byte": 10}}, "'limits.max_body_byte' is not known"),
    ({"gateways": [{**GATEWAYS[0], "token": "short"}]}, "gateways.0.token"),
    ({"gateways": [GATEWAYS[0], {**GATEWAYS[1], "token": GATEWAYS[0]["token"]}]}, "token <hidden> is used by more"),
    ({"gateways": [GATEWAYS[0], {**GATEWAYS[1], "mac": GATEWAYS[0]["mac"]}]}, "mac AC233FC001EA is used"),
    ({"session": "../escape"}, "'session'"),
    ({"camera": {"backend": "webcam"}}, "camera.backend"),
])
def test_bad_settings_name_the_key(change, message):
    with pytest.raises(SettingsError, match=message):
        validate({"gateways": GATEWAYS, **change})
