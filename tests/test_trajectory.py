"""Trajectory files and the labels made from them (no workflow; see test_trajectory_workflow.py)."""

import numpy as np
import pandas as pd
import pytest

from visrssi.report import labels
from visrssi.report.labels import trajectory_axes
from visrssi.testing.minew import FIXTURE as MINEW
from visrssi.contract.sessions import TrajectoryError, find_trajectory
from visrssi.trajectory.io import read_trajectory
from visrssi.trajectory.labels import beacon_track, trajectory_poses
from visrssi.trajectory.settings import TrajectoryLabelSettings, TrajectorySettings

T0_S = 1_765_533_600  # 2025-12-12T10:00:00Z


def write(path, **columns):
    pd.DataFrame(columns).to_csv(path, index=False)
    return path


@pytest.mark.parametrize("times", [
    ["2025-12-12T10:00:00Z", "2025-12-12T10:00:00.5+00:00", "2025-12-12T10:00:01"],  # no zone: UTC
    [T0_S, T0_S + 0.5, T0_S + 1],
    [T0_S * 10**9, T0_S * 10**9 + 500_000_000, (T0_S + 1) * 10**9],
])
def test_times_in_iso_epoch_seconds_or_ns_read_the_same(tmp_path, times):
    path = write(tmp_path / "trajectory.csv", t=times[::-1], x=[2.0, 1.0, 0.0], y=[0.0, 0.0, 0.0])
    table = read_trajectory(path)
    assert table["t"].tolist() == [T0_S * 10**9, T0_S * 10**9 + 500_000_000, (T0_S + 1) * 10**9]
    assert table["x"].tolist() == [0.0, 1.0, 2.0]  # sorted by time
    assert find_trajectory(tmp_path) == path


@pytest.mark.parametrize("columns, message", [
    ({"t": [T0_S * 1000], "x": [0], "y": [0]}, "neither epoch seconds nor epoch nanoseconds"),
    ({"t": [T0_S], "x": [0]}, "no column y"),
    ({"t": ["yesterday"], "x": [0], "y": [0]}, "row 0: 'yesterday' is not an ISO-8601 time"),
    ({"t": [T0_S, T0_S], "x": [0, 1], "y": [0, 1]}, "appears twice"),
    ({"t": [T0_S], "x": ["far"], "y": [0]}, "row 0: x 'far' is not a finite number"),
])
def test_a_broken_trajectory_is_refused_naming_the_file(tmp_path, columns, message):
    path = write(tmp_path / "trajectory.csv", **columns)
    with pytest.raises(TrajectoryError, match=message) as err:
        read_trajectory(path)
    assert str(path) in str(err.value)


def test_the_beacon_offset_turns_with_the_heading_and_the_clock_offset_shifts_time():
    trajectory = pd.DataFrame({"t": [0, 10**9], "x": [1.0, 1.0], "y": [2.0, 2.0], "yaw": [0.0, np.pi / 2]})
    track = beacon_track(trajectory, (0.5, 0.1, 1.2), clock_offset_s=-0.25)
    np.testing.assert_allclose(track[["x", "y"]].to_numpy(), [[1.5, 2.1], [0.9, 2.5]])
    assert track["t"].tolist() == [-250_000_000, 750_000_000]
    assert np.isnan(track["z"]).all()  # no z in the trajectory: no height, whatever the offset
    with pytest.raises(TrajectoryError, match="needs the robot's heading"):
        beacon_track(trajectory.drop(columns="yaw"), (0.5, 0.0, 0.0), 0.0)


def test_labels_at_window_centres_are_linear_and_none_across_a_long_gap(tmp_path):
    # Poses every 0.5 s for 3 s, then nothing for 10 s, then 2 s more.
    t = np.r_[np.arange(0, 3.01, 0.5), np.arange(13, 15.01, 0.5)] + T0_S
    path = write(tmp_path / "trajectory.csv", t=t, x=t - T0_S, y=np.zeros(len(t)))
    settings = {"poses.trajectory": {"beacon_offset_m": [0, 0, 0], "clock_offset_s": 0.0},
                "poses.max_gap_s": 5, "window.seconds": 1}
    poses = trajectory_poses(path, TrajectoryLabelSettings.from_selected(settings))
    # Every window from the first pose's to the last pose's; the last centre lies past the last pose.
    assert poses["t"].tolist() == [(T0_S + k) * 10**9 + 500_000_000 for k in range(16)]
    labelled = poses["source"] == "trajectory"
    assert labelled.tolist() == [True] * 3 + [False] * 10 + [True] * 2 + [False]
    np.testing.assert_allclose(poses.loc[labelled, "x"], [0.5, 1.5, 2.5, 13.5, 14.5])
    assert poses["image"].isna().all() and poses["registered"].tolist() == labelled.tolist()


def test_sfm_labels_are_audited_against_the_trajectory_with_evo_ape(tmp_path):
    import json

    from visrssi.sfm.audit import audit
    from visrssi.trajectory.labels import reference_at_images

    # The robot drives a 4 x 3 m rectangle; its trajectory (100 ms behind the collector) is the truth.
    corners = np.array([[0, 0], [4, 0], [4, 3], [0, 3], [0, 0]], dtype=float)
    t_traj = np.linspace(0, 40, 401)
    xy = np.c_[np.interp(t_traj, np.linspace(0, 40, 5), corners[:, 0]), np.interp(t_traj, np.linspace(0, 40, 5), corners[:, 1])]
    write(tmp_path / "trajectory.csv", t=T0_S + t_traj - 0.1, x=xy[:, 0], y=xy[:, 1])
    # SfM labels at 1 Hz image times: the same path turned by 2 degrees about the origin.
    t_img = np.arange(0, 40)
    true = np.c_[np.interp(t_img, t_traj, xy[:, 0]), np.interp(t_img, t_traj, xy[:, 1])]
    a = np.deg2rad(2)
    labels = true @ np.array([[np.cos(a), np.sin(a)], [-np.sin(a), np.cos(a)]])
    images = [f"images/{i:06d}.jpg" for i in t_img]
    poses = pd.DataFrame({"image": images, "t": (T0_S + t_img) * 10**9, "x": labels[:, 0], "y": labels[:, 1],
                          "z": 1.0, "registered": True, "source": "sfm", "flag": ""})
    poses.to_parquet(tmp_path / "poses.parquet")
    pd.DataFrame({"image": images, "usable": True, "keyframe": True}).to_parquet(tmp_path / "keyframes.parquet")
    settings = {"poses.trajectory": {"beacon_offset_m": [0, 0, 0], "clock_offset_s": 0.1}, "poses.max_gap_s": 5}

    reference = reference_at_images(tmp_path / "trajectory.csv", poses, TrajectorySettings.from_selected(settings))
    summary = audit(tmp_path / "poses.parquet", reference, tmp_path / "keyframes.parquet", "s01",
                    tmp_path / "audit.json", tmp_path / "audit.parquet", reference="trajectory")
    assert json.loads((tmp_path / "audit.json").read_text()) == summary
    expected = np.hypot(*(labels - true).T)
    assert summary["reference"] == "trajectory" and summary["error_2d"]["count"] == 40
    assert summary["error_2d"]["median_m"] == pytest.approx(np.median(expected), abs=1e-9)
    ape = summary["ape_2d"]
    assert ape["as_aligned"]["median_m"] == pytest.approx(np.median(expected), abs=1e-9)  # evo agrees
    assert ape["as_aligned"]["max_m"] > 0.15  # 2 degrees at 5 m
    assert ape["rigid_refit"]["max_m"] < 1e-6  # a pure rotation: all of it the alignment's


def test_the_trajectory_figure_draws_the_sessions_own_trajectory_beside_the_sfm_labels(tmp_path):
    t = np.arange(0, 10.01, 0.5)
    trajectory = write(tmp_path / "trajectory.csv", t=T0_S + t, x=0.3 * t, y=np.ones(len(t)), yaw=np.zeros(len(t)))
    poses = pd.DataFrame({"image": [f"images/{i:06d}.jpg" for i in range(5)], "t": (T0_S + 2 * np.arange(5)) * 10**9,
                          "x": 0.6 * np.arange(5) + 0.05, "y": 1.0, "z": 1.0, "registered": True, "source": "sfm"})
    poses.to_parquet(tmp_path / "poses.parquet")
    (tmp_path / "locations.txt").write_text("reference/images/r1.jpg 0.0 0.0 1.2\n")
    settings = TrajectorySettings.from_selected(
        {"poses.trajectory": {"beacon_offset_m": [0.5, 0, 0], "clock_offset_s": 0.0}, "poses.max_gap_s": 5})
    paths = (tmp_path / "poses.parquet", MINEW / "site.json", tmp_path / "locations.txt", "s01")

    axes = trajectory_axes(*paths, None, trajectory, settings)
    drawn = {line.get_label(): line for line in axes.get_lines()}
    recorded = drawn["recorded trajectory (beacon)"]
    np.testing.assert_allclose(recorded.get_xdata(), 0.3 * t + 0.5)  # the beacon, half a metre ahead
    np.testing.assert_allclose(recorded.get_ydata(), 1.0)
    assert "recorded trajectory (beacon)" not in {line.get_label() for line in
                                                  trajectory_axes(*paths, None, None, None).get_lines()}
    labels.main(*paths, tmp_path / "figure.png", trajectory_path=trajectory, settings=settings)
    assert (tmp_path / "figure.png").read_bytes().startswith(b"\x89PNG")
