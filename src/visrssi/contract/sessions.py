"""Which recording sessions the pipeline builds."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any, Mapping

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


def session_ids(config: Mapping[str, Any]) -> list[str]:
    if config["source"] == "twin":
        return twin_session_ids(config["twin"]["sessions"])
    return recorded_session_ids(config["raw_dir"])
