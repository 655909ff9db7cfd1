"""The collector's live-positions endpoints (docs/locate.md).

GET /positions          the latest position and recent track of each target beacon (JSON)
GET /positions/stream   the same as Server-Sent Events: a `snapshot`, then one `position` per window
GET /positions/site     floor plan, gateways and target beacons, for drawing
GET /live               the page that draws them (static; it reads its token from its own URL)
Every data endpoint needs the reader token (`?token=` or `Authorization: Bearer`), compared in
constant time like the gateways' tokens; the page itself holds no data.
"""

from __future__ import annotations

import asyncio
import contextlib
import hmac
import json
import logging
import time
from importlib import resources

from aiohttp import web

from visrssi.locate.live import LiveLocator
from visrssi.locate.model import LocatingModel
from visrssi.locate.settings import PositionSettings

log = logging.getLogger(__name__)

PAGE = resources.files("visrssi.locate").joinpath("static/live.html")


def _event(kind: str, data: dict) -> bytes:
    return f"event: {kind}\ndata: {json.dumps(data, separators=(',', ':'))}\n\n".encode()


class LivePositions:
    """Runs the model on each stored POST, in arrival order, beside the collector's event loop."""

    def __init__(self, settings: PositionSettings, session: str):
        # The chain runs once a second here; its per-session INFO lines (clock offsets) would flood the log.
        logging.getLogger("visrssi.dataset.window").setLevel(logging.WARNING)
        self.locator = LiveLocator(LocatingModel(settings.model), session, settings.settle_s, settings.track_s,
                                   settings.threads)
        self._token = settings.token.encode()
        self._pending: asyncio.Queue[tuple[dict, float]] = asyncio.Queue()
        self._streams: set[asyncio.Queue[bytes | None]] = set()
        self._worker: asyncio.Task | None = None
        self.unauthorized = 0

    def routes(self) -> list[web.RouteDef]:
        return [web.get("/positions", self.positions), web.get("/positions/stream", self.stream),
                web.get("/positions/site", self.site), web.get("/live", self.page)]

    def submit(self, record: dict, arrived: float) -> None:
        """A payload line that is on disk (its POST arrived at perf_counter `arrived`): locate from it
        once the ones before it are done."""
        self._pending.put_nowait((record, arrived))

    async def _run(self) -> None:
        while True:
            record, arrived = await self._pending.get()
            try:
                positions = await asyncio.to_thread(self.locator.add, record)
            except Exception:  # a bad line must not stop the live positions; the parser quarantines it offline
                log.exception("live positions: cannot locate from seq %s", record.get("seq"))
                continue
            # From the closing POST's arrival to its positions going out: what benchmarks/locate.py reports.
            timing = {"latency_ms": round((time.perf_counter() - arrived) * 1000, 3),
                      "cpu_ms": round(self.locator.stats.last_cpu_s * 1000, 3)}
            for position in positions:
                self._broadcast(_event("position", {**position.as_json(), **timing}))

    def _broadcast(self, message: bytes | None) -> None:
        for queue in self._streams:
            queue.put_nowait(message)

    def _check(self, request: web.Request) -> None:
        given = request.query.get("token") or request.headers.get("Authorization", "").removeprefix("Bearer ")
        if not given or not hmac.compare_digest(given.encode(), self._token):
            self.unauthorized += 1
            raise web.HTTPUnauthorized(text="unknown or missing positions token\n")

    async def positions(self, request: web.Request) -> web.Response:
        self._check(request)
        return web.json_response(self.locator.snapshot())

    async def site(self, request: web.Request) -> web.Response:
        self._check(request)
        return web.json_response(self.locator.site_json())

    async def page(self, request: web.Request) -> web.Response:
        return web.Response(text=PAGE.read_text(), content_type="text/html")

    async def stream(self, request: web.Request) -> web.StreamResponse:
        self._check(request)
        response = web.StreamResponse(headers={"Content-Type": "text/event-stream", "Cache-Control": "no-cache"})
        await response.prepare(request)
        queue: asyncio.Queue[bytes | None] = asyncio.Queue()
        self._streams.add(queue)
        try:
            await response.write(_event("snapshot", self.locator.snapshot()))
            while (message := await queue.get()) is not None:
                await response.write(message)
        except (ConnectionResetError, asyncio.CancelledError):
            pass
        finally:
            self._streams.discard(queue)
        return response

    async def start(self, app: web.Application) -> None:
        self._worker = asyncio.get_running_loop().create_task(self._run())

    async def close_streams(self, app: web.Application) -> None:
        """On shutdown: end every open stream, so the server need not wait for its readers."""
        self._broadcast(None)

    async def stop(self, app: web.Application) -> None:
        if self._worker is not None:
            self._worker.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._worker

