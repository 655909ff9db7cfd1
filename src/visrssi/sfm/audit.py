"""Step 7: measure the labels against the twin's truth, or a recorded session's own trajectory.
Truth is only read here.

Writes a per-image error table and a summary: the registered fraction, the median, p95 and max
2-D (floor plane) error of the labels, overall and per pose source, and evo's APE (docs/real-data.md).
Flagged labels (`flags.py`) are left out of the overall figures, counted per reason, and scored:
how many of the labels more than `BAD_LABEL_M` off the flags catch, and how many good ones they lose.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pandas as pd
from evo.core import metrics
from evo.core.trajectory import PoseTrajectory3D

from visrssi.sfm.flags import REASONS
from visrssi.trajectory.labels import reference_at_images
from visrssi.trajectory.settings import TrajectorySettings

# The accuracy the labels must reach on the default twin (docs/sfm.md).
TARGETS = {"registered_keyframes_min": 0.98, "median_2d_m_max": 0.05, "p95_2d_m_max": 0.15}
# A label further off than this must not reach the windows (issue 22).
BAD_LABEL_M = 0.5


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


def ape_stats(table: pd.DataFrame) -> dict:
    """evo's absolute pose error (APE, translation) of the labels in the floor plane: as they stand,
    after the reference images' alignment, and after evo's best rigid refit to the reference
    (Umeyama, no scale). What the refit removes is the alignment's share of the error; what
    remains is the reconstruction's own."""
    both = table.dropna(subset=["x", "y", "true_x", "true_y"])
    if len(both) < 3:
        return {"count": int(len(both))}
    times = both["t"].to_numpy(dtype=np.float64) / 1e9
    identity = np.tile([1.0, 0.0, 0.0, 0.0], (len(both), 1))

    def floor_track(x, y):
        return PoseTrajectory3D(positions_xyz=np.c_[both[x], both[y], np.zeros(len(both))],
                                orientations_quat_wxyz=identity, timestamps=times)

    labels, reference = floor_track("x", "y"), floor_track("true_x", "true_y")
    out = {"count": int(len(both))}
    for name, estimate in (("as_aligned", labels), ("rigid_refit", copy.deepcopy(labels))):
        if name == "rigid_refit":
            estimate.align(reference, correct_scale=False)
        ape = metrics.APE(metrics.PoseRelation.translation_part)
        ape.process_data((reference, estimate))
        stats = ape.get_all_statistics()
        out[name] = {f"{k}_m": float(stats[k]) for k in ("rmse", "mean", "median", "max")}
    return out


def flag_report(table: pd.DataFrame) -> dict:
    """Flagged labels per reason (a label with two reasons counts under each), and against the
    reference: of the model's labels (kept or flagged) more than BAD_LABEL_M off, how many are
    flagged (caught); of the others, how many are flagged (lost)."""
    flagged = table["source"] == "flagged"
    reasons = table.loc[flagged, "flag"].str.split("+").explode().value_counts()
    model = table.loc[table["source"].isin(["sfm", "flagged"]) & table["error_2d_m"].notna()]
    bad = model["error_2d_m"] > BAD_LABEL_M
    caught, lost = (bad & (model["source"] == "flagged")), (~bad & (model["source"] == "flagged"))
    return {"flagged": int(flagged.sum()), "by_reason": {k: int(reasons.get(k, 0)) for k in REASONS},
            "bad_label_m": BAD_LABEL_M, "bad_labels": int(bad.sum()), "bad_caught": int(caught.sum()),
            "good_labels": int((~bad).sum()), "good_lost": int(lost.sum())}


def summarise(table: pd.DataFrame, session: str, reference: str = "truth") -> dict:
    keyframes = table.loc[table["keyframe"].fillna(False).astype(bool)]
    overall = error_stats(table.loc[table["source"] != "flagged", "error_2d_m"])
    summary = {
        "session": session,
        "reference": reference,
        "images": int(len(table)),
        "keyframes": int(len(keyframes)),
        "registered_keyframe_fraction": float(keyframes["registered"].mean()) if len(keyframes) else 0.0,
        "registered_fraction": float(table["registered"].mean()),
        "labelled_fraction": float((table["x"].notna() & (table["source"] != "flagged")).mean()),
        "images_by_source": {k: int(v) for k, v in table["source"].value_counts().sort_index().items()},
        "flags": flag_report(table),
        "error_2d": overall,
        "error_2d_by_source": {source: error_stats(group["error_2d_m"])
                               for source, group in table.groupby("source") if source != "none"},
        "error_3d": error_stats(table.loc[table["source"] != "flagged", "error_3d_m"]),
        "ape_2d": ape_stats(table.loc[table["source"] != "flagged"]),
        "targets": TARGETS,
    }
    summary["meets_targets"] = bool(
        overall["count"] > 0
        and summary["registered_keyframe_fraction"] >= TARGETS["registered_keyframes_min"]
        and overall["median_m"] <= TARGETS["median_2d_m_max"]
        and overall["p95_m"] <= TARGETS["p95_2d_m_max"])
    return summary


def audit(poses_path: Path | str, truth: pd.DataFrame, keyframes_path: Path | str, session: str,
          summary_path: Path | str, table_path: Path | str, reference: str = "truth") -> dict:
    """`truth` holds the reference position of each image (kind "image"): the twin's truth, or the
    session's trajectory at the image times (`reference` "trajectory", see
    visrssi.trajectory.labels.reference_at_images)."""
    table = error_table(pd.read_parquet(poses_path), truth, pd.read_parquet(keyframes_path))
    summary = summarise(table, session, reference)
    table.to_parquet(table_path, index=False)
    Path(summary_path).write_text(json.dumps(summary, indent=2) + "\n")
    return summary


def main(poses: Path | str, keyframes: Path | str, session: str, summary: Path | str, errors: Path | str,
         settings: TrajectorySettings, truth: Path | str | None = None, trajectory: Path | str | None = None) -> dict:
    """The audit step: against the session's own trajectory where the rule gives one, else the twin's truth."""
    if trajectory is not None:
        reference = reference_at_images(trajectory_path=trajectory, poses=pd.read_parquet(poses), settings=settings)
        return audit(poses, reference, keyframes, session, summary, errors, "trajectory")
    return audit(poses, pd.read_parquet(truth), keyframes, session, summary, errors, "truth")
