"""Report plots of the dataset: label histograms per split, and mean RSSI maps per gateway."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only, never a window
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from visrssi.contract.site import FloorPlan, Site, load_site  # noqa: E402
from visrssi.dataset.contract import flag_columns, gateway_names, rssi_columns  # noqa: E402
from visrssi.dataset.io import read_json  # noqa: E402

MAP_CELL_M = 0.5  # fine enough to show walls' shadows, coarse enough to fill from a short walk


def _grid(x: np.ndarray, y: np.ndarray, cell_m: float) -> tuple[np.ndarray, np.ndarray]:
    x_edges = np.arange(np.floor(x.min()), np.ceil(x.max()) + cell_m, cell_m)
    y_edges = np.arange(np.floor(y.min()), np.ceil(y.max()) + cell_m, cell_m)
    return x_edges, y_edges


def save_figure(fig, path: Path | str) -> None:
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    # No timestamps in the file, so the same data gives the same bytes.
    fig.savefig(path, dpi=110, metadata={"Software": None})
    plt.close(fig)


def frame_site(ax, site: Site, points: list[tuple[float, float]]) -> None:
    """Equal-aspect axes around the floor plan, the gateways and `points` (the data's extent)."""
    corners = list(points) + [g.position[:2] for g in site.gateways if g.position is not None]
    corners += plan_points(site.floor_plan)
    (x_lo, y_lo), (x_hi, y_hi) = np.min(corners, axis=0) - 0.3, np.max(corners, axis=0) + 0.3
    ax.set_xlim(x_lo, x_hi)
    ax.set_ylim(y_lo, y_hi)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal")


def _site_edges(site: Site, x: np.ndarray, y: np.ndarray, cell_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Bin edges covering the floor plan and every label, so a histogram shows the whole site."""
    points = np.array(plan_points(site.floor_plan) + list(zip(x, y)), float)
    return _grid(points[:, 0], points[:, 1], cell_m)


def split_histograms(tables: Mapping[str, pd.DataFrame], report: dict, site: Site, path: Path | str) -> None:
    """One 2-D label histogram per split on the floor plan, on one colour scale (share of the split's
    rows per square metre, so splits of different sizes compare), titled with rows and the pair
    coefficients."""
    everything = pd.concat(tables.values())
    x_edges, y_edges = _site_edges(site, everything["x"].to_numpy(), everything["y"].to_numpy(), report["bin_m"])
    densities = {name: np.histogram2d(t["x"], t["y"], bins=[x_edges, y_edges], density=True)[0]
                 for name, t in tables.items()}
    vmax = max(float(d.max()) for d in densities.values()) or 1.0
    fig, axes = plt.subplots(1, len(tables), figsize=(5.2 * len(tables), 3.9), constrained_layout=True,
                             squeeze=False)
    for ax, (name, density) in zip(axes.ravel(), densities.items()):
        mesh = ax.pcolormesh(x_edges, y_edges, np.ma.masked_equal(density, 0).T, cmap="viridis", vmin=0, vmax=vmax)
        draw_floor_plan(ax, site.floor_plan)
        frame_site(ax, site, [(x_edges[0], y_edges[0]), (x_edges[-1], y_edges[-1])])
        ax.set_title(f"{name}: {len(tables[name])} rows ({report['achieved'][name]:.1%})")
    fig.colorbar(mesh, ax=axes.ravel().tolist(), shrink=0.8, label="share of the split's rows per m²")
    pairs = ", ".join(f"{pair} {v['coefficient']:.3f}" for pair, v in report["bhattacharyya"].items())
    fig.suptitle(f"{report['method']} split; Bhattacharyya coefficient {pairs}")
    save_figure(fig, path)


def draw_floor_plan(ax, plan: FloorPlan | None) -> None:
    """Walls as lines and obstacles as outlines, in grey under whatever the axes show."""
    if plan is None:
        return
    for wall in plan.walls:
        xs, ys = zip(*wall)
        ax.plot(xs, ys, color="0.5", linewidth=0.8)
    for x0, y0, x1, y1 in plan.obstacles:
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, edgecolor="0.5", linewidth=0.8))


def plan_points(plan: FloorPlan | None) -> list[tuple[float, float]]:
    """Every corner of the floor plan, to frame the axes around it."""
    if plan is None:
        return []
    return [p for wall in plan.walls for p in wall] + [c for x0, y0, x1, y1 in plan.obstacles
                                                       for c in ((x0, y0), (x1, y1))]


def rssi_maps(tables: Mapping[str, pd.DataFrame], site: Site, path: Path | str) -> None:
    """Per gateway, the mean measured RSSI (filled cells left out) on a grid over the floor plan."""
    everything = pd.concat(tables.values(), ignore_index=True)
    gateways = gateway_names(everything)
    x, y = everything["x"].to_numpy(), everything["y"].to_numpy()
    x_edges, y_edges = _grid(x, y, MAP_CELL_M)
    measured = ~everything[flag_columns(rssi_columns(gateways))].to_numpy(dtype=bool)
    rssi = everything[rssi_columns(gateways)].to_numpy(dtype=np.float64)
    cols = min(len(gateways), 3)
    rows = -(-len(gateways) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(5 * cols, 3.6 * rows), constrained_layout=True,
                             squeeze=False)
    means = []
    for i in range(len(gateways)):
        keep = measured[:, i]
        total, _, _ = np.histogram2d(x[keep], y[keep], bins=[x_edges, y_edges], weights=rssi[keep, i])
        count, _, _ = np.histogram2d(x[keep], y[keep], bins=[x_edges, y_edges])
        with np.errstate(invalid="ignore"):
            means.append(total / count)
    finite = np.concatenate([m[np.isfinite(m)] for m in means])
    low, high = (np.percentile(finite, [2, 98]) if len(finite) else (-100, -40))
    positions = {g.name: g.position for g in site.gateways}
    for ax, name, mean in zip(axes.ravel(), gateways, means):
        mesh = ax.pcolormesh(x_edges, y_edges, mean.T, cmap="magma", vmin=low, vmax=high)
        draw_floor_plan(ax, site.floor_plan)
        if positions.get(name) is not None:
            gx, gy, _ = positions[name]
            ax.plot(gx, gy, marker="^", markersize=10, color="cyan", markeredgecolor="black")
        frame_site(ax, site, [(x_edges[0], y_edges[0]), (x_edges[-1], y_edges[-1])])
        ax.set_title(f"{name}: mean RSSI")
        fig.colorbar(mesh, ax=ax, shrink=0.8, label="dBm")
    for ax in axes.ravel()[len(gateways):]:
        ax.set_visible(False)
    save_figure(fig, path)


def main(inputs: Mapping[str, str], report: str, site: str, histograms: str, rssi_maps_png: str) -> None:
    tables = {name: pd.read_parquet(path) for name, path in inputs.items()}
    the_site = load_site(site)
    split_histograms(tables, read_json(report), the_site, histograms)
    rssi_maps(tables, the_site, rssi_maps_png)
