"""Which recording sessions the pipeline builds."""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from visrssi.core.settings import StepSettings, config_key

SESSION_ID = r"[A-Za-z0-9][A-Za-z0-9_-]*"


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
