"""Trajectory labels through real Snakemake: the tiny twin's sessions as recordings whose robot
localised itself (its truth, with noise, on a clock that runs behind the collector's)."""

import json

import numpy as np
import pandas as pd
import pytest
import yaml

from visrssi.testing.project import built_copy, run
from visrssi.trajectory.labels import track_at

NOISE_M = 0.03       # the robot's localisation noise, per axis
CLOCK_OFFSET_S = 2.5  # the trajectory's clock runs this far behind the collector's


def recorded_with_trajectories(tiny_run, dest, **poses):
    """The built tiny twin as `source: recorded`, each session with a noisy, late trajectory."""
    root = built_copy(tiny_run, dest)
    rng = np.random.default_rng(0)
    for session in ("s01", "s02"):
        truth = pd.read_parquet(root / f"data/raw/truth/{session}.parquet")
        seconds = truth[truth["kind"] == "second"]
        pd.DataFrame({
            "t": (seconds["t"] - int(CLOCK_OFFSET_S * 1e9)) / 1e9,  # epoch seconds
            "x": seconds["x"] + rng.normal(0, NOISE_M, len(seconds)),
            "y": seconds["y"] + rng.normal(0, NOISE_M, len(seconds)),
            "yaw": seconds["yaw"],
        }).to_csv(root / f"data/raw/sessions/{session}/trajectory.csv", index=False, float_format="%.6f")
    config = yaml.safe_load((root / "config.yaml").read_text())
    config["source"] = "recorded"
    config["poses"] = {**config.get("poses", {}), **poses,
                       "trajectory": {"clock_offset_s": CLOCK_OFFSET_S}}
    (root / "config.yaml").write_text(yaml.safe_dump(config))
    return root


def true_track(root, session):
    truth = pd.read_parquet(root / f"data/raw/truth/{session}.parquet")
    return truth[truth["kind"] == "second"].sort_values("t")


@pytest.mark.e2e
def test_a_session_labelled_by_its_trajectory_alone_gets_labels_within_the_noise(tiny_run, tmp_path):
    root = recorded_with_trajectories(tiny_run, tmp_path / "run", source="trajectory")
    # Labelled by its trajectory, no session needs an SfM job, even built from scratch.
    plan = run(["snakemake", "-n", "--forceall", "all"], root).stdout
    assert "poses" in plan and not any(f" {rule} " in plan for rule in ("keyframes", "features", "map", "align"))
    windows = "results/windows/s01.parquet"
    run(["snakemake", "--cores", "2", windows], root)
    poses = pd.read_parquet(root / "results/poses/s01.parquet")
    assert set(poses["source"]) <= {"trajectory", "none"} and poses["image"].isna().all()
    table = pd.read_parquet(root / windows)
    labelled = table.dropna(subset=["x", "y"])
    assert len(labelled) >= 0.9 * len(table)
    # Against the truth at the window centres, on the collector's clock: within the noise. A wrong
    # or missing clock offset moves the labels 2.5 s along the walk (about a metre).
    true = track_at(true_track(root, "s01"), labelled["t"].to_numpy(), 2.0)
    error = np.hypot(labelled["x"] - true[:, 0], labelled["y"] - true[:, 1])
    assert np.isfinite(error).all()  # every labelled window lies within the true walk
    assert np.median(error) < 2 * NOISE_M
    assert np.quantile(error, 0.95) < 4 * NOISE_M + 0.03  # plus the linear interpolation within a second


@pytest.mark.e2e
def test_sfm_labels_of_a_session_with_images_and_a_trajectory_are_audited_against_it(tiny_run, tmp_path):
    root = recorded_with_trajectories(tiny_run, tmp_path / "run", source="sfm")
    result = run(["snakemake", "--cores", "2", "results/sfm/s01/audit.json"], root)
    # The SfM models are up to date: only the audit reruns, now against the trajectory.
    assert "rule map" not in result.stdout + result.stderr
    against_trajectory = json.loads((root / "results/sfm/s01/audit.json").read_text())
    against_truth = json.loads(tiny_run.path("results/sfm/s01/audit.json").read_text())
    assert against_trajectory["reference"] == "trajectory" and against_truth["reference"] == "truth"
    assert against_trajectory["registered_fraction"] == against_truth["registered_fraction"]
    # The same labels, measured against a reference noisier by NOISE_M per axis.
    assert abs(against_trajectory["error_2d"]["median_m"] - against_truth["error_2d"]["median_m"]) < 2 * NOISE_M
    assert against_trajectory["error_2d"]["count"] >= 0.9 * against_truth["error_2d"]["count"]
    assert against_trajectory["ape_2d"]["as_aligned"]["median_m"] == pytest.approx(
        against_trajectory["error_2d"]["median_m"])
