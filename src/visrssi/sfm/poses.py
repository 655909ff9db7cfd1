"""Step 6: one pose row per image of a session, in world metres (floor plane x, y).

A registered image's position is its camera centre in the aligned model, -R^T t of its
cam_from_world pose (`source` "sfm"), unless the label flags itself (`flags.py`): it is then kept
with `source` "flagged", its reasons in `flag`, and counts as unregistered, so the windows do not
use it. Every other image (not a keyframe, not registered, flagged or unusable) is interpolated
linearly in time between the registered images around it, when they are at most `poses.max_gap_s`
apart (`source` "interpolated"); before the first and after the last registered image it is
extrapolated from the two nearest ones, when at most `poses.max_gap_s` away (`source`
"extrapolated"); otherwise its position stays NaN (`source` "none"). With `poses.source: truth` the
twin's true image poses are used instead (`source` "truth"), for ablations and paper-scale runs
without rendering.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np
import pandas as pd
import pycolmap

from visrssi.contract.poses import POSES_SCHEMA, XYZ, write_poses
from visrssi.sfm.flags import chunk_spread_m, image_evidence, label_flags
from visrssi.sfm.names import session_images
from visrssi.sfm.settings import PoseSettings
from visrssi.trajectory.labels import trajectory_poses

log = logging.getLogger(__name__)

def camera_centres(rec: pycolmap.Reconstruction, session: str) -> pd.DataFrame:
    """World position (-R^T t) of each registered image of the session: image, x, y, z."""
    rows = [(name, *image.projection_center()) for _, name, image in session_images(rec, session)]
    return pd.DataFrame(rows, columns=["image", *XYZ])


def interpolate_by_time(t: np.ndarray, known: np.ndarray, xyz: np.ndarray, max_gap_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Fill the rows of `xyz` that are not `known` linearly in `t` (sorted) between the known
    rows around them, where those are at most `max_gap_s` apart. Returns (xyz, filled)."""
    known_t = t[known]
    if len(known_t) == 0:
        return xyz, np.zeros(len(t), dtype=bool)
    after = np.searchsorted(known_t, t)
    inside = (after > 0) & (after < len(known_t))
    gap = np.full(len(t), np.inf)
    gap[inside] = (known_t[after[inside]] - known_t[after[inside] - 1]) / 1e9
    filled = ~known & inside & (gap <= max_gap_s)
    out = xyz.copy()
    for axis in range(3):
        out[filled, axis] = np.interp(t[filled], known_t, xyz[known, axis])
    return out, filled


def extrapolate_ends(t: np.ndarray, known: np.ndarray, xyz: np.ndarray, max_gap_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Fill the rows before the first and after the last `known` row (`t` sorted, ns) that lie at
    most `max_gap_s` from it, linearly from the two known rows at that end (held at the one when
    only one is known). Returns (xyz, filled)."""
    out, filled = xyz.copy(), np.zeros(len(t), dtype=bool)
    rows = np.flatnonzero(known)
    if len(rows) == 0:
        return out, filled
    for end, inner, outside in ((rows[0], rows[min(1, len(rows) - 1)], np.arange(len(t)) < rows[0]),
                                (rows[-1], rows[max(len(rows) - 2, 0)], np.arange(len(t)) > rows[-1])):
        near = outside & (np.abs(t - t[end]) <= max_gap_s * 1e9)
        velocity = (xyz[end] - xyz[inner]) / ((t[end] - t[inner]) / 1e9) if inner != end else np.zeros(3)
        out[near] = xyz[end] + np.outer((t[near] - t[end]) / 1e9, velocity)
        filled |= near
    return out, filled


def label_evidence(mapped: pycolmap.Reconstruction, aligned: pd.DataFrame, session: str,
                   map_report: Path | str | None) -> pd.DataFrame:
    """What the flags read per registered image: the points it sees and their reprojection error
    in the model as mapped, and, for a session mapped in chunks, the chunks' spread in metres
    (`aligned`: the aligned camera centres, image, x, y, z in time order)."""
    spread = json.loads(Path(map_report).read_text()).get("chunk_spread", []) if map_report else []
    mapped_centres = aligned[["image"]].merge(camera_centres(mapped, session), on="image")
    return image_evidence(mapped, session).merge(chunk_spread_m(spread, mapped_centres, aligned, session),
                                                 on="image", how="left")


def sfm_poses(aligned_dir: Path | str, keyframes_path: Path | str, session: str,
              settings: PoseSettings, sparse_dir: Path | str | None = None,
              map_report: Path | str | None = None) -> pd.DataFrame:
    """The poses table from the aligned model. The flags' evidence (points seen, reprojection)
    comes from the model as mapped (`sparse_dir`; the aligned model moves each part by its own
    Sim3); without it, from the aligned model. The map step's report gives the spread between
    overlapping chunks, where the session was mapped in chunks."""
    images = pd.read_parquet(keyframes_path)[["image", "t"]].sort_values(["t", "image"], ignore_index=True)
    centres = camera_centres(pycolmap.Reconstruction(aligned_dir), session)
    table = images.merge(centres, on="image", how="left")
    evidence = label_evidence(pycolmap.Reconstruction(sparse_dir or aligned_dir), table.dropna(subset=["x"]),
                              session, map_report)
    table["flag"] = label_flags(table, evidence, settings)
    flagged = (table["flag"] != "").to_numpy()
    registered = table["x"].notna().to_numpy() & ~flagged
    t, max_gap_s = table["t"].to_numpy(), settings.max_gap_s
    xyz, between = interpolate_by_time(t, registered, table[XYZ].to_numpy(), max_gap_s)
    xyz, beyond = extrapolate_ends(t, registered, xyz, max_gap_s)
    between, beyond = between & ~flagged, beyond & ~flagged
    table[XYZ] = np.where(flagged[:, None], table[XYZ].to_numpy(), xyz)
    table["registered"] = registered
    table["source"] = np.select([registered, flagged, between, beyond],
                                ["sfm", "flagged", "interpolated", "extrapolated"], "none")
    log.info("%s poses: %s; flagged: %s", session, table["source"].value_counts().to_dict(),
             table.loc[flagged, "flag"].value_counts().to_dict())
    return table.astype(POSES_SCHEMA)


def truth_poses(truth_path: Path | str, images_path: Path | str) -> pd.DataFrame:
    """The twin's true image positions, at the same image times as SfM poses would have."""
    truth = pd.read_parquet(truth_path)
    truth = truth.loc[truth["kind"] == "image", ["image", *XYZ]]
    table = pd.read_parquet(images_path)[["image", "t"]].merge(truth, on="image", how="left")
    known = table["x"].notna()
    table["registered"] = known
    table["source"] = np.where(known, "truth", "none")
    table["flag"] = ""
    return table.sort_values(["t", "image"], ignore_index=True).astype(POSES_SCHEMA)


def main(output: Path | str, session: str, settings: PoseSettings, aligned: Path | str | None = None,
         sparse: Path | str | None = None, keyframes: Path | str | None = None, map_report: Path | str | None = None,
         truth: Path | str | None = None, images: Path | str | None = None,
         trajectory: Path | str | None = None) -> pd.DataFrame:
    """The poses step: labels from the session's trajectory, the twin's truth or the aligned model,
    whichever the rule's inputs hold (labels.smk chooses them per session)."""
    if trajectory is not None:
        table = trajectory_poses(trajectory_path=trajectory, settings=settings.trajectory)
    elif truth is not None:
        table = truth_poses(truth, images)
    else:
        table = sfm_poses(aligned, keyframes, session, settings, sparse, map_report)
    write_poses(table, output)
    return table
