"""The collector's HTTP behaviour, in process: storing, auth, body cap, rate limits, paths, health."""

from __future__ import annotations

import asyncio
import base64
import json
import time
from pathlib import Path

import numpy as np
import pytest
from aiohttp.test_utils import TestClient, TestServer

from visrssi.collector.camera import Camera, CameraError
from visrssi.collector.server import Collector
from visrssi.collector.settings import CollectorSettings
from visrssi.parse import parse_session
from visrssi.parse.settings import ParseSettings
from visrssi.testing.collector import GATEWAYS, STATIC, collector_settings_for, minew_body
from visrssi.testing.project import defaults

TOKEN1, TOKEN2 = GATEWAYS[0]["token"], GATEWAYS[1]["token"]
MAC1 = GATEWAYS[0]["mac"]


class CountingCamera(Camera):
    """Frames whose grey level is the frame number; one every `period_s`."""

    def __init__(self, period_s: float = 0.0, fail: bool = False):
        self.period_s, self.fail, self.count = period_s, fail, 0

    def read(self) -> np.ndarray:
        if self.fail:
            time.sleep(0.01)
            raise CameraError("test camera is unplugged")
        time.sleep(self.period_s)
        self.count += 1
        return np.full((16, 16, 3), self.count % 256, dtype=np.uint8)

    def describe(self) -> dict:
        return {"backend": "test"}


def run_with_client(settings: dict, scenario, camera: Camera | None = None):
    """Run `await scenario(client, collector)` against an in-process collector, then shut it down."""
    async def main():
        collector = Collector(CollectorSettings.from_selected(settings), camera=camera or CountingCamera())
        async with TestClient(TestServer(collector.app(), host="127.0.0.1")) as client:
            result = await scenario(client, collector)
        return collector, result
    return asyncio.run(main())


def stored_lines(settings: dict) -> list[dict]:
    path = Path(settings["raw_dir"]) / "sessions" / settings["session"] / "payloads.jsonl"
    return [json.loads(line) for line in path.read_text().splitlines()] if path.exists() else []


def files_under(root: Path) -> set[Path]:
    return {p for p in root.rglob("*") if p.is_file()}


def test_each_post_is_one_line_with_seq_time_sender_image_and_verbatim_body(tmp_path):
    settings = collector_settings_for(tmp_path)
    bodies = [minew_body(MAC1, "2026-12-01T10:00:01Z", -60), "this is { not json", ""]

    async def scenario(client, collector):
        return [await (await client.post(f"/ingest/{TOKEN1}", data=b.encode())).json() for b in bodies]

    _, answers = run_with_client(settings, scenario)
    lines = stored_lines(settings)
    assert [a["seq"] for a in answers] == [1, 2, 3] == [line["seq"] for line in lines]
    assert [line["body"] for line in lines] == bodies
    for line in lines:
        assert set(line) == {"seq", "received_at", "gateway_hint", "gateway", "image", "body"}
        assert line["gateway_hint"] == "127.0.0.1"
        assert line["gateway"] == {"name": "gw1", "mac": MAC1}  # authenticated by TOKEN1, whatever the body
        assert len(line["received_at"]) == 24 and line["received_at"].endswith("Z")
        assert (Path(settings["raw_dir"]) / "sessions/s01" / line["image"]).read_bytes()[:2] == b"\xff\xd8"
    meta = json.loads((Path(settings["raw_dir"]) / "sessions/s01/session.json").read_text())
    assert meta["session"] == "s01" and meta["end_time"] >= meta["start_time"] and meta["camera"] == {"backend": "test"}
    site = json.loads((Path(settings["raw_dir"]) / "site.json").read_text())
    assert site["gateways"] == [{"mac": g["mac"], "name": g["name"]} for g in GATEWAYS]
    assert "token" not in json.dumps(site)


def test_stored_session_parses_with_the_pipeline_parser(tmp_path):
    settings = collector_settings_for(tmp_path)
    now = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())

    async def scenario(client, collector):
        for token, mac, rssi in ((TOKEN1, MAC1, -61), (TOKEN2, GATEWAYS[1]["mac"], -72)):
            assert (await client.post(f"/ingest?token={token}", data=minew_body(mac, now, rssi, STATIC))).status == 200
        assert (await client.post(f"/ingest/{TOKEN1}", data="[1,")).status == 200

    run_with_client(settings, scenario)
    session = Path(settings["raw_dir"]) / "sessions/s01"
    result = parse_session(session / "payloads.jsonl", session / "session.json", Path(settings["raw_dir"]) / "site.json",
                           defaults(ParseSettings))
    assert result.readings["rssi"].tolist() == [-61, -72]
    assert result.readings["beacon"].tolist() == [STATIC, STATIC]
    assert result.report["lines"]["by_reason"]["body_not_json"] == 1
    assert result.report["reconciles"] and not result.report["images"]["missing"]


def test_non_utf8_body_is_kept_readable_and_exactly_in_base64(tmp_path):
    settings = collector_settings_for(tmp_path)
    raw = b'[{"type":"Gateway","mac":"\xff\xfe"}]'

    async def scenario(client, collector):
        assert (await client.post(f"/ingest/{TOKEN1}", data=raw)).status == 200
        return collector.counters.not_utf8

    _, not_utf8 = run_with_client(settings, scenario)
    (line,) = stored_lines(settings)
    assert base64.b64decode(line["body_base64"]) == raw
    assert line["body"] == '[{"type":"Gateway","mac":"\\xff\\xfe"}]'
    assert not_utf8 == 1


@pytest.mark.parametrize("path", ["/ingest", "/ingest?token=", "/ingest/not-a-known-token-xxxx",
                                  f"/ingest/{TOKEN1[:-1]}", f"/ingest?token={TOKEN1}x"])
def test_unknown_or_missing_token_gets_401_and_only_a_counter(tmp_path, path):
    settings = collector_settings_for(tmp_path)

    async def scenario(client, collector):
        before = files_under(tmp_path)
        response = await client.post(path, data=minew_body(MAC1, "2026-12-01T10:00:01Z", -60))
        health = await (await client.get("/health")).json()
        return response.status, health, before, files_under(tmp_path)

    _, (status, health, before, after) = run_with_client(settings, scenario)
    assert status == 401
    assert health["counters"]["unauthorized"] == 1 and health["counters"]["stored"] == 0
    assert after == before
    assert stored_lines(settings) == []


@pytest.mark.parametrize("chunked", [False, True])
def test_body_over_the_cap_gets_413_and_is_not_stored(tmp_path, chunked):
    settings = collector_settings_for(tmp_path, limits={"max_body_bytes": 1000})

    async def scenario(client, collector):
        async def chunks():
            for _ in range(5):
                yield b"x" * 300
        big = chunks() if chunked else b"x" * 1001
        over = await client.post(f"/ingest/{TOKEN1}", data=big)
        at_cap = await client.post(f"/ingest/{TOKEN1}", data=b"y" * 1000)
        return over.status, at_cap.status, collector.counters.too_large

    _, (over, at_cap, too_large) = run_with_client(settings, scenario)
    assert (over, at_cap, too_large) == (413, 200, 1)
    assert [line["body"] for line in stored_lines(settings)] == ["y" * 1000]


def test_rate_limit_is_per_gateway_with_429_and_retry_after(tmp_path):
    settings = collector_settings_for(tmp_path, limits={"rate_per_s": 0.5, "burst": 3})

    async def scenario(client, collector):
        first = [(await client.post(f"/ingest/{TOKEN1}", data=f"[{i}]")).status for i in range(3)]
        limited = await client.post(f"/ingest/{TOKEN1}", data="[3]")
        other = await client.post(f"/ingest/{TOKEN2}", data="[4]")
        return first, limited.status, limited.headers.get("Retry-After"), other.status, collector.counters.rate_limited

    _, (first, limited, retry_after, other, counted) = run_with_client(settings, scenario)
    assert first == [200, 200, 200] and limited == 429 and other == 200 and counted == 1
    assert int(retry_after) >= 1
    assert [line["body"] for line in stored_lines(settings)] == ["[0]", "[1]", "[2]", "[4]"]


@pytest.mark.parametrize("path", ["/ingest/../site.json", "/ingest/%2e%2e%2fsite.json", "/ingest/..%2F..%2Fevil",
                                  "/sessions/s01/payloads.jsonl", f"/ingest/{TOKEN1}/../../x", "/ingest/a%00b"])
def test_no_request_can_choose_or_touch_a_file_path(tmp_path, path):
    settings = collector_settings_for(tmp_path)

    async def scenario(client, collector):
        before = {p: p.read_bytes() for p in files_under(tmp_path)}
        status = (await client.post(path, data="[]")).status
        return status, before, {p: p.read_bytes() for p in files_under(tmp_path)}

    _, (status, before, after) = run_with_client(settings, scenario)
    assert status in (401, 404, 405)
    assert after == before


def test_latest_mode_reuses_a_frame_while_the_camera_is_slower(tmp_path):
    settings = collector_settings_for(tmp_path)
    camera = CountingCamera(period_s=0.3)

    async def scenario(client, collector):
        for i in range(3):
            await client.post(f"/ingest/{TOKEN1}", data=f"[{i}]")
        await asyncio.sleep(0.7)
        await client.post(f"/ingest/{TOKEN1}", data="[3]")
        return collector.counters.images_saved

    _, saved = run_with_client(settings, scenario, camera)
    images = [line["image"] for line in stored_lines(settings)]
    assert images[0] == images[1] == images[2] == "images/000001.jpg"
    assert images[3] == "images/000004.jpg" and saved == 2
    assert sorted(p.name for p in (tmp_path / "raw/sessions/s01/images").iterdir()) == ["000001.jpg", "000004.jpg"]


def test_per_payload_mode_takes_a_fresh_frame_for_each_payload(tmp_path):
    settings = collector_settings_for(tmp_path, camera={"mode": "per_payload"})
    camera = CountingCamera()

    async def scenario(client, collector):
        await asyncio.gather(*(client.post(f"/ingest/{TOKEN1}", data=f"[{i}]") for i in range(4)))

    run_with_client(settings, scenario, camera)
    lines = stored_lines(settings)
    assert [line["image"] for line in lines] == [f"images/{s:06d}.jpg" for s in (1, 2, 3, 4)]
    assert camera.count == 4
    assert [line["seq"] for line in lines] == [1, 2, 3, 4]


def test_a_dead_camera_still_stores_the_payload_with_image_null(tmp_path):
    settings = collector_settings_for(tmp_path, camera={"first_frame_timeout_s": 0.1})

    async def scenario(client, collector):
        status = (await client.post(f"/ingest/{TOKEN1}", data="[]")).status
        return status, (await (await client.get("/health")).json())

    _, (status, health) = run_with_client(settings, scenario, CountingCamera(fail=True))
    assert status == 200
    assert stored_lines(settings)[0]["image"] is None
    assert health["counters"]["without_image"] == 1 and health["camera"]["errors"] >= 1


def test_health_reports_counters_per_gateway(tmp_path):
    settings = collector_settings_for(tmp_path)

    async def scenario(client, collector):
        await client.post(f"/ingest/{TOKEN2}", data="[]")
        await client.post("/ingest/nope-nope-nope-nope", data="[]")
        return await (await client.get("/health")).json()

    _, health = run_with_client(settings, scenario)
    counters = health["counters"]
    assert (counters["received"], counters["stored"], counters["unauthorized"]) == (2, 1, 1)
    assert counters["per_gateway"]["gw2"]["stored"] == 1 and counters["per_gateway"]["gw1"]["stored"] == 0
    assert health["last_seq"] == 1 and health["session"] == "s01"
