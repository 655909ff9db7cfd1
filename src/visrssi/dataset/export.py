"""Write the dataset: Parquet per split, CSV in the original 7-column layout, and statistics.

The CSV files keep the original work's layout: one column per gateway (RSSI in dBm, as measured
or filled, not normalised), then x and y in metres.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from visrssi.core.settings import StepSettings, config_key
from visrssi.dataset.contract import LABELS, SPLITS, gateway_names, rssi_columns
from visrssi.dataset.io import read_json, write_json

CSV_FLOAT_FORMAT = "%.4f"


@dataclass(frozen=True)
class ExportSettings(StepSettings):
    window_s: float = config_key("window.seconds")


def write_csv(table: pd.DataFrame, path: Path | str) -> None:
    """Gateway RSSI columns then x, y, with a header naming them."""
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    columns = rssi_columns(gateway_names(table)) + LABELS
    table[columns].to_csv(path, index=False, float_format=CSV_FLOAT_FORMAT, lineterminator="\n")


def statistics(tables: Mapping[str, pd.DataFrame], poses: Mapping[str, pd.DataFrame],
               fill_reports: Mapping[str, dict], window_s: float) -> dict:
    """Per session and in total: pairs, images, registered images and seconds (like Table 4.1)."""
    pairs = pd.concat([t.assign(split=name) for name, t in tables.items()])
    per_split = pairs.groupby(["session", "split"]).size().unstack(fill_value=0)
    sessions = {}
    for session in sorted(poses):
        frame = poses[session]
        row = per_split.loc[session] if session in per_split.index else pd.Series(dtype=int)
        sessions[session] = {
            "pairs": int(row.sum()),
            "pairs_per_split": {name: int(row.get(name, 0)) for name in SPLITS},
            # A trajectory-labelled session's poses are window centres, not images (image null).
            "images": int(frame["image"].notna().sum()),
            "registered_images": int((frame["registered"] & frame["image"].notna()).sum()),
            "seconds": round(fill_reports[session]["windows_per_beacon"] * window_s, 3),
            "windows_dropped": fill_reports[session]["dropped"],
        }
    total = {key: sum(s[key] for s in sessions.values())
             for key in ("pairs", "images", "registered_images", "seconds")}
    return {"sessions": sessions, "total": total}


def main(inputs: Mapping[str, str], poses: list[str], fill_reports: list[str], csv: Mapping[str, str],
         stats: str, settings: ExportSettings) -> None:
    tables = {name: pd.read_parquet(path) for name, path in inputs.items()}
    for name, table in tables.items():
        write_csv(table, csv[name])
    stats_data = statistics(tables, {Path(p).stem: pd.read_parquet(p) for p in poses},
                            {Path(p).stem: read_json(p) for p in fill_reports}, settings.window_s)
    write_json(stats_data, stats)
