"""Labels that flag themselves: a registered image whose SfM position disagrees with its
neighbours or rests on weak evidence is flagged with a reason, and the poses step then treats it as
unregistered (the windows do not use it; docs/sfm.md, "Flagged labels").

Reasons, each a test on the aligned labels or the model they come from:
- `jump`: the label, alone or with at most `JUMP_MAX_LABELS - 1` others, is cut off from the
  labels before and after it by jumps faster than `align.max_speed_m_s` (plus `align.max_error_m`),
  or lies off the track between its neighbours by more than `align.max_error_m` and the
  session's own spread;
- `off_floor`: the camera centre lies more than `poses.max_off_floor_m` off the plane through the
  session's camera centres (a ground robot's camera keeps its height), and further than the
  session's own heights spread about it (a hand-held camera or an uneven floor spreads wider);
- `few_points`: the image sees fewer than `poses.min_points` of the model's 3-D points;
- `reprojection`: its observations reproject with a mean error above `poses.max_reprojection_px`
  and above the session's own spread of those errors;
- `chunks`: of the overlapping chunks of a long session that hold its image, none puts it within
  `align.max_error_m` of where the merged model does (merge.py keeps that spread; it is scaled to
  metres here).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pycolmap

from visrssi.sfm.names import in_session, session_images
from visrssi.sfm.settings import PoseSettings
from visrssi.sfm.track import drivable_pieces

REASONS = ("jump", "off_floor", "few_points", "reprojection", "chunks")
# The most labels in a row that one jump test flags: a short misplaced stretch between right ones.
# A longer one is a part of the model that the alignment judges (align.py), not a label.
JUMP_MAX_LABELS = 3
# The plane is refit without the centres this far off the first fit (in units of the bound), so
# that a few labels far off do not tilt it towards themselves.
PLANE_REFIT_TOLERANCES = 1.0
# A session's own outlier bound (session_spread): a modified z-score of 3.5, and the factor from a
# median absolute deviation to a normal distribution's standard deviation.
OUTLIER_Z = 3.5
MAD_TO_SD = 1.4826


def image_evidence(rec: pycolmap.Reconstruction, session: str) -> pd.DataFrame:
    """Per registered session image: how many 3-D points it sees and their mean reprojection error (px)."""
    rows = []
    for _, name, image in session_images(rec, session):
        observed = [p for p in image.points2D if p.has_point3D()]
        error = np.nan
        if observed:
            world = np.array([rec.point3D(p.point3D_id).xyz for p in observed])
            pose = image.cam_from_world().matrix()
            in_camera = world @ pose[:, :3].T + pose[:, 3]
            projected = rec.camera(image.camera_id).img_from_cam(in_camera)
            error = float(np.mean(np.linalg.norm(projected - np.array([p.xy for p in observed]), axis=1)))
        rows.append((name, len(observed), error))
    return pd.DataFrame(rows, columns=["image", "points", "reprojection_px"])


def chunk_spread_m(spread: list[dict], mapped: pd.DataFrame, aligned: pd.DataFrame, session: str) -> pd.DataFrame:
    """Per session image held by several chunks: its spread (merge.py: how far the mapped model
    puts it from the nearest chunk's pose, in the mapped model's units) in metres, through the alignment's scale: the median ratio of the steps between
    consecutive labels in the aligned and the mapped model (both: image, x, y, z in time order)."""
    rows = [(in_session(session, entry["name"]), entry["spread"]) for entry in spread]
    table = pd.DataFrame([row for row in rows if row[0] is not None], columns=["image", "chunk_spread_m"])
    both = mapped.merge(aligned, on="image", suffixes=("_mapped", "_aligned"))
    steps = {side: np.linalg.norm(np.diff(both[[f"{a}_{side}" for a in "xyz"]].to_numpy(), axis=0), axis=1)
             for side in ("mapped", "aligned")}
    moved = steps["mapped"] > 0
    scale = float(np.median(steps["aligned"][moved] / steps["mapped"][moved])) if moved.any() else np.nan
    return table.assign(chunk_spread_m=table["chunk_spread_m"] * scale)


def jump_flags(t_s: np.ndarray, xyz: np.ndarray, settings: PoseSettings) -> np.ndarray:
    """The labels (rows in time order) in a short run that no drivable step joins to the labels
    before and after it, or, among the others, off the track between their neighbours
    (`off_track_flags`). Only
    consecutive labels are linked here: the alignment's track links past a misplaced label on
    purpose (`track.LINK_NEIGHBOURS`), which is what this must find."""
    pieces = drivable_pieces(t_s, xyz, settings.max_speed_m_s, settings.max_error_m, neighbours=1)
    sizes = np.bincount(pieces)
    cut_off = (sizes[pieces] <= JUMP_MAX_LABELS) & (sizes[pieces] < sizes.max())
    # Off the track among the others: a cut-off run would drag its good neighbours' tracks off too.
    kept = ~cut_off
    cut_off[kept] = off_track_flags(t_s[kept], xyz[kept], settings.max_error_m, settings.max_gap_s)
    return cut_off


def off_track_flags(t_s: np.ndarray, xyz: np.ndarray, tolerance_m: float, max_gap_s: float) -> np.ndarray:
    """The labels further in the floor plane from where their two neighbours put them (linear in
    time between them, at most `max_gap_s` apart) than `tolerance_m` and the session's own spread
    of such distances, and further than either neighbour: a label half a metre off passes the
    speed test at a robot's pace, but not this one, and its neighbours, which it pulls half as
    far, stay unflagged."""
    off = np.zeros(len(t_s))
    if len(t_s) >= 3:
        before, after = np.arange(len(t_s) - 2), np.arange(2, len(t_s))
        share = ((t_s[1:-1] - t_s[before]) / np.maximum(t_s[after] - t_s[before], 1e-9))[:, None]
        expected = xyz[before, :2] + share * (xyz[after, :2] - xyz[before, :2])
        off[1:-1] = np.where(t_s[after] - t_s[before] <= max_gap_s,
                             np.linalg.norm(xyz[1:-1, :2] - expected, axis=1), 0.0)
    bound = max(tolerance_m, float(np.median(off)) + session_spread(off))
    peak = off >= np.maximum(np.r_[0.0, off[:-1]], np.r_[off[1:], 0.0])
    return (off > bound) & peak


def session_spread(values: np.ndarray) -> float:
    """How far a value of this session may lie from the session's median before it is an outlier
    of the session itself: a modified z-score of 3.5 (Iglewicz and Hoaglin, "How to Detect and
    Handle Outliers", 1993), i.e. 3.5 robust standard deviations (1.4826 x the median absolute
    deviation). 0 for fewer than 3 values."""
    finite = values[np.isfinite(values)]
    if len(finite) < 3:
        return 0.0
    return float(OUTLIER_Z * MAD_TO_SD * np.median(np.abs(finite - np.median(finite))))


def off_floor_flags(xyz: np.ndarray, tolerance_m: float) -> np.ndarray:
    """The centres off the least-squares plane z = a x + b y + c through them by more than
    `tolerance_m` and more than the session's own heights spread (`session_spread`): a hand-held
    camera or an uneven floor widens the bound, a ground robot's steady camera keeps the setting."""
    if len(xyz) < 3:
        return np.zeros(len(xyz), dtype=bool)
    design = np.c_[xyz[:, :2], np.ones(len(xyz))]
    inliers = np.ones(len(xyz), dtype=bool)
    for _ in range(2):
        plane = np.linalg.lstsq(design[inliers], xyz[inliers, 2], rcond=None)[0]
        residual = xyz[:, 2] - design @ plane
        off = np.abs(residual - np.median(residual[inliers]))
        bound = max(tolerance_m, session_spread(residual[inliers]))
        inliers = off <= PLANE_REFIT_TOLERANCES * bound
        if inliers.sum() < 3:
            break
    return off > bound


def reprojection_flags(errors_px: np.ndarray, max_px: float) -> np.ndarray:
    """Mean reprojection errors above `max_px` and above the session's own spread of them."""
    finite = errors_px[np.isfinite(errors_px)]
    bound = max(max_px, float(np.median(finite)) + session_spread(finite)) if len(finite) else max_px
    return np.nan_to_num(errors_px, nan=0.0) > bound


def label_flags(table: pd.DataFrame, evidence: pd.DataFrame, settings: PoseSettings) -> pd.Series:
    """The reasons (joined by "+", "" for none) each row of `table` (image, t, x, y, z; sorted by t)
    with a position is flagged for; "" for the rows without one."""
    flags = pd.Series("", index=table.index, dtype="string")
    placed = table["x"].notna().to_numpy()
    if not placed.any():
        return flags
    rows = table.loc[placed]
    xyz = rows[["x", "y", "z"]].to_numpy(dtype=float)
    evidence = rows[["image"]].merge(evidence, on="image", how="left")
    tests = {
        "jump": jump_flags(rows["t"].to_numpy() / 1e9, xyz, settings),
        "off_floor": off_floor_flags(xyz, settings.max_off_floor_m),
        "few_points": evidence["points"].fillna(0).to_numpy() < settings.min_points,
        "reprojection": reprojection_flags(evidence["reprojection_px"].to_numpy(dtype=float),
                                           settings.max_reprojection_px),
        "chunks": evidence["chunk_spread_m"].fillna(0).to_numpy() > settings.max_error_m,
    }
    reasons = ["+".join(reason for reason in REASONS if tests[reason][row]) for row in range(len(rows))]
    flags.loc[placed] = reasons
    return flags
