"""The real `visrssi collect` process, SIGKILLed in the middle of a stream, then restarted."""

from __future__ import annotations

import asyncio
import json
from collections import Counter

from visrssi.collector.replay import Post, replay
from visrssi.testing.collector import GATEWAYS, collector_settings_for, write_settings
from visrssi.testing.service import ServiceProcess
from visrssi.testing.waiting import wait_until_async

TOKENS = {g["name"]: g["token"] for g in GATEWAYS}


def test_sigkill_mid_stream_keeps_every_acknowledged_post_once_and_seq_continues(tmp_path):
    settings = collector_settings_for(tmp_path, limits={"rate_per_s": 10_000, "burst": 10_000})
    config = write_settings(tmp_path / "collector.yaml", settings)
    payloads = tmp_path / "raw/sessions/s01/payloads.jsonl"
    posts = [Post(i, GATEWAYS[i % 2]["name"], f'["post {i}"]'.encode(), 0.0) for i in range(300)]

    first = ServiceProcess.collector(config)

    async def stream_then_kill():
        streaming = asyncio.create_task(replay(posts[:200], first.url, TOKENS, speed=0))
        await wait_until_async(lambda: payloads.read_bytes().count(b"\n") if payloads.exists() else 0,
                               lambda lines: lines >= 50, "50 stored lines before the kill")
        first.kill()
        return await streaming

    before_kill = asyncio.run(stream_then_kill())
    whole_lines_at_kill = payloads.read_bytes().count(b"\n")
    # SIGKILL cannot be timed to land inside write(); a power cut can. Leave the torn tail it would.
    torn = b'{"seq": 999, "received_at": "2026-12-01T10:0'
    with open(payloads, "ab") as f:
        f.write(torn)
    second = ServiceProcess.collector(config)
    after_restart = asyncio.run(replay(posts[200:], second.url, TOKENS, speed=0))
    assert second.stop() == 0

    assert any(o.status is None for o in before_kill.outcomes), "the kill should cut the stream short"
    assert (tmp_path / "raw/sessions/s01/payloads.jsonl.torn").read_bytes() == torn + b"\n"
    assert len(after_restart.acknowledged) == 100
    data = payloads.read_bytes()
    assert data.endswith(b"\n")
    lines = [json.loads(text) for text in data.splitlines()]  # a torn line would not parse
    assert [line["seq"] for line in lines] == list(range(1, len(lines) + 1))
    stored = Counter(line["body"] for line in lines)
    assert max(stored.values()) == 1
    assert set(stored) <= {p.body.decode() for p in posts}
    seq_of_body = {line["body"]: line["seq"] for line in lines}
    for outcome in before_kill.acknowledged + after_restart.acknowledged:
        assert seq_of_body[outcome.post.body.decode()] == outcome.seq
    # Lines stored but not yet answered at the kill count too: seq continues after the last line.
    assert sorted(o.seq for o in after_restart.acknowledged) == list(range(whole_lines_at_kill + 1, whole_lines_at_kill + 101))
    assert len(before_kill.acknowledged) <= whole_lines_at_kill


def test_sigterm_finishes_cleanly_and_stamps_end_time(tmp_path):
    settings = collector_settings_for(tmp_path)
    config = write_settings(tmp_path / "collector.yaml", settings)
    collector = ServiceProcess.collector(config)
    result = asyncio.run(replay([Post(1, "gw1", b"[]", 0.0)], collector.url, TOKENS))
    assert collector.stop() == 0
    meta = json.loads((tmp_path / "raw/sessions/s01/session.json").read_text())
    assert result.acknowledged and meta["end_time"] >= meta["start_time"]
    assert meta["end_time"] >= json.loads((tmp_path / "raw/sessions/s01/payloads.jsonl").read_text())["received_at"]
