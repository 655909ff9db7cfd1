"""Labels that flag themselves: a registered image whose SfM position disagrees with its
neighbours or rests on weak evidence is flagged with a reason, and the poses step then treats it as
unregistered (the windows do not use it; docs/sfm.md, "Flagged labels").

Reasons, each a test on the aligned labels or the model they come from:
- `jump`: the label, alone or with at most `JUMP_MAX_LABELS - 1` others, is cut off from the
  labels before and after it by jumps faster than `align.max_speed_m_s` (plus `align.max_error_m`);
- `off_floor`: the camera centre lies more than `poses.max_off_floor_m` off the plane through the
  session's camera centres (a ground robot's camera keeps its height);
- `few_points`: the image sees fewer than `poses.min_points` of the model's 3-D points;
- `reprojection`: its observations reproject with a mean error above `poses.max_reprojection_px`.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pycolmap

from visrssi.sfm.names import session_images
from visrssi.sfm.settings import PoseSettings
from visrssi.sfm.track import drivable_pieces

REASONS = ("jump", "off_floor", "few_points", "reprojection")
# The most labels in a row that one jump test flags: a short misplaced stretch between right ones.
# A longer one is a part of the model that the alignment judges (align.py), not a label.
JUMP_MAX_LABELS = 3
# The plane is refit without the centres this far off the first fit (in units of the tolerance),
# so that a few labels far off do not tilt it towards themselves.
PLANE_REFIT_TOLERANCES = 1.0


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


def jump_flags(t_s: np.ndarray, xyz: np.ndarray, settings: PoseSettings) -> np.ndarray:
    """The labels (rows in time order) in a short run that no drivable step joins to the labels
    before and after it. Only consecutive labels are linked here: the alignment's track links
    past a misplaced label on purpose (`track.LINK_NEIGHBOURS`), which is what this must find."""
    pieces = drivable_pieces(t_s, xyz, settings.max_speed_m_s, settings.max_error_m, neighbours=1)
    sizes = np.bincount(pieces)
    return (sizes[pieces] <= JUMP_MAX_LABELS) & (sizes[pieces] < sizes.max())


def off_floor_flags(xyz: np.ndarray, tolerance_m: float) -> np.ndarray:
    """The centres more than `tolerance_m` off the least-squares plane z = a x + b y + c through them."""
    if len(xyz) < 3:
        return np.zeros(len(xyz), dtype=bool)
    design = np.c_[xyz[:, :2], np.ones(len(xyz))]
    inliers = np.ones(len(xyz), dtype=bool)
    for _ in range(2):
        plane = np.linalg.lstsq(design[inliers], xyz[inliers, 2], rcond=None)[0]
        off = np.abs(design @ plane - xyz[:, 2])
        inliers = off <= PLANE_REFIT_TOLERANCES * tolerance_m
        if inliers.sum() < 3:
            break
    return off > tolerance_m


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
        "reprojection": evidence["reprojection_px"].fillna(0).to_numpy() > settings.max_reprojection_px,
    }
    reasons = ["+".join(reason for reason in REASONS if tests[reason][row]) for row in range(len(rows))]
    flags.loc[placed] = reasons
    return flags
