"""Labels from a trajectory (`poses.source: trajectory`): the beacon's position at each window centre.

The trajectory tracks one point of the robot (LiDAR, odometry or motion-capture origin). The beacon
sits at `beacon_offset_m` from it in the robot frame (x forward, y left, z up), so its position is
the tracked point plus that offset turned by `yaw`. The trajectory's clock runs `clock_offset_s`
behind the collector's: collector time = trajectory time + offset. Positions are linear in time
between the two trajectory poses around each window centre, when those are at most
`poses.max_gap_s` apart; other windows get no label, as do images more than that from a pose.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pandas as pd

from visrssi.contract.poses import POSES_SCHEMA, XYZ
from visrssi.trajectory.io import TrajectoryError, read_trajectory
from visrssi.trajectory.settings import TrajectorySettings, TrajectoryLabelSettings

log = logging.getLogger(__name__)

TRAJECTORY = "trajectory"


def beacon_track(trajectory: pd.DataFrame, beacon_offset_m: tuple[float, float, float],
                 clock_offset_s: float, where: str = "trajectory") -> pd.DataFrame:
    """t (collector clock, ns), x, y, z of the beacon, from the tracked point's poses."""
    dx, dy, dz = beacon_offset_m
    x, y = trajectory["x"].to_numpy(), trajectory["y"].to_numpy()
    z = trajectory["z"].to_numpy() if "z" in trajectory else np.full(len(trajectory), np.nan)
    if dx or dy:
        if "yaw" not in trajectory:
            raise TrajectoryError(f"{where}: poses.trajectory.beacon_offset_m has a horizontal part, which "
                                  "needs the robot's heading; add a yaw column or set the offset's x, y to 0")
        cos, sin = np.cos(trajectory["yaw"].to_numpy()), np.sin(trajectory["yaw"].to_numpy())
        x, y = x + cos * dx - sin * dy, y + sin * dx + cos * dy
    return pd.DataFrame({"t": trajectory["t"].to_numpy() + int(round(clock_offset_s * 1e9)),
                         "x": x, "y": y, "z": z + dz})


def track_at(track: pd.DataFrame, times: np.ndarray, max_gap_s: float) -> np.ndarray:
    """x, y, z of a track (sorted by t) at `times`: linear between the poses around each time when
    they are at most `max_gap_s` apart, the pose itself at its own time, NaN elsewhere."""
    t = track["t"].to_numpy(dtype=np.int64)
    after = np.searchsorted(t, times, side="left")
    exact = (after < len(t)) & (t[np.minimum(after, len(t) - 1)] == times)
    inside = (after > 0) & (after < len(t))
    gap = np.full(len(times), np.inf)
    gap[inside] = (t[after[inside]] - t[after[inside] - 1]) / 1e9
    ok = exact | (inside & (gap <= max_gap_s))
    out = np.full((len(times), 3), np.nan)
    for axis, column in enumerate(XYZ):
        out[ok, axis] = np.interp(times[ok], t, track[column].to_numpy())
    return out


def window_centres(start_ns: int, end_ns: int, window_s: float) -> np.ndarray:
    """Centres of the windows (aligned to whole multiples of their width since the epoch, as the
    window step cuts them) from the one holding `start_ns` to the one holding `end_ns`."""
    width = int(round(window_s * 1e9))
    first, last = start_ns // width, end_ns // width
    return np.arange(first, last + 1, dtype=np.int64) * width + width // 2


def trajectory_poses(trajectory_path: Path | str, settings: TrajectoryLabelSettings) -> pd.DataFrame:
    """The poses table of a session labelled by its trajectory: one row per window centre over the
    trajectory's span (`image` null), `source` "trajectory", or "none" where a gap leaves no label."""
    track = beacon_track(read_trajectory(trajectory_path), settings.beacon_offset_m, settings.clock_offset_s,
                         where=str(trajectory_path))
    times = window_centres(int(track["t"].iloc[0]), int(track["t"].iloc[-1]), settings.window_s)
    xyz = track_at(track, times, settings.max_gap_s)
    labelled = ~np.isnan(xyz[:, 0])
    table = pd.DataFrame({"image": pd.Series([None] * len(times), dtype="string"), "t": times,
                          "x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2], "registered": labelled,
                          "source": np.where(labelled, TRAJECTORY, "none"), "flag": ""})
    log.info("%s: %d trajectory poses, %d window centres, %d labelled", trajectory_path, len(track),
             len(times), int(labelled.sum()))
    return table.astype(POSES_SCHEMA)


def reference_at_images(trajectory_path: Path | str, poses: pd.DataFrame,
                        settings: TrajectorySettings) -> pd.DataFrame:
    """The trajectory's beacon position at each image's time, shaped like the twin's truth
    (kind "image"), so SfM labels are audited against it as against truth."""
    track = beacon_track(read_trajectory(trajectory_path), settings.beacon_offset_m, settings.clock_offset_s,
                         where=str(trajectory_path))
    xyz = track_at(track, poses["t"].to_numpy(dtype=np.int64), settings.max_gap_s)
    return pd.DataFrame({"kind": "image", "image": poses["image"].to_numpy(), "x": xyz[:, 0], "y": xyz[:, 1],
                         "z": xyz[:, 2]})
