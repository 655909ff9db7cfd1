"""Step 7 (twin only): measure the labels against the twin's truth. Truth is only read here.

Writes a per-image error table and a summary: the registered fraction, and the median, p95 and
max 2-D (floor plane) error of the labels, overall and per pose source.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

# The accuracy the labels must reach on the default twin (issue 4).
TARGETS = {"registered_keyframes_min": 0.98, "median_2d_m_max": 0.05, "p95_2d_m_max": 0.15}


def error_table(poses: pd.DataFrame, truth: pd.DataFrame, keyframes: pd.DataFrame) -> pd.DataFrame:
    true = truth.loc[truth["kind"] == "image", ["image", "x", "y", "z"]].rename(
        columns={"x": "true_x", "y": "true_y", "z": "true_z"})
    table = (poses.merge(keyframes[["image", "usable", "keyframe"]], on="image", how="left")
             .merge(true, on="image", how="left"))
    table["error_2d_m"] = np.hypot(table["x"] - table["true_x"], table["y"] - table["true_y"])
    table["error_3d_m"] = np.sqrt(table["error_2d_m"] ** 2 + (table["z"] - table["true_z"]) ** 2)
    return table


def error_stats(errors: pd.Series) -> dict:
    errors = errors.dropna()
    if errors.empty:
        return {"count": 0}
    return {"count": int(len(errors)), "mean_m": float(errors.mean()), "median_m": float(errors.median()),
            "p95_m": float(errors.quantile(0.95)), "max_m": float(errors.max())}


def summarise(table: pd.DataFrame, session: str) -> dict:
    keyframes = table.loc[table["keyframe"].fillna(False).astype(bool)]
    overall = error_stats(table["error_2d_m"])
    summary = {
        "session": session,
        "images": int(len(table)),
        "keyframes": int(len(keyframes)),
        "registered_keyframe_fraction": float(keyframes["registered"].mean()) if len(keyframes) else 0.0,
        "registered_fraction": float(table["registered"].mean()),
        "labelled_fraction": float(table["x"].notna().mean()),
        "error_2d": overall,
        "error_2d_by_source": {source: error_stats(group["error_2d_m"])
                               for source, group in table.groupby("source") if source != "none"},
        "error_3d": error_stats(table["error_3d_m"]),
        "targets": TARGETS,
    }
    summary["meets_targets"] = bool(
        overall["count"] > 0
        and summary["registered_keyframe_fraction"] >= TARGETS["registered_keyframes_min"]
        and overall["median_m"] <= TARGETS["median_2d_m_max"]
        and overall["p95_m"] <= TARGETS["p95_2d_m_max"])
    return summary


def audit(poses_path: Path | str, truth_path: Path | str, keyframes_path: Path | str, session: str,
          summary_path: Path | str, table_path: Path | str) -> dict:
    table = error_table(pd.read_parquet(poses_path), pd.read_parquet(truth_path), pd.read_parquet(keyframes_path))
    summary = summarise(table, session)
    table.to_parquet(table_path, index=False)
    Path(summary_path).write_text(json.dumps(summary, indent=2) + "\n")
    return summary
