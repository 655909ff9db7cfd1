"""`visrssi collect`: the HTTP service the BLE gateways POST to (aiohttp).

Each authorised POST to /ingest/<token> (or /ingest?token=...) becomes one line of the session's
payloads.jsonl, paired with a camera image, and is answered only once that line is on disk.
GET /health reports the counters. See docs/collector.md. With `positions.model` set, a trained model
also runs on the stream and /positions, /positions/stream and /live serve it (docs/locate.md).
"""

from __future__ import annotations

import argparse
import asyncio
import base64
import logging
import math
import signal
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from aiohttp import web

from visrssi.collector import settings as collector_settings
from visrssi.collector.access import GatewayAccess
from visrssi.collector.camera import Camera, CameraError, FrameFeed, encode_jpeg, open_camera
from visrssi.collector.storage import SessionFolder, ensure_site, utc_timestamp

log = logging.getLogger(__name__)


@dataclass
class Counters:
    """What /health reports. Rejected requests leave only a count here, nothing on disk."""

    received: int = 0
    stored: int = 0
    unauthorized: int = 0
    rate_limited: int = 0
    too_large: int = 0
    write_errors: int = 0
    not_utf8: int = 0
    images_saved: int = 0
    image_errors: int = 0
    without_image: int = 0
    per_gateway: dict[str, dict[str, Any]] = field(default_factory=dict)


@dataclass(frozen=True)
class SavedImage:
    frame_index: int
    name: str
    saving: asyncio.Future  # resolves once the JPEG is on disk (or failed, and was logged)


def default_session_id() -> str:
    return datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%SZ")


class Collector:
    """The service's state: one session folder, the camera feed, the access rules, the counters."""

    def __init__(self, settings: collector_settings.CollectorSettings, camera: Camera | None = None):
        self.settings = settings
        raw_dir = Path(settings.raw_dir)
        ensure_site(raw_dir, settings)
        cam = settings.camera
        camera = camera or open_camera(cam)  # before the session folder: a bad camera leaves no trace
        self.camera_description = camera.describe()
        self.feed = FrameFeed(camera, cam.mode, cam.first_frame_timeout_s, cam.max_frame_age_s)
        self.folder = SessionFolder(raw_dir, settings.session or default_session_id())
        limits = settings.limits
        self.access = GatewayAccess(settings.gateways, limits.rate_per_s, limits.burst)
        self._gateway_macs = {g["name"]: g["mac"] for g in settings.gateways}
        self.counters = Counters(per_gateway={g["name"]: {"stored": 0, "last_seen": None}
                                              for g in settings.gateways})
        self._started = time.monotonic()
        self._order = asyncio.Lock()  # seq, received_at and image are taken in arrival order
        self._saved: SavedImage | None = None  # the newest frame given to a payload
        self._meta_task: asyncio.Task | None = None
        self.live = None
        if settings.positions.model:
            from visrssi.locate.web import LivePositions  # torch and the model load only when asked for

            self.live = LivePositions(settings.positions, self.folder.session)

    # --- HTTP ---------------------------------------------------------------------------------
    def app(self) -> web.Application:
        app = web.Application(client_max_size=self.settings.limits.max_body_bytes)
        app.add_routes([
            web.post("/ingest/{token}", self.ingest),
            web.post("/ingest", self.ingest),
            web.get("/health", self.health),
        ])
        app.on_startup.append(self._on_startup)
        app.on_cleanup.append(self._on_cleanup)
        if self.live is not None:
            app.add_routes(self.live.routes())
            app.on_startup.append(self.live.start)
            app.on_shutdown.append(self.live.close_streams)
            app.on_cleanup.append(self.live.stop)
        return app

    async def ingest(self, request: web.Request) -> web.Response:
        arrived = time.perf_counter()
        self.counters.received += 1
        gateway = self.access.gateway_for(request.match_info.get("token") or request.query.get("token"))
        if gateway is None:
            self.counters.unauthorized += 1
            raise web.HTTPUnauthorized(text="unknown or missing gateway token\n")
        bucket = self.access.buckets[gateway]
        if not bucket.allow():
            self.counters.rate_limited += 1
            raise web.HTTPTooManyRequests(headers={"Retry-After": str(math.ceil(bucket.retry_after_s()))},
                                          text=f"gateway {gateway} posts too often\n")
        limit = self.settings.limits.max_body_bytes
        try:
            if request.content_length is not None and request.content_length > limit:
                raise web.HTTPRequestEntityTooLarge(max_size=limit, actual_size=request.content_length)
            body = await request.read()
        except web.HTTPRequestEntityTooLarge:
            self.counters.too_large += 1
            raise
        seq = await self.store(gateway, request.remote or "", body, arrived)
        return web.json_response({"seq": seq})

    async def health(self, request: web.Request) -> web.Response:
        return web.json_response({
            "status": "ok", "session": self.folder.session, "last_seq": self.folder.payloads.last_seq,
            "uptime_s": round(time.monotonic() - self._started, 3),
            "camera": {"mode": self.feed.mode, "errors": self.feed.errors}, "counters": asdict(self.counters),
        })

    # --- storing ------------------------------------------------------------------------------
    async def store(self, gateway: str, sender: str, body: bytes, arrived: float | None = None) -> int:
        """Append one payload line; returns its seq once the line and its image are on disk.

        `arrived` (perf_counter at the request's arrival) times the live positions it leads to."""
        try:
            text, original = body.decode("utf-8"), None
        except UnicodeDecodeError:
            # Not text: keep a readable body for the parser and the exact bytes beside it.
            text, original = body.decode("utf-8", "backslashreplace"), base64.b64encode(body).decode()
            self.counters.not_utf8 += 1
        async with self._order:
            seq = self.folder.payloads.take_seq()
            image = await self._image_for(seq)
            # The gateway its token authenticated: the parser attributes a body without a Gateway
            # element to it, and quarantines one whose Gateway element names another.
            record = {"seq": seq, "received_at": utc_timestamp(), "gateway_hint": sender,
                      "gateway": {"name": gateway, "mac": self._gateway_macs[gateway]},
                      "image": image.name if image else None, "body": text}
            if original is not None:
                record["body_base64"] = original
            written = self.folder.payloads.submit(record)
        try:
            await written
        except OSError as err:
            self.counters.write_errors += 1
            log.error("cannot append to %s: %s", self.folder.payloads.path, err)
            raise web.HTTPServiceUnavailable(text="the collector cannot write; the payload was not stored\n")
        if image is not None:
            await image.saving
        self.counters.stored += 1
        per_gateway = self.counters.per_gateway[gateway]
        per_gateway["stored"] += 1
        per_gateway["last_seen"] = record["received_at"]
        if self.live is not None:
            self.live.submit(record, arrived if arrived is not None else time.perf_counter())
        return seq

    async def _image_for(self, seq: int) -> SavedImage | None:
        """The camera's frame for this payload: saved under this seq's name if new, else the reused one.

        Saving runs beside the ordered section, so a slow encode or disk holds up only the payloads
        that name that image.
        """
        frame = await self.feed.frame()
        if frame is None:
            self.counters.without_image += 1
            return None
        if self._saved is None or self._saved.frame_index != frame.index:
            name = self.folder.image_name(seq)
            self._saved = SavedImage(frame.index, name, asyncio.ensure_future(self._save(name, frame.pixels)))
        return self._saved

    async def _save(self, name: str, pixels) -> None:
        quality = self.settings.camera.jpeg_quality
        try:
            await asyncio.to_thread(lambda: self.folder.save_image(name, encode_jpeg(pixels, quality)))
        except (OSError, CameraError) as err:
            # Its payloads keep the name (the parser reports the image missing and keeps the readings).
            log.error("cannot save %s: %s", name, err)
            self.counters.image_errors += 1
            if self._saved is not None and self._saved.name == name:
                self._saved = None  # the next payload tries again with a newer frame
            return
        self.counters.images_saved += 1

    # --- lifetime -----------------------------------------------------------------------------
    def write_session_json(self) -> None:
        self.folder.write_meta(self.camera_description, self.settings.notes)

    async def _keep_session_json_current(self) -> None:
        while True:
            await asyncio.sleep(self.settings.session_json_every_s)
            await asyncio.to_thread(self.write_session_json)

    async def _on_startup(self, app: web.Application) -> None:
        self.write_session_json()
        self._meta_task = asyncio.get_running_loop().create_task(self._keep_session_json_current())

    async def _on_cleanup(self, app: web.Application) -> None:
        """After the last request: close the log, stop the camera, stamp end_time."""
        if self._meta_task is not None:
            self._meta_task.cancel()
        await self.folder.payloads.close()
        self.write_session_json()
        self.feed.close()


async def serve(settings: collector_settings.CollectorSettings, on_ready: Callable[[str], None] = print) -> None:
    """Run until SIGINT or SIGTERM, then finish in-flight requests and shut down cleanly."""
    collector = Collector(settings)
    runner = web.AppRunner(collector.app(), access_log=None)
    await runner.setup()
    listen = settings.listen
    await web.TCPSite(runner, listen.host, listen.port).start()
    host, port = runner.addresses[0][:2]
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, stop.set)
    on_ready(f"visrssi collect: session {collector.folder.session} in {collector.folder.root}; "
             f"listening on http://{host}:{port}")
    try:
        await stop.wait()
    finally:
        await runner.cleanup()


def _main(args: argparse.Namespace) -> int:
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    overrides = {key: value for key, value in
                 (("raw_dir", args.raw_dir), ("session", args.session), ("notes", args.notes)) if value is not None}
    listen = {key: value for key, value in (("host", args.host), ("port", args.port)) if value is not None}
    if listen:
        overrides["listen"] = listen
    try:
        settings = collector_settings.load(args.config, overrides)
        asyncio.run(serve(settings, on_ready=lambda line: print(line, flush=True)))
    except (collector_settings.SettingsError, CameraError, ValueError, OSError) as err:
        raise SystemExit(f"visrssi collect: {err}") from None
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "collect", help="serve the gateways' HTTP POSTs and record a session",
        description="Record a session: store every gateway POST with a camera image (docs/collector.md).")
    parser.add_argument("--config", required=True, type=Path, help="collector settings YAML (see docs/collector.example.yaml)")
    parser.add_argument("--session", help="session id; an existing session is continued")
    parser.add_argument("--raw-dir", help="overrides raw_dir")
    parser.add_argument("--host", help="overrides listen.host")
    parser.add_argument("--port", type=int, help="overrides listen.port (0 picks a free port)")
    parser.add_argument("--notes", help="free text for session.json")
    parser.set_defaults(func=_main)
