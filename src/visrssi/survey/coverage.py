"""Coverage on a grid over the floor plan: labelled windows per cell and split, the cells the robot
never reached, and each test cell's mean model error."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pandas as pd

from visrssi.contract.site import Site, load_site
from visrssi.survey.grid import Grid, counts, floor_grid
from visrssi.survey.settings import CoverageSettings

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
    """The model with the lowest test error over its seeds, the figure the model table leads with
    (the models table's `key`)."""
    return str(models_table.sort_values(["seed_mean_m", "key"]).iloc[0]["key"])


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
