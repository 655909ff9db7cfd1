"""Report figures of what the dataset covers: window counts, test error per cell and the next
survey's waypoints on the floor plan, and the drift between sessions."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only, never a window
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.colors import ListedColormap  # noqa: E402

from visrssi.dataset.drift import format_p  # noqa: E402
from visrssi.dataset.plots import draw_floor_plan, frame_site, save_figure  # noqa: E402
from visrssi.contract.site import Site  # noqa: E402
from visrssi.survey.grid import Grid  # noqa: E402

UNVISITED = ListedColormap(["none", "#d62728"])
REASON_COLOURS = {"unvisited": "#d62728", "thin": "#ff7f0e", "high_error": "#9467bd"}
# Errors from pale yellow to dark red: the worst cells stay coloured, never the grey-black of walls.
ERROR_CMAP = "YlOrRd"


def _panel(ax, grid: Grid, values: np.ndarray, site: Site, title: str, cmap: str, label: str, fig,
           vmax: float | None = None) -> None:
    """One floor-plan panel: `values` [nx, ny] on the grid (NaN blank), walls, obstacles, gateways."""
    mesh = ax.pcolormesh(grid.x_edges, grid.y_edges, np.ma.masked_invalid(values).T, cmap=cmap,
                         vmin=0, vmax=vmax)
    fig.colorbar(mesh, ax=ax, shrink=0.8, label=label)
    draw_floor_plan(ax, site.floor_plan)
    for gateway in site.gateways:
        if gateway.position is not None:
            ax.plot(*gateway.position[:2], marker="^", markersize=9, color="cyan", markeredgecolor="black")
            ax.annotate(gateway.name, gateway.position[:2], xytext=(4, 4), textcoords="offset points",
                        fontsize=7)
    frame_site(ax, site, [(grid.x_edges[0], grid.y_edges[0]), (grid.x_edges[-1], grid.y_edges[-1])])
    ax.set_title(title, fontsize=10)


def _on_grid(grid: Grid, table: pd.DataFrame, column: str) -> np.ndarray:
    values = np.full((grid.nx, grid.ny), np.nan)
    values[table["i"].to_numpy(), table["j"].to_numpy()] = table[column].to_numpy(float)
    return values


def coverage_figure(grid: Grid, coverage: pd.DataFrame, splits: list[str], site: Site, path: Path | str) -> None:
    """Labelled windows per cell, all splits and each; never-reached free cells in red."""
    names = ["windows", *splits]
    fig, axes = plt.subplots(2, 2, figsize=(11, 7.6), constrained_layout=True)
    vmax = max(float(coverage["windows"].max()), 1.0)
    for ax, name in zip(axes.ravel(), names):
        counts = _on_grid(grid, coverage, name)
        counts[counts == 0] = np.nan
        total = int(coverage[name].sum())
        title = f"all splits: {total} windows" if name == "windows" else f"{name}: {total} windows"
        _panel(ax, grid, counts, site, title, "viridis", "windows per cell", fig, vmax=vmax)
        if name == "windows":
            unvisited = _on_grid(grid, coverage, "unvisited")
            ax.pcolormesh(grid.x_edges, grid.y_edges, np.ma.masked_equal(unvisited, 0).T, cmap=UNVISITED,
                          alpha=0.45, vmin=0, vmax=1)
            ax.set_title(f"{title}; {int(coverage['unvisited'].sum())} free cells never reached (red)",
                         fontsize=10)
    save_figure(fig, path)


def cell_error_figure(grid: Grid, errors: Mapping[str, pd.DataFrame], site: Site, path: Path | str) -> None:
    """Mean test error per cell, one panel per model (the best and KNN), on one colour scale."""
    fig, axes = plt.subplots(1, len(errors), figsize=(5.6 * len(errors), 3.9), constrained_layout=True,
                             squeeze=False)
    vmax = max(float(np.nanpercentile(pd.concat(errors.values())["mean_error_m"], 95)), 0.1)
    for ax, (title, table) in zip(axes.ravel(), errors.items()):
        _panel(ax, grid, _on_grid(grid, table, "mean_error_m"), site, title, ERROR_CMAP,
               "mean test error (m)", fig, vmax=vmax)
    save_figure(fig, path)


def waypoint_figure(grid: Grid, coverage: pd.DataFrame, waypoints: pd.DataFrame, site: Site,
                    path: Path | str) -> None:
    """The proposed waypoints, numbered by rank and coloured by reason, over the window counts."""
    fig, ax = plt.subplots(figsize=(8, 5.6), constrained_layout=True)
    counts = _on_grid(grid, coverage, "windows")
    counts[counts == 0] = np.nan
    _panel(ax, grid, counts, site, f"next survey: {len(waypoints)} waypoints, best first", "Greys",
           "windows per cell", fig)
    for reason, colour in REASON_COLOURS.items():
        mine = waypoints[waypoints["reason"] == reason]
        ax.scatter(mine["x"], mine["y"], s=120, color=colour, edgecolor="black", zorder=3,
                   label=f"{reason.replace('_', ' ')} ({len(mine)})")
        for _, w in mine.iterrows():
            ax.annotate(str(int(w["rank"])), (w["x"], w["y"]), ha="center", va="center", fontsize=7,
                        color="white", zorder=4)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=3, fontsize=8)
    save_figure(fig, path)


def drift_figure(sessions: pd.DataFrame, path: Path | str) -> None:
    """Per session and gateway against the other sessions: the shape statistic chi2 / dof with the
    shape and offset tests' p-values (flags outlined), and the mean shift with its standard
    error. With two sessions each is the other's only reference and both rows say the same, so one
    row shows the later session against the earlier."""
    order = list(dict.fromkeys(sessions["session"]))
    gateways = list(dict.fromkeys(sessions["gateway"]))
    index = sessions.set_index(["session", "gateway"])
    pair = len(order) == 2
    shown = order[1:] if pair else order
    row_labels = [f"{order[1]} against {order[0]}"] if pair else [f"{s} against the others" for s in order]
    ratio = np.array([[index.loc[(s, g), "chi2"] / max(index.loc[(s, g), "dof"], 1) for g in gateways]
                      for s in shown], float)
    fig, (left, right) = plt.subplots(1, 2, figsize=(15, 0.9 * len(shown) + 3.2), constrained_layout=True,
                                      width_ratios=[3, 2])
    vmax = float(np.nanmax(ratio)) if np.isfinite(ratio).any() else 1.0
    mesh = left.imshow(ratio, cmap="magma_r", aspect="auto", vmin=0, vmax=max(vmax, 1.0))
    fig.colorbar(mesh, ax=left, label="shape change: chi2 / degrees of freedom")
    for a, s in enumerate(shown):
        for b, g in enumerate(gateways):
            row = index.loc[(s, g)]
            text = (f"p shape {format_p(row['shape_p'])}\np offset {format_p(row['offset_p'])}"
                    if row["dof"] > 0 else f"untested\n{int(row['cells'])} cells")
            if row["flag"]:
                text += f"\n{row['flag'].upper()}"
                left.add_patch(plt.Rectangle((b - 0.5, a - 0.5), 1, 1, fill=False, edgecolor="cyan", lw=3))
            left.text(b, a, text, ha="center", va="center", fontsize=7, color="black",
                      bbox={"facecolor": "white", "alpha": 0.6, "linewidth": 0})
    left.set_xticks(range(len(gateways)), gateways)
    left.set_yticks(range(len(shown)), row_labels)
    left.set_title("Two sessions: each is the other's reference, one row shows both" if pair else
                   "Each session against the others at the same places; flagged cells outlined", fontsize=10)
    width = 0.8 / max(len(shown), 1)
    for a, (s, label) in enumerate(zip(shown, row_labels)):
        mine = sessions[sessions["session"] == s].set_index("gateway").reindex(gateways)
        right.errorbar(np.arange(len(gateways)) + (a - (len(shown) - 1) / 2) * width, mine["mean_shift_db"],
                       yerr=mine["mean_shift_se_db"], fmt="o", capsize=3, label=label)
    right.axhline(0, color="0.5", lw=0.8)
    right.set_xticks(range(len(gateways)), gateways)
    right.set_ylabel("mean shift (dB), ± 1 standard error")
    right.set_title("Mean RSSI shift, same cells", fontsize=10)
    right.legend(fontsize=8)
    save_figure(fig, path)
