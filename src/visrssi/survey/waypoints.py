"""Where to survey next: the free cells ranked by what a visit would add to the dataset.

First the cells the robot never reached (largest holes first: farthest from any visited cell),
then the thinly covered ones (fewest windows first), then the test cells where the best model
fails (largest mean error first). A cell appears once, under its first reason.

A waypoint is a place the robot can stand: the point of its cell nearest the cell's centre that
keeps the path planner's clearance (the robot's radius plus the planner's margin, twin.robot) from
every wall and obstacle of the floor plan. A cell with no such point is not proposed.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from visrssi.models.catalogue import display_name
from visrssi.contract.site import FloorPlan, load_site
from visrssi.survey.coverage import best_model, cell_errors
from visrssi.survey.settings import CoverageSettings
from visrssi.survey.grid import Grid
from visrssi.survey.settings import SurveySettings

REASONS = ("unvisited", "thin", "high_error")
LATTICE = 11  # candidate standing points per cell side, odd so that the centre is one


def clearance(plan: FloorPlan, points: np.ndarray) -> np.ndarray:
    """Per point [N, 2]: the distance in metres to the nearest wall segment or obstacle box (0 inside one)."""
    px, py = points[:, 0], points[:, 1]
    nearest = np.full(len(points), np.inf)
    for x0, y0, x1, y1 in plan.obstacles:
        dx, dy = np.maximum(np.maximum(x0 - px, px - x1), 0), np.maximum(np.maximum(y0 - py, py - y1), 0)
        nearest = np.minimum(nearest, np.hypot(dx, dy))
    for wall in plan.walls:
        for (ax, ay), (bx, by) in zip(wall[:-1], wall[1:]):
            length2 = (bx - ax) ** 2 + (by - ay) ** 2
            s = np.clip(((px - ax) * (bx - ax) + (py - ay) * (by - ay)) / length2, 0, 1) if length2 else 0.0
            nearest = np.minimum(nearest, np.hypot(px - ax - s * (bx - ax), py - ay - s * (by - ay)))
    return nearest


def standing_points(table: pd.DataFrame, plan: FloorPlan | None, cell_m: float, clearance_m: float) -> pd.DataFrame:
    """`table`'s cells (centres x, y) moved to the point nearest the centre that keeps `clearance_m`
    from the floor plan; cells without one are left out."""
    if plan is None or table.empty:
        return table
    offsets = np.linspace(-0.5, 0.5, LATTICE) * cell_m
    ox, oy = (o.ravel() for o in np.meshgrid(offsets, offsets, indexing="ij"))
    order = np.argsort(np.hypot(ox, oy), kind="stable")  # nearest the centre first
    ox, oy = ox[order], oy[order]
    centres = table[["x", "y"]].to_numpy(float)
    points = np.stack([centres[:, None, 0] + ox, centres[:, None, 1] + oy], axis=-1)
    ok = (clearance(plan, points.reshape(-1, 2)) >= clearance_m).reshape(len(table), -1)
    first = ok.argmax(axis=1)
    keep = ok.any(axis=1)
    chosen = points[np.arange(len(table)), first]
    return table.assign(x=chosen[:, 0], y=chosen[:, 1])[keep]


def _distance_to_visited(coverage: pd.DataFrame) -> np.ndarray:
    visited = coverage.loc[coverage["windows"] > 0, ["x", "y"]].to_numpy()
    points = coverage[["x", "y"]].to_numpy()
    if len(visited) == 0:
        return np.full(len(points), np.inf)
    return np.sqrt(((points[:, None, :] - visited[None, :, :]) ** 2).sum(axis=2)).min(axis=1)


def rank_waypoints(coverage: pd.DataFrame, errors: pd.DataFrame, settings: SurveySettings,
                   plan: FloorPlan | None = None, cell_m: float = 1.0) -> pd.DataFrame:
    """The next session's waypoints, best first: rank, floor position (where the robot can stand in
    the cell, see the module docstring), reason, and the cell's windows and mean test error of the
    best model (NaN where it has no test window)."""
    table = coverage.merge(errors[["i", "j", "mean_error_m"]], on=["i", "j"], how="left")
    table["distance_to_visited_m"] = _distance_to_visited(table)
    limit = errors["mean_error_m"].quantile(settings.error_quantile) if len(errors) else np.inf
    high = table["free"] & (table["mean_error_m"] > limit)
    table["reason"] = np.select([table["unvisited"], table["thin"], high], REASONS, default="")
    table = table[table["reason"] != ""].copy()
    table["priority"] = table["reason"].map({r: k for k, r in enumerate(REASONS)})
    # within a reason: the biggest hole, the thinnest cover, the largest error come first
    table["within"] = np.select(
        [table["reason"] == "unvisited", table["reason"] == "thin"],
        [-table["distance_to_visited_m"], table["windows"].astype(float)], default=-table["mean_error_m"])
    table = table.sort_values(["priority", "within", "i", "j"])
    table = standing_points(table, plan, cell_m, settings.clearance_m).head(settings.waypoints)
    table.insert(0, "rank", np.arange(1, len(table) + 1))
    return table[["rank", "x", "y", "reason", "windows", "mean_error_m", "distance_to_visited_m"]]


def main(coverage: str, site: str, models: str, predictions: Sequence[str], errors_csv: str,
         waypoints_csv: str, error_figure: str, waypoint_figure: str, coverage_settings: CoverageSettings,
         settings: SurveySettings) -> None:
    """Per-cell test errors of the best model and KNN (each model's results/models/<name>/predictions.parquet),
    the ranked waypoints, and their figures."""
    from visrssi.survey import plots

    cells = pd.read_csv(coverage)
    grid = Grid.from_table(cells, coverage_settings.cell_m)
    best = best_model(pd.read_csv(models))
    by_model = {Path(path).parent.name: path for path in predictions}
    shown = list(dict.fromkeys([best, *(["knn"] if "knn" in by_model else [])]))
    errors = {name: cell_errors(grid, pd.read_parquet(by_model[name])) for name in shown}
    pd.concat([e.assign(model=name) for name, e in errors.items()], ignore_index=True).to_csv(
        errors_csv, index=False, float_format="%.4f")
    the_site = load_site(site)
    waypoints = rank_waypoints(cells, errors[best], settings, the_site.floor_plan, coverage_settings.cell_m)
    Path(waypoints_csv).parent.mkdir(parents=True, exist_ok=True)
    waypoints.to_csv(waypoints_csv, index=False, float_format="%.3f")
    titles = {f"{display_name(name)}{' (best)' if name == best else ''}: mean error per test cell": e
              for name, e in errors.items()}
    plots.cell_error_figure(grid, titles, the_site, error_figure)
    plots.waypoint_figure(grid, cells, waypoints, the_site, waypoint_figure)
