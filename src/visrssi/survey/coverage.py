"""Coverage on a grid over the floor plan: labelled windows per cell and split, the cells the robot
never reached, and each test cell's mean model error."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import numpy as np
import pandas as pd

from visrssi.core.settings import StepSettings
from visrssi.contract.site import FloorPlan, Site, load_site

FREE_SAMPLES = 10  # per cell side: the free share of a cell is measured on a 10 x 10 point lattice


@dataclass(frozen=True)
class CoverageSettings(StepSettings):
    section: ClassVar[str] = "coverage"
    cell_m: float
    thin_windows: int


@dataclass(frozen=True)
class Grid:
    """Square cells of `cell_m` from (x0, y0); `free` marks cells at least half clear of obstacles."""

    x0: float
    y0: float
    cell_m: float
    nx: int
    ny: int
    free: np.ndarray  # [nx, ny] bool

    @property
    def x_edges(self) -> np.ndarray:
        return self.x0 + np.arange(self.nx + 1) * self.cell_m

    @property
    def y_edges(self) -> np.ndarray:
        return self.y0 + np.arange(self.ny + 1) * self.cell_m

    def cell_of(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The (i, j) cell of each point, clipped onto the grid."""
        i = np.clip(np.floor((np.asarray(x) - self.x0) / self.cell_m).astype(int), 0, self.nx - 1)
        j = np.clip(np.floor((np.asarray(y) - self.y0) / self.cell_m).astype(int), 0, self.ny - 1)
        return i, j

    @classmethod
    def from_table(cls, coverage: pd.DataFrame, cell_m: float) -> "Grid":
        """The grid a coverage table was counted on."""
        nx, ny = int(coverage["i"].max()) + 1, int(coverage["j"].max()) + 1
        free = np.zeros((nx, ny), bool)
        free[coverage["i"], coverage["j"]] = coverage["free"].astype(bool)
        corner = coverage.loc[(coverage["i"] == 0) & (coverage["j"] == 0)].iloc[0]
        return cls(float(corner["x"]) - cell_m / 2, float(corner["y"]) - cell_m / 2, cell_m, nx, ny, free)

    def centres(self) -> tuple[np.ndarray, np.ndarray]:
        i, j = np.meshgrid(np.arange(self.nx), np.arange(self.ny), indexing="ij")
        return self.x0 + (i + 0.5) * self.cell_m, self.y0 + (j + 0.5) * self.cell_m


def _room_bounds(plan: FloorPlan | None) -> tuple[float, float, float, float] | None:
    if plan is None or not plan.walls:
        return None
    points = np.array([p for wall in plan.walls for p in wall])
    return (*points.min(axis=0), *points.max(axis=0))


def floor_grid(plan: FloorPlan | None, x: np.ndarray, y: np.ndarray, cell_m: float) -> Grid:
    """The grid over the floor plan's walls, or over the labels where the site has no floor plan;
    cells mostly inside an obstacle are not free (the robot cannot stand there)."""
    bounds = _room_bounds(plan)
    if bounds is None:
        bounds = (np.floor(np.min(x)), np.floor(np.min(y)), np.ceil(np.max(x)), np.ceil(np.max(y)))
    x0, y0, x1, y1 = bounds
    nx, ny = max(1, int(np.ceil((x1 - x0) / cell_m - 1e-9))), max(1, int(np.ceil((y1 - y0) / cell_m - 1e-9)))
    free = np.ones((nx, ny), bool)
    if plan is not None and plan.obstacles:
        step = (np.arange(FREE_SAMPLES) + 0.5) / FREE_SAMPLES * cell_m
        px = (x0 + np.arange(nx)[:, None] * cell_m + step[None, :]).ravel()
        py = (y0 + np.arange(ny)[:, None] * cell_m + step[None, :]).ravel()
        gx, gy = np.meshgrid(px, py, indexing="ij")
        boxes = np.array(plan.obstacles)
        blocked = np.zeros(gx.shape, bool)
        for bx0, by0, bx1, by1 in boxes:
            blocked |= (gx > bx0) & (gx < bx1) & (gy > by0) & (gy < by1)
        share = blocked.reshape(nx, FREE_SAMPLES, ny, FREE_SAMPLES).mean(axis=(1, 3))
        free = share <= 0.5
    return Grid(float(x0), float(y0), float(cell_m), nx, ny, free)


def counts(grid: Grid, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Points per cell, [nx, ny]; points without a label are not counted."""
    keep = np.isfinite(x) & np.isfinite(y)
    i, j = grid.cell_of(x[keep], y[keep])
    out = np.zeros((grid.nx, grid.ny), np.int64)
    np.add.at(out, (i, j), 1)
    return out


def coverage_table(grid: Grid, splits: Mapping[str, pd.DataFrame], thin_windows: int) -> pd.DataFrame:
    """One row per cell: its centre, whether it is free floor, the labelled windows of each split
    and in all, and whether the robot never reached it or covered it thinly."""
    cx, cy = grid.centres()
    i, j = np.meshgrid(np.arange(grid.nx), np.arange(grid.ny), indexing="ij")
    table = pd.DataFrame({"i": i.ravel(), "j": j.ravel(), "x": cx.ravel(), "y": cy.ravel(),
                          "free": grid.free.ravel()})
    for name, split in splits.items():
        table[name] = counts(grid, split["x"].to_numpy(float), split["y"].to_numpy(float)).ravel()
    table["windows"] = table[list(splits)].sum(axis=1)
    table["unvisited"] = table["free"] & (table["windows"] == 0)
    table["thin"] = table["free"] & (table["windows"] > 0) & (table["windows"] < thin_windows)
    return table


def cell_errors(grid: Grid, predictions: pd.DataFrame) -> pd.DataFrame:
    """Per test cell (by the label's position): test windows and their mean and median error."""
    i, j = grid.cell_of(predictions["x"].to_numpy(float), predictions["y"].to_numpy(float))
    table = pd.DataFrame({"i": i, "j": j, "error_m": predictions["error_m"].to_numpy(float)})
    summary = table.groupby(["i", "j"])["error_m"].agg(test_windows="size", mean_error_m="mean",
                                                       median_error_m="median").reset_index()
    cx, cy = grid.centres()
    summary.insert(2, "x", cx[summary["i"], summary["j"]])
    summary.insert(3, "y", cy[summary["i"], summary["j"]])
    return summary


def best_model(models_table: pd.DataFrame) -> str:
    """The model with the lowest mean test error (the models table's `key`)."""
    return str(models_table.sort_values(["mean_m", "key"]).iloc[0]["key"])


def grid_for(site: Site, splits: Mapping[str, pd.DataFrame], cell_m: float) -> Grid:
    everything = pd.concat(splits.values(), ignore_index=True)
    return floor_grid(site.floor_plan, everything["x"].to_numpy(float), everything["y"].to_numpy(float), cell_m)


def main(splits: Mapping[str, str], site: str, table: str, figure: str, settings: CoverageSettings) -> None:
    from visrssi.survey import plots

    tables = {name: pd.read_parquet(path, columns=["x", "y"]) for name, path in splits.items()}
    the_site = load_site(site)
    grid = grid_for(the_site, tables, settings.cell_m)
    coverage = coverage_table(grid, tables, settings.thin_windows)
    Path(table).parent.mkdir(parents=True, exist_ok=True)
    coverage.to_csv(table, index=False, float_format="%.4f")
    plots.coverage_figure(grid, coverage, list(tables), the_site, figure)
