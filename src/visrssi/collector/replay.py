"""`visrssi replay`: send a session's payloads.jsonl to a collector, as its gateways would.

Each gateway (the line's authenticated `gateway`, else the body's Gateway element, else the sender
address of a line whose body names none) gets its own client that posts its lines in order, one at
a time, at their original pace divided by `speed`
(0: as fast as the collector answers). Bodies are sent byte for byte as stored, so their reading
timestamps stay the original ones.
"""

from __future__ import annotations

import argparse
import asyncio
import base64
import json
import logging
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import aiohttp
import numpy as np

from visrssi.collector import settings as collector_settings
from visrssi.contract.site import normalise_mac

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Post:
    line: int          # 1-based line in the source payloads.jsonl
    gateway: str       # gateway name, whose token is used
    body: bytes
    offset_s: float    # original received_at minus the first one's


@dataclass
class Outcome:
    post: Post
    status: int | None  # None: no answer (connection refused or reset)
    seq: int | None
    latency_s: float


@dataclass
class ReplayResult:
    outcomes: list[Outcome] = field(default_factory=list)
    skipped: dict[str, int] = field(default_factory=dict)  # lines that could not be sent, by reason

    @property
    def acknowledged(self) -> list[Outcome]:
        return [o for o in self.outcomes if o.status == 200]

    def summary(self) -> dict[str, Any]:
        latencies = np.array([o.latency_s for o in self.acknowledged]) * 1000
        return {
            "sent": len(self.outcomes), "acknowledged": len(self.acknowledged),
            "by_status": {str(k): v for k, v in sorted(Counter(str(o.status) for o in self.outcomes).items())},
            "skipped": self.skipped,
            "latency_ms": {"p50": round(float(np.percentile(latencies, 50)), 3) if len(latencies) else None,
                           "p99": round(float(np.percentile(latencies, 99)), 3) if len(latencies) else None},
        }


def _gateway_mac(record: dict[str, Any]) -> str | None:
    """The MAC of the line's authenticated gateway, else of its body's first Gateway element."""
    if isinstance(record.get("gateway"), dict) and isinstance(record["gateway"].get("mac"), str):
        return normalise_mac(record["gateway"]["mac"])
    try:
        elements = json.loads(record["body"])
        return next(normalise_mac(e["mac"]) for e in elements
                    if isinstance(e, dict) and e.get("type") == "Gateway" and isinstance(e.get("mac"), str))
    except (ValueError, TypeError, StopIteration):
        return None


def load_posts(payloads: Path | str, gateways: list[dict[str, Any]]) -> tuple[list[Post], dict[str, int]]:
    """The lines of a payloads.jsonl as posts of the configured gateways, and the skipped counts."""
    name_of_mac = {normalise_mac(g["mac"]): g["name"] for g in gateways}
    records, skipped = [], Counter()
    with open(payloads, encoding="utf-8", errors="surrogateescape") as f:
        for number, line in enumerate(f, start=1):
            try:
                record = json.loads(line)
                received = np.datetime64(record["received_at"].rstrip("Z"), "ns")
                body = record["body"]
            except (ValueError, TypeError, KeyError, AttributeError):
                skipped["line_unreadable"] += 1
                continue
            raw = base64.b64decode(record["body_base64"]) if "body_base64" in record else body.encode("utf-8", "surrogateescape")
            records.append((number, received, record.get("gateway_hint"), _gateway_mac(record), raw))
    # A body naming no gateway is sent by whichever gateway used the same sender address.
    mac_of_hint = {hint: mac for _, _, hint, mac, _ in records if mac is not None}
    posts = []
    first = min((r[1] for r in records), default=None)
    for number, received, hint, mac, raw in records:
        name = name_of_mac.get(mac or mac_of_hint.get(hint))
        if name is None:
            skipped["gateway_not_configured"] += 1
            continue
        posts.append(Post(number, name, raw, float((received - first) / np.timedelta64(1, "s"))))
    return posts, dict(skipped)


async def _send_as_gateway(client: aiohttp.ClientSession, url: str, posts: list[Post], speed: float,
                           start: float, outcomes: list[Outcome]) -> None:
    for post in posts:
        if speed > 0:
            await asyncio.sleep(max(0.0, start + post.offset_s / speed - time.monotonic()))
        began = time.perf_counter()
        status = seq = None
        try:
            async with client.post(url, data=post.body, headers={"Content-Type": "application/json"}) as response:
                status = response.status
                if status == 200:
                    seq = (await response.json())["seq"]
                else:
                    await response.read()
        except (aiohttp.ClientError, asyncio.TimeoutError, ValueError, KeyError):
            pass
        outcomes.append(Outcome(post, status, seq, time.perf_counter() - began))


async def replay(posts: list[Post], base_url: str, tokens: dict[str, str], speed: float = 1.0,
                 timeout_s: float = 10.0) -> ReplayResult:
    """Send `posts`, one concurrent client per gateway, each posting to <base_url>/ingest/<token>."""
    by_gateway: dict[str, list[Post]] = {}
    for post in posts:
        by_gateway.setdefault(post.gateway, []).append(post)
    result = ReplayResult()
    timeout = aiohttp.ClientTimeout(total=timeout_s)
    async with aiohttp.ClientSession(timeout=timeout, connector=aiohttp.TCPConnector(limit=0)) as client:
        start = time.monotonic()
        await asyncio.gather(*(
            _send_as_gateway(client, f"{base_url.rstrip('/')}/ingest/{tokens[name]}", gateway_posts, speed,
                             start, result.outcomes)
            for name, gateway_posts in by_gateway.items()))
    return result


def _main(args: argparse.Namespace) -> int:
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    try:
        settings = collector_settings.load(args.config)
    except collector_settings.SettingsError as err:
        raise SystemExit(f"visrssi replay: {err}") from None
    if not args.payloads.is_file():
        raise SystemExit(f"visrssi replay: {args.payloads}: no such payloads file; give a session's payloads.jsonl")
    url = args.url or f"http://{settings.listen.host}:{settings.listen.port}"
    posts, skipped = load_posts(args.payloads, settings.gateways)
    log.info("replaying %d posts from %s to %s at speed %s", len(posts), args.payloads, url, args.speed or "max")
    result = asyncio.run(replay(posts, url, {g["name"]: g["token"] for g in settings.gateways}, args.speed))
    result.skipped = skipped
    summary = result.summary()
    print(json.dumps(summary, indent=2))
    return 0 if summary["acknowledged"] == len(posts) else 2


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "replay", help="replay a payloads.jsonl to a collector, as its gateways would",
        description="Send each line's body to a running `visrssi collect`, one client per gateway (docs/collector.md).")
    parser.add_argument("payloads", type=Path, help="a session's payloads.jsonl (twin or recorded)")
    parser.add_argument("--config", required=True, type=Path, help="the collector's settings (for the gateway tokens)")
    parser.add_argument("--url", help="collector base URL (default: listen.host and listen.port of the settings)")
    parser.add_argument("--speed", type=float, default=1.0, help="times faster than recorded; 0 sends as fast as answered")
    parser.set_defaults(func=_main)
