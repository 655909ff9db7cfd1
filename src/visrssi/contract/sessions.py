"""Which recording sessions the pipeline builds, and which file of a session folder is its trajectory."""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from visrssi.core.settings import StepSettings, config_key

SESSION_ID = r"[A-Za-z0-9][A-Za-z0-9_-]*"
# A recorded session may bring its robot's trajectory (docs/data-format.md), in one of these.
TRAJECTORY_FILES = ("trajectory.csv", "trajectory.parquet")


def twin_session_ids(count: int) -> list[str]:
    return [f"s{i:02d}" for i in range(1, count + 1)]


def recorded_session_ids(raw_dir: Path | str) -> list[str]:
    """Folders under <raw_dir>/sessions that hold a payloads.jsonl, sorted by name."""
    sessions = Path(raw_dir) / "sessions"
    if not sessions.is_dir():
        return []
    found = []
    for folder in sorted(sessions.iterdir()):
        if not (folder / "payloads.jsonl").is_file():
            continue
        if not re.fullmatch(SESSION_ID, folder.name):
            raise ValueError(
                f"{folder}: session folder names may hold only letters, digits, '_' and '-'; rename it"
            )
        found.append(folder.name)
    return found


@dataclass(frozen=True)
class SessionListSettings(StepSettings):
    """Where the sessions come from: the twin's count, or the folders under `raw_dir`."""

    source: str
    raw_dir: str
    twin_sessions: int = config_key("twin.sessions")


def session_ids(settings: SessionListSettings) -> list[str]:
    if settings.source == "twin":
        return twin_session_ids(settings.twin_sessions)
    return recorded_session_ids(settings.raw_dir)


class TrajectoryError(ValueError):
    """A trajectory file breaks its format; the message names the file and what to fix."""


def find_trajectory(session_dir: Path | str) -> Path | None:
    """The session's trajectory file, or None when it has none."""
    found = [Path(session_dir) / name for name in TRAJECTORY_FILES if (Path(session_dir) / name).is_file()]
    if len(found) > 1:
        raise TrajectoryError(f"{session_dir}: both trajectory.csv and trajectory.parquet; keep one")
    return found[0] if found else None
