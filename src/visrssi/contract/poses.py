"""The poses table every label source writes: one row per image of a session, in world metres.

`flag` holds the reasons an SfM label flagged itself (`sfm/flags.py`), "" for every other row.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

POSES_SCHEMA = {"image": "string", "t": "int64", "x": "float64", "y": "float64", "z": "float64",
                "registered": "bool", "source": "string", "flag": "string"}
XYZ = ["x", "y", "z"]


def write_poses(table: pd.DataFrame, output: Path | str) -> None:
    if table["registered"].sum() == 0:
        raise ValueError(f"{output}: no image has a pose; nothing to label the readings with")
    table.to_parquet(output, index=False)
