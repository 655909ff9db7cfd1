"""Square cells over the floor plan: which are free floor, which cell a point falls in, and how many
points each holds (coverage, per-cell errors and the waypoints count on it; the figures draw it)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from visrssi.contract.site import FloorPlan

FREE_SAMPLES = 10  # per cell side: the free share of a cell is measured on a 10 x 10 point lattice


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
