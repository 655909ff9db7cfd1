"""Soak benchmark of `visrssi collect`, on loopback only, bounded in count and time.

A twin hour (5 gateways at 1 Hz, rendering off) is replayed `--speed` times faster through the real
service (a child process, camera: the twin back-end on a short rendered session). Prints POSTs
sent, stored and lost, p50/p99 latency and the service's peak RSS; then parses what it stored and
reconciles the counts with the source session.

Baseline, measured in the same run: the same client and pace against a bare aiohttp server that
answers without storing anything, so the latency ratios show what durability and pairing cost.

    .venv/bin/python benchmarks/collector.py [--speed 60] [--duration-s 3600] [--keep]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import secrets
import shutil
import sys
import time
from pathlib import Path

import yaml
from aiohttp import web

from visrssi.collector import settings as collector_settings
from visrssi.collector.replay import load_posts, replay
from visrssi.core import config as pipeline_config
from visrssi.parse import parse_session
from visrssi.parse.settings import ParseSettings
from visrssi.testing.service import READY_MARK, ServiceProcess
from visrssi.twin import writer
from visrssi.twin.settings import TwinSessionSettings

REPO_ROOT = Path(__file__).resolve().parents[1]

OUT = Path(__file__).resolve().parent / "out" / "collector"


def bare_server() -> None:
    """The baseline: aiohttp reading each body and answering, storing nothing."""
    count = 0

    async def ingest(request: web.Request) -> web.Response:
        nonlocal count
        await request.read()
        count += 1
        return web.json_response({"seq": count})

    app = web.Application(client_max_size=1 << 20)
    app.add_routes([web.post("/ingest/{token}", ingest)])

    async def main():
        runner = web.AppRunner(app, access_log=None)
        await runner.setup()
        await web.TCPSite(runner, "127.0.0.1", 0).start()
        host, port = runner.addresses[0][:2]
        print(f"bare server {READY_MARK}http://{host}:{port}", flush=True)
        await asyncio.Event().wait()

    asyncio.run(main())


def make_twin(out: Path, duration_s: float) -> tuple[Path, Path]:
    """The payload hour (rendering off) and a short rendered session for the twin camera.

    Missed uploads and drop-outs are off, so every gateway posts once a second: 5 x 3600 POSTs.
    """
    hour = TwinSessionSettings.from_config(pipeline_config.load(overrides={"twin": {
        "duration_s": duration_s, "render": False,
        "radio": {"missed_upload_prob": 0.0, "dropout_rate_per_h": 0.0}}}))
    writer.write_site(hour, out / "twin")
    writer.write_session(hour, "s01", out / "twin")
    frames = TwinSessionSettings.from_config(
        pipeline_config.load(overrides={"twin": {"duration_s": 6, "render": True}}))
    writer.write_session(frames, "s01", out / "camera")
    return out / "twin", out / "camera"


def soak_settings(out: Path, twin: Path, camera: Path, speed: float) -> Path:
    site = json.loads((twin / "site.json").read_text())
    collected = out / "collected"
    collected.mkdir(parents=True)
    shutil.copy(twin / "site.json", collected / "site.json")  # the collector checks it, as on a real site
    rate = 2 * speed  # each gateway posts once per session second
    settings = collector_settings.validate({
        "raw_dir": str(collected), "session": "soak", "listen": {"host": "127.0.0.1", "port": 0},
        "gateways": [{**gateway, "token": secrets.token_urlsafe(24)} for gateway in site["gateways"]],
        "limits": {"rate_per_s": rate, "burst": int(rate)},
        "camera": {"backend": "twin", "twin": {"raw_dir": str(camera), "session": "s01", "speed": speed}},
    })
    path = out / "collector.yaml"
    path.write_text(yaml.safe_dump(settings))
    return path


def run_replay(posts, url, tokens, speed):
    began = time.monotonic()
    result = asyncio.run(replay(posts, url, tokens, speed))
    return result, time.monotonic() - began


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--speed", type=float, default=60.0, help="session seconds per wall-clock second")
    parser.add_argument("--duration-s", type=float, default=3600.0, help="simulated session length")
    parser.add_argument("--baseline-posts", type=int, default=3000)
    parser.add_argument("--keep", action="store_true", help=f"keep {OUT} (about 400 MB) for inspection")
    parser.add_argument("--bare-server", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.bare_server:
        bare_server()
        return 0

    shutil.rmtree(OUT, ignore_errors=True)
    OUT.mkdir(parents=True)
    began = time.monotonic()
    twin, camera = make_twin(OUT, args.duration_s)
    print(f"twin: {time.monotonic() - began:.1f} s to generate", file=sys.stderr)
    settings_file = soak_settings(OUT, twin, camera, args.speed)
    settings = collector_settings.load(settings_file)
    tokens = {g["name"]: g["token"] for g in settings.gateways}
    posts, skipped = load_posts(twin / "sessions/s01/payloads.jsonl", settings.gateways)

    bare = ServiceProcess([sys.executable, __file__, "--bare-server"], OUT / "bare.log")
    try:
        baseline, _ = run_replay(posts[:args.baseline_posts], bare.url, tokens, args.speed)
    finally:
        bare.stop()

    service = ServiceProcess.collector(settings_file)
    try:
        soak, wall_s = run_replay(posts, service.url, tokens, args.speed)
        peak_rss = service.peak_rss_mib()
    finally:
        exit_code = service.stop()

    session = Path(settings.raw_dir) / "sessions" / "soak"
    lines = [json.loads(line) for line in (session / "payloads.jsonl").read_text().splitlines()]
    stored_seqs = {line["seq"] for line in lines}
    acknowledged = soak.acknowledged
    lost = sum(1 for o in acknowledged if o.seq not in stored_seqs)
    # replayed bodies keep the twin's timestamps
    unbounded = ParseSettings.from_config(pipeline_config.load(overrides={"parse": {"session_slack_s": 1e9}}))
    stored = parse_session(session / "payloads.jsonl", session / "session.json", session.parent.parent / "site.json",
                           unbounded)
    source = parse_session(twin / "sessions/s01/payloads.jsonl", twin / "sessions/s01/session.json",
                           twin / "site.json", unbounded)
    s, b = soak.summary(), baseline.summary()
    checks = {
        "every POST acknowledged": len(acknowledged) == len(posts),
        "stored lines == acknowledged": len(lines) == len(acknowledged),
        "0 lost": lost == 0,
        "seq 1..N without gaps": sorted(stored_seqs) == list(range(1, len(lines) + 1)),
        "parse reconciles": bool(stored.report["reconciles"]),
        "parsed lines == stored lines": stored.report["lines"]["total"] == len(lines),
        "readings == source readings": stored.report["readings"] == source.report["readings"],
        "accepted lines == source": stored.report["lines"]["accepted"] == source.report["lines"]["accepted"],
        "clean shutdown": exit_code == 0,
    }
    print(f"collector soak: {len(posts)} POSTs from {len(tokens)} gateways "
          f"({args.duration_s:.0f} s of session at {args.speed:g}x, {wall_s:.1f} s wall; skipped {skipped or 0})")
    print(f"  sent {s['sent']}, acknowledged {s['acknowledged']}, stored {len(lines)}, lost {lost}; "
          f"answers {s['by_status']}")
    print(f"  latency p50 {s['latency_ms']['p50']:.2f} ms, p99 {s['latency_ms']['p99']:.2f} ms "
          f"(bare aiohttp baseline p50 {b['latency_ms']['p50']:.2f} ms, p99 {b['latency_ms']['p99']:.2f} ms, "
          f"first {len(baseline.outcomes)} POSTs; ratio p50 {s['latency_ms']['p50'] / b['latency_ms']['p50']:.1f}x, "
          f"p99 {s['latency_ms']['p99'] / b['latency_ms']['p99']:.1f}x)")
    print(f"  throughput {len(acknowledged) / wall_s:.0f} POSTs/s; collector peak RSS {peak_rss:.0f} MiB; "
          f"images saved {len({line['image'] for line in lines if line['image']})}, "
          f"without image {sum(line['image'] is None for line in lines)}")
    print(f"  parse: {stored.report['lines']['total']} lines ({stored.report['lines']['quarantined']} quarantined), "
          f"{stored.report['readings']['total']} readings ({stored.report['readings']['accepted']} accepted); "
          f"source session: {source.report['readings']['total']} readings ({source.report['readings']['accepted']} accepted)")
    for name, ok in checks.items():
        print(f"  [{'ok' if ok else 'FAIL'}] {name}")
    if not args.keep:
        shutil.rmtree(OUT)
    return 0 if all(checks.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
