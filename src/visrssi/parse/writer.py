"""The parse step's tables: their schemas, the quarantine as it is collected, and the writer."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import pandas as pd
import pyarrow as pa

READINGS_SCHEMA = {"session": "string", "seq": "int64", "gateway": "string", "beacon": "string",
                   "t": "int64", "rssi": "int16", "image": "string", "received_at": "int64"}
QUARANTINE_SCHEMA = {"session": "string", "line": "int64", "seq": "Int64", "element": "int64",
                     "reason": "string", "detail": "string", "raw": "string"}
IMAGES_SCHEMA = {"image": "string", "t": "int64", "posts": "int64", "exists": "bool", "readable": "bool"}


@dataclass
class ParseResult:
    readings: pd.DataFrame
    quarantine: pd.DataFrame
    images: pd.DataFrame
    report: dict


def strings(values, index) -> pd.api.extensions.ExtensionArray:
    """values[index] as a pandas "string" array, built in Arrow (far faster than from Python objects)."""
    return pd.array(pa.array(values, pa.large_string()).take(index), dtype="string")


class Quarantine:
    """Collects quarantined lines and readings as columns."""

    def __init__(self, session: str):
        self.session = session
        self.columns: dict[str, list] = {k: [] for k in QUARANTINE_SCHEMA if k != "session"}

    def add_line(self, line: int, seq, reason: str, detail: str, raw: str) -> None:
        for key, value in zip(("line", "seq", "element", "reason", "detail", "raw"),
                              (line, seq, -1, reason, detail, raw)):
            self.columns[key].append(value)

    def add_readings(self, frame: pd.DataFrame) -> None:
        for key in self.columns:
            self.columns[key].extend(frame[key].tolist())

    def frame(self) -> pd.DataFrame:
        df = pd.DataFrame(self.columns)
        df.insert(0, "session", self.session)
        return df.astype(QUARANTINE_SCHEMA)


def write_result(result: ParseResult, readings: Path | str, quarantine: Path | str,
                 images: Path | str, report: Path | str) -> None:
    for frame, path in ((result.readings, readings), (result.quarantine, quarantine),
                        (result.images, images)):
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        frame.to_parquet(path, index=False)
    Path(report).parent.mkdir(parents=True, exist_ok=True)
    Path(report).write_text(json.dumps(result.report, indent=2) + "\n")
