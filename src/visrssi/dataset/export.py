"""Write the dataset as it is published: Parquet per split with every column, the CSV in the
original 7-column layout, the site it was recorded at, and statistics.

- `data/<split>.parquet`: the dataset tables (docs/dataset.md) with RSSI in dBm as measured or
  filled (not normalised), the filled-value flags and the reading counts: what the card's `configs`
  point at, and what the Hugging Face hub reads. `data/guard.parquet` (and `csv/guard.csv`) hold
  the guard's rows (`split.guard_s`), which no split holds, so that every row is published.
- `csv/<split>.csv`: the original work's layout, one column per gateway then x and y in metres.
- `site/site.json` and `site/reference_locations.txt`: the floor plan, the gateways' positions and
  the surveyed reference spots, so a user can run a geometric baseline or draw the data on the plan.

With `publish.pseudonymise_macs`, every MAC address (the rows' `beacon`, the site's beacons and
gateways) is replaced by its keyed hash (visrssi.dataset.publish).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path

import pandas as pd

from visrssi.dataset.contract import LABELS, PARTS, gateway_names, rssi_columns, write_dataset_table
from visrssi.dataset.io import read_json, write_json
from visrssi.dataset.publish import PublishSettings, mac_key, pseudonym
from visrssi.dataset.settings import ExportSettings

CSV_FLOAT_FORMAT = "%.4f"


def write_csv(table: pd.DataFrame, path: Path | str) -> None:
    """Gateway RSSI columns then x, y, with a header naming them."""
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    columns = rssi_columns(gateway_names(table)) + LABELS
    table[columns].to_csv(path, index=False, float_format=CSV_FLOAT_FORMAT, lineterminator="\n")


def published_table(table: pd.DataFrame, key: bytes | None) -> pd.DataFrame:
    """A split table as published: every contract column, the beacons under their pseudonyms."""
    return table.assign(beacon=table["beacon"].map(lambda mac: pseudonym(mac, key)))


def published_site(site: dict, key: bytes | None) -> dict:
    """site.json with every MAC under its pseudonym."""
    site = json.loads(json.dumps(site))
    for entry in site.get("gateways", []) + site.get("beacons", []):
        entry["mac"] = pseudonym(entry["mac"], key)
    return site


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
            "pairs_per_split": {name: int(row.get(name, 0)) for name in PARTS},  # the guard's too
            # A trajectory-labelled session's poses are window centres, not images (image null).
            "images": int(frame["image"].notna().sum()),
            "registered_images": int((frame["registered"] & frame["image"].notna()).sum()),
            "seconds": round(fill_reports[session]["windows_per_beacon"] * window_s, 3),
            "windows_dropped": fill_reports[session]["dropped"],
        }
    total = {key: sum(s[key] for s in sessions.values())
             for key in ("pairs", "images", "registered_images", "seconds")}
    return {"sessions": sessions, "total": total}


def main(inputs: Mapping[str, str], poses: list[str], fill_reports: list[str], data: Mapping[str, str],
         csv: Mapping[str, str], site: str, locations: str, site_out: str, locations_out: str, stats: str,
         settings: ExportSettings, publish: PublishSettings) -> None:
    key = mac_key(publish)
    tables = {name: pd.read_parquet(path) for name, path in inputs.items()}
    for name, table in tables.items():
        write_dataset_table(published_table(table, key), data[name])
        write_csv(table, csv[name])
    write_json(published_site(read_json(site), key), site_out)
    Path(locations_out).write_bytes(Path(locations).read_bytes())
    stats_data = statistics(tables, {Path(p).stem: pd.read_parquet(p) for p in poses},
                            {Path(p).stem: read_json(p) for p in fill_reports}, settings.window_s)
    write_json(stats_data, stats)
