"""Writing the dataset chain's files: parent folders created, JSON formatted one way everywhere."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pandas as pd


def json_safe(value: Any) -> Any:
    """`value` with every NaN or infinite float as None: JSON has neither, and `null` says "no value"."""
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write_json(data: dict, path: Path | str) -> None:
    """`data` as indented JSON, a value that is not a number as null (json_safe)."""
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    Path(path).write_text(json.dumps(json_safe(data), indent=2, allow_nan=False) + "\n")


def read_json(path: Path | str) -> dict:
    return json.loads(Path(path).read_text())


def write_table(table: pd.DataFrame, path: Path | str) -> None:
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    table.to_parquet(path, index=False)
