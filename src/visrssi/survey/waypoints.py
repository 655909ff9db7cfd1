"""Where to survey next: the free cells ranked by what a visit would add to the dataset.

First the cells the robot never reached (largest holes first: farthest from any visited cell),
then the thinly covered ones (fewest windows first), then the test cells where the best model
fails (largest mean error first). A cell appears once, under its first reason.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import numpy as np
import pandas as pd

from visrssi.models.catalogue import display_name
from visrssi.core.settings import StepSettings
from visrssi.contract.site import load_site
from visrssi.survey.coverage import CoverageSettings, best_model, cell_errors
from visrssi.survey.grid import Grid

REASONS = ("unvisited", "thin", "high_error")


@dataclass(frozen=True)
class SurveySettings(StepSettings):
    section: ClassVar[str] = "survey"
    waypoints: int
    error_quantile: float


def _distance_to_visited(coverage: pd.DataFrame) -> np.ndarray:
    visited = coverage.loc[coverage["windows"] > 0, ["x", "y"]].to_numpy()
    points = coverage[["x", "y"]].to_numpy()
    if len(visited) == 0:
        return np.full(len(points), np.inf)
    return np.sqrt(((points[:, None, :] - visited[None, :, :]) ** 2).sum(axis=2)).min(axis=1)


def rank_waypoints(coverage: pd.DataFrame, errors: pd.DataFrame, settings: SurveySettings) -> pd.DataFrame:
    """The next session's waypoints, best first: rank, floor position (cell centre), reason, and the
    cell's windows and mean test error of the best model (NaN where it has no test window)."""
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
    table = table.sort_values(["priority", "within", "i", "j"]).head(settings.waypoints)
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
    waypoints = rank_waypoints(cells, errors[best], settings)
    Path(waypoints_csv).parent.mkdir(parents=True, exist_ok=True)
    waypoints.to_csv(waypoints_csv, index=False, float_format="%.3f")
    the_site = load_site(site)
    titles = {f"{display_name(name)}{' (best)' if name == best else ''}: mean error per test cell": e
              for name, e in errors.items()}
    plots.cell_error_figure(grid, titles, the_site, error_figure)
    plots.waypoint_figure(grid, cells, waypoints, the_site, waypoint_figure)
