"""The chunk plan of a long session: overlapping stretches of time, each mapped as its own job.

The plan is made before the DAG is built (no checkpoint), from the session's length and camera
rate: the twin's config, or a recorded session's session.json and image count. A chunk spans the
time in which the keyframe selection can pick at most `sfm.chunk_images` keyframes, and shares
`sfm.chunk_overlap` keyframes' worth of time with the next, through which the merge joins them.
So each chunk costs the same whatever the session's length. No pycolmap here: the rule files
plan at every Snakemake start.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path

from visrssi.sfm.settings import KeyframeSettings, MapSettings


@dataclass(frozen=True)
class Chunk:
    """Keyframes with start_s <= t - t0 <= end_s (seconds from the session's first image)."""

    name: str
    start_s: float
    end_s: float

    def keyframes_in(self, keyframes):
        """The rows of a keyframes table (its `t` in ns) whose time lies in the chunk's span."""
        t_s = (keyframes["t"] - keyframes["t"].min()) / 1e9
        return keyframes.loc[(t_s >= self.start_s) & (t_s <= self.end_s)]


@dataclass(frozen=True)
class Recording:
    """What a session's plan needs: its length and how many images the camera took in it."""

    duration_s: float
    frames: int


def keyframe_rate_hz(recording: Recording, keyframes: KeyframeSettings) -> float:
    """The most keyframes per second the selection can pick: one per `interval_s` by time, every
    image otherwise (motion selection may take each one)."""
    camera_hz = recording.frames / recording.duration_s
    return min(camera_hz, 1.0 / keyframes.interval_s) if keyframes.select == "time" else camera_hz


def plan(recording: Recording, keyframes: KeyframeSettings, settings: MapSettings) -> list[Chunk]:
    """The session's chunks with `sfm.mapper: chunks`, or [] where it is mapped in one piece (any
    other mapper, or a session with no more keyframes than one chunk holds)."""
    if settings.mapper != "chunks" or recording.duration_s <= 0 or recording.frames == 0:
        return []
    rate = keyframe_rate_hz(recording, keyframes)
    if rate * recording.duration_s <= settings.chunk_images:
        return []
    length_s, overlap_s = settings.chunk_images / rate, settings.chunk_overlap / rate
    # Equal steps, so that the last chunk is as long as the others rather than a short remainder.
    count = math.ceil((recording.duration_s - overlap_s) / (length_s - overlap_s))
    step = (recording.duration_s - overlap_s) / count
    return [Chunk(f"c{k:02d}", round(k * step, 3), round(k * step + step + overlap_s, 3)) for k in range(count)]


def twin_recording(twin: dict) -> Recording:
    """A twin session as its config writes it: `twin.duration_s` at `twin.camera_hz`."""
    return Recording(float(twin["duration_s"]), int(math.floor(twin["duration_s"] * twin["camera_hz"])) + 1)


def recorded(session_dir: Path) -> Recording:
    """A recorded session from its session.json span and its images. Length 0 (mapped in one
    piece) where session.json has no end_time, as a session still being recorded, or where it is
    missing or unreadable: the parse step then stops the run with the error."""
    frames = sum(1 for _ in (session_dir / "images").glob("*.jpg")) if (session_dir / "images").is_dir() else 0
    try:
        meta = json.loads((session_dir / "session.json").read_text())
        span = datetime.fromisoformat(meta["end_time"]) - datetime.fromisoformat(meta["start_time"])
    except (OSError, ValueError, TypeError, KeyError):
        return Recording(0.0, frames)
    return Recording(span.total_seconds(), frames)
