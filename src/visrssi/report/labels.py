"""The report_trajectory step: a session's position labels on the floor plan, beside the twin's truth or
the session's own trajectory (the label styles and the figure saving serve the audit figure too)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402

from visrssi.contract.site import load_site  # noqa: E402
from visrssi.dataset.plots import draw_floor_plan  # noqa: E402
from visrssi.report.plots import PNG_METADATA  # noqa: E402
from visrssi.sfm.align import read_locations  # noqa: E402
from visrssi.trajectory.io import read_trajectory  # noqa: E402
from visrssi.trajectory.labels import beacon_track  # noqa: E402
from visrssi.trajectory.settings import TrajectorySettings  # noqa: E402

# How each label source is drawn; sources not listed (an unlabelled image: "none") are left out.
SOURCE_STYLE = {
    "sfm": {"color": "tab:blue", "label": "SfM (registered)"},
    "interpolated": {"color": "tab:orange", "label": "interpolated in time"},
    "extrapolated": {"color": "tab:purple", "label": "extrapolated past the first or last registered"},
    "flagged": {"color": "tab:red", "label": "SfM, flagged (not used)"},
    "truth": {"color": "tab:green", "label": "twin truth (poses.source: truth)"},
}


def save(figure, out: Path | str) -> None:
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(out, dpi=110, metadata=PNG_METADATA)
    plt.close(figure)


def main(poses_path: Path | str, site_path: Path | str, locations_path: Path | str, session: str, out: Path | str,
         truth_path: Path | str | None = None, trajectory_path: Path | str | None = None,
         settings: TrajectorySettings | None = None) -> None:
    """The image labels of one session over the floor plan, with the true path where the twin
    gives it or the session's own trajectory where it has one (the beacon's path, placed by
    `settings`), the reference images' surveyed positions and the gateways."""
    axes = trajectory_axes(poses_path, site_path, locations_path, session, truth_path, trajectory_path, settings)
    save(axes.figure, out)


def trajectory_axes(poses_path: Path | str, site_path: Path | str, locations_path: Path | str, session: str,
                    truth_path: Path | str | None, trajectory_path: Path | str | None,
                    settings: TrajectorySettings | None):
    poses = pd.read_parquet(poses_path)
    site = load_site(site_path)
    figure, axes = plt.subplots(figsize=(9, 6.5))
    draw_floor_plan(axes, site.floor_plan)
    if truth_path is not None:
        truth = pd.read_parquet(truth_path)
        path = truth[truth["kind"] == "second"].sort_values("t", kind="stable")
        axes.plot(path["x"], path["y"], color="0.2", linewidth=0.9, label="true path (twin)")
    if trajectory_path is not None:
        track = beacon_track(read_trajectory(trajectory_path), settings.beacon_offset_m, settings.clock_offset_s,
                             where=str(trajectory_path))
        axes.plot(track["x"], track["y"], color="0.2", linewidth=0.9, label="recorded trajectory (beacon)")
    ordered = poses.sort_values("t", kind="stable")
    labelled = ordered[ordered["x"].notna()]
    axes.plot(labelled["x"], labelled["y"], color="tab:blue", linewidth=0.5, alpha=0.4)
    for source, style in SOURCE_STYLE.items():
        rows = labelled[labelled["source"] == source]
        if len(rows):
            axes.scatter(rows["x"], rows["y"], s=9, color=style["color"], zorder=3,
                         label=f"{style['label']}: {len(rows)} images")
    for name, (x, y, _) in read_locations(locations_path).items():
        axes.plot(x, y, marker="*", markersize=11, color="red", markeredgecolor="black", zorder=4)
        axes.annotate(Path(name).stem, (x, y), textcoords="offset points", xytext=(4, 4), fontsize=7)
    axes.plot([], [], marker="*", linestyle="", color="red", markeredgecolor="black",
              label="reference images (surveyed)")
    for gateway in site.gateways:
        if gateway.position is not None:
            axes.plot(*gateway.position[:2], marker="^", markersize=9, color="cyan", markeredgecolor="black",
                      zorder=4)
            axes.annotate(gateway.name, gateway.position[:2], textcoords="offset points", xytext=(4, -10),
                          fontsize=7)
    unlabelled = int(poses["x"].isna().sum())
    axes.set(xlabel="x (m)", ylabel="y (m)", aspect="equal",
             title=f"{session}: {len(labelled)} of {len(poses)} images labelled ({unlabelled} without a position)")
    axes.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    figure.tight_layout()
    return axes
