"""Reading a collector's live positions: its Server-Sent Events stream, as a client sees it."""

from __future__ import annotations

import json
import time
from collections.abc import AsyncIterator

import aiohttp


async def stream_events(base_url: str, token: str, session: aiohttp.ClientSession) -> AsyncIterator[tuple[str, dict, float]]:
    """(event kind, data, perf_counter at arrival) for each event of GET /positions/stream."""
    async with session.get(f"{base_url.rstrip('/')}/positions/stream", params={"token": token},
                           timeout=aiohttp.ClientTimeout(total=None, sock_read=None)) as response:
        response.raise_for_status()
        kind, data = "message", []
        async for raw in response.content:
            line = raw.decode().rstrip("\r\n")
            if line.startswith("event:"):
                kind = line[6:].strip()
            elif line.startswith("data:"):
                data.append(line[5:].strip())
            elif not line and data:
                yield kind, json.loads("\n".join(data)), time.perf_counter()
                kind, data = "message", []
