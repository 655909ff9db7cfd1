"""Writing the dataset chain's files: parent folders created, JSON formatted one way everywhere."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd


def write_json(data: dict, path: Path | str) -> None:
    """`data` as indented JSON; a NaN or infinity fails here (JSON has neither) rather than in a reader."""
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    Path(path).write_text(json.dumps(data, indent=2, allow_nan=False) + "\n")


def read_json(path: Path | str) -> dict:
    return json.loads(Path(path).read_text())


def write_table(table: pd.DataFrame, path: Path | str) -> None:
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    table.to_parquet(path, index=False)
