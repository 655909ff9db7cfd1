"""Durable writes of the raw contract: the append-only payload log, atomic files, session and site JSON.

Durability rules (docs/collector.md):
- A payload line is written whole, with its newline, and fsynced before the POST is answered.
- Lines are appended in groups (one write and one fsync for everything queued meanwhile), so a
  slow disk costs latency, not throughput, and never blocks the event loop.
- A tail without its newline can only come from a crash mid-write, before the answer: on opening,
  it is moved to `payloads.jsonl.torn` and cut off, and seq continues after the last whole line.
"""

from __future__ import annotations

import asyncio
import json
import logging
import os
import tempfile
from concurrent.futures import ThreadPoolExecutor
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

log = logging.getLogger(__name__)

_TAIL_BLOCK = 1 << 16


def utc_timestamp(moment: datetime | None = None) -> str:
    """ISO-8601 UTC with milliseconds and a Z, as the contract writes `received_at`."""
    moment = moment or datetime.now(timezone.utc)
    return moment.astimezone(timezone.utc).strftime("%Y-%m-%dT%H:%M:%S.%f")[:-3] + "Z"


def fsync_dir(folder: Path) -> None:
    """Make a rename or a new file in `folder` survive a power cut."""
    fd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_atomically(path: Path, data: bytes) -> None:
    """Write to a temp file beside `path`, fsync, rename over it: readers see all or nothing."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    fsync_dir(path.parent)


def write_json_atomically(path: Path, value: Any) -> None:
    write_atomically(path, (json.dumps(value, indent=2) + "\n").encode())


def encode_line(record: dict[str, Any]) -> bytes:
    """One JSON line, UTF-8, newline included (JSON escapes any newline inside the body)."""
    return json.dumps(record, ensure_ascii=False).encode("utf-8") + b"\n"


def _torn_tail_start(fd: int, size: int) -> int:
    """Offset just after the last newline (0 if none): everything from there on is a torn line."""
    end = size
    while end > 0:
        start = max(0, end - _TAIL_BLOCK)
        block = os.pread(fd, end - start, start)
        cut = block.rfind(b"\n")
        if cut >= 0:
            return start + cut + 1
        end = start
    return 0


def _last_seq(fd: int, size: int) -> int:
    """The seq of the last whole line that parses (0 for an empty log); lines are read backwards."""
    end, carry = size, b""
    while end > 0:
        start = max(0, end - _TAIL_BLOCK)
        lines = (os.pread(fd, end - start, start) + carry).split(b"\n")
        carry = lines[0] if start > 0 else b""
        for line in reversed(lines[1:] if start > 0 else lines):
            try:
                seq = json.loads(line)["seq"]
            except (ValueError, TypeError, KeyError):
                continue
            if isinstance(seq, int):
                return seq
        end = start
    return 0


class PayloadLog:
    """`payloads.jsonl`, opened for appending; hands out seq numbers that continue after a restart."""

    def __init__(self, path: Path):
        self.path = Path(path)
        created = not self.path.exists()
        self._fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_APPEND, 0o644)
        if created:
            fsync_dir(self.path.parent)
        self._size = self._repair_tail()
        self._next_seq = _last_seq(self._fd, self._size) + 1
        # One writer thread keeps the groups in seq order.
        self._executor = ThreadPoolExecutor(max_workers=1, thread_name_prefix="payload-log")
        self._queue: list[tuple[bytes, asyncio.Future]] = []
        self._flusher: asyncio.Task | None = None

    @property
    def last_seq(self) -> int:
        return self._next_seq - 1

    def take_seq(self) -> int:
        seq, self._next_seq = self._next_seq, self._next_seq + 1
        return seq

    def _repair_tail(self) -> int:
        size = os.fstat(self._fd).st_size
        keep = _torn_tail_start(self._fd, size)
        if keep < size:
            torn = os.pread(self._fd, size - keep, keep)
            with open(self.path.with_name(self.path.name + ".torn"), "ab") as f:
                f.write(torn + b"\n")
                os.fsync(f.fileno())
            os.ftruncate(self._fd, keep)
            os.fsync(self._fd)
            log.warning("%s: cut a torn last line of %d bytes (kept in %s.torn)", self.path, len(torn), self.path.name)
        return keep

    def submit(self, record: dict[str, Any]) -> asyncio.Future:
        """Queue one line; the future resolves once it is on disk. Call in seq order."""
        future = asyncio.get_running_loop().create_future()
        self._queue.append((encode_line(record), future))
        if self._flusher is None or self._flusher.done():
            self._flusher = asyncio.get_running_loop().create_task(self._flush())
        return future

    async def _flush(self) -> None:
        """Write what is queued as one group, then the next group, until the queue is empty."""
        loop = asyncio.get_running_loop()
        while self._queue:
            group, self._queue = self._queue, []
            try:
                await loop.run_in_executor(self._executor, self._append, b"".join(line for line, _ in group))
            except OSError as err:
                for _, future in group:
                    if not future.done():
                        future.set_exception(err)
            else:
                for _, future in group:
                    if not future.done():  # a cancelled waiter: stored, never answered
                        future.set_result(None)

    def _append(self, data: bytes) -> None:
        """Write whole lines and fsync; on failure cut back, so no partial line stays behind."""
        try:
            view = memoryview(data)
            while view:
                view = view[os.write(self._fd, view):]
            os.fsync(self._fd)
        except OSError:
            os.ftruncate(self._fd, self._size)
            raise
        self._size += len(data)

    async def close(self) -> None:
        if self._flusher is not None:
            await self._flusher
        self._executor.shutdown()
        os.close(self._fd)


class SessionFolder:
    """One session under <raw_dir>/sessions/<id>/: its payload log, images and session.json."""

    def __init__(self, raw_dir: Path, session: str):
        self.root = Path(raw_dir) / "sessions" / session
        self.session = session
        self.images = self.root / "images"
        self.images.mkdir(parents=True, exist_ok=True)
        self.payloads = PayloadLog(self.root / "payloads.jsonl")
        self._meta_path = self.root / "session.json"
        previous = self._read_meta()
        self.start_time = previous.get("start_time") or utc_timestamp()
        self._notes = previous.get("notes", "")

    def _read_meta(self) -> dict[str, Any]:
        if not self._meta_path.exists():
            return {}
        try:
            return json.loads(self._meta_path.read_text())
        except ValueError as err:
            raise ValueError(f"{self._meta_path}: not valid JSON ({err}); fix or remove it to continue this session") from None

    def image_name(self, seq: int) -> str:
        """Zero-padded by seq, so names sort in time order (6 digits: up to 999,999 payloads)."""
        return f"images/{seq:06d}.jpg"

    def save_image(self, name: str, jpeg: bytes) -> None:
        write_atomically(self.root / name, jpeg)

    def write_meta(self, camera: dict[str, Any], notes: str) -> None:
        """session.json with end_time = now; notes given now replace the stored ones."""
        self._notes = notes or self._notes
        write_json_atomically(
            self._meta_path,
            {"session": self.session, "start_time": self.start_time, "end_time": utc_timestamp(),
             "camera": camera, "notes": self._notes},
        )


def site_description(settings: dict[str, Any], existing: dict[str, Any] | None) -> dict[str, Any]:
    """What site.json must hold: the configured gateways (in order) plus the `site` section."""
    gateways = [
        {"mac": g["mac"], "name": g["name"], **({"position": g["position"]} if "position" in g else {})}
        for g in settings["gateways"]
    ]
    return {**(existing or {}), **settings.get("site", {}), "gateways": gateways}


def ensure_site(raw_dir: Path, settings: dict[str, Any]) -> Path:
    """Write <raw_dir>/site.json, or check that an existing one agrees with the settings."""
    path = Path(raw_dir) / "site.json"
    if not path.exists():
        site = site_description(settings, None)
        missing = [key for key in ("site", "beacons") if key not in site]
        if missing:
            raise ValueError(f"{path} does not exist yet: give site.{missing[0]} in the collector settings to create it")
        path.parent.mkdir(parents=True, exist_ok=True)
        write_json_atomically(path, site)
        return path
    try:
        existing = json.loads(path.read_text())
    except ValueError as err:
        raise ValueError(f"{path}: not valid JSON ({err})") from None
    wanted = site_description(settings, existing)
    for key in wanted:
        if wanted[key] != existing.get(key):
            raise ValueError(
                f"{path}: '{key}' differs from the collector settings "
                f"(site.json has {json.dumps(existing.get(key))}, settings give {json.dumps(wanted[key])}); "
                "make them agree, or use another raw_dir for a different site"
            )
    return path
