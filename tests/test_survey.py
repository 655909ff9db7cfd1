"""Coverage on the floor-plan grid, per-cell errors and the ranked survey waypoints."""

import numpy as np
import pandas as pd

from visrssi.contract.site import FloorPlan
from visrssi.survey import coverage, waypoints
from visrssi.survey import grid as cells

from visrssi.testing.project import defaults

ROOM = FloorPlan(walls=(((0.0, 0.0), (4.0, 0.0), (4.0, 3.0), (0.0, 3.0), (0.0, 0.0)),),
                 obstacles=((3.0, 2.0, 4.0, 3.0),))  # a cabinet fills the north-east cell


def grid():
    return cells.floor_grid(ROOM, np.array([0.5]), np.array([0.5]), cell_m=1.0)


def test_the_grid_spans_the_room_and_marks_obstacle_cells_not_free():
    g = grid()
    assert (g.nx, g.ny) == (4, 3)
    assert not g.free[3, 2] and g.free.sum() == 11


def test_counts_add_up_to_each_split_and_mark_unvisited_and_thin_cells():
    splits = {"train": pd.DataFrame({"x": [0.5] * 12 + [1.5, np.nan], "y": [0.5] * 12 + [0.5, 1.0]}),
              "test": pd.DataFrame({"x": [0.2, 9.0], "y": [0.2, 0.5]})}  # 9.0 clips onto the east cells
    table = coverage.coverage_table(grid(), splits, thin_windows=10)
    assert table["train"].sum() == 13 and table["test"].sum() == 2
    cell = table.set_index(["i", "j"])
    assert cell.loc[(0, 0), "windows"] == 13 and not cell.loc[(0, 0), "thin"]
    assert cell.loc[(1, 0), "thin"] and cell.loc[(3, 0), "thin"]
    assert cell.loc[(2, 2), "unvisited"] and not cell.loc[(3, 2), "unvisited"]  # the cabinet is not floor
    assert table["unvisited"].sum() == 11 - 3


def test_cell_errors_average_the_test_windows_of_each_cell():
    predictions = pd.DataFrame({"x": [0.5, 0.6, 2.5], "y": [0.5, 0.4, 1.5], "error_m": [1.0, 3.0, 0.5]})
    errors = coverage.cell_errors(grid(), predictions).set_index(["i", "j"])
    assert errors.loc[(0, 0), "mean_error_m"] == 2.0 and errors.loc[(0, 0), "test_windows"] == 2
    assert errors.loc[(2, 1), "mean_error_m"] == 0.5


def test_the_grid_is_rebuilt_from_its_table():
    g = grid()
    table = coverage.coverage_table(g, {"train": pd.DataFrame({"x": [0.5], "y": [0.5]})}, 10)
    again = cells.Grid.from_table(table, 1.0)
    assert (again.x0, again.y0, again.nx, again.ny) == (g.x0, g.y0, g.nx, g.ny)
    assert (again.free == g.free).all()


def test_waypoints_rank_unvisited_then_thin_then_high_error_cells():
    g = grid()
    splits = {"train": pd.DataFrame({"x": [0.5] * 20 + [1.5] * 20 + [2.5] * 3,
                                     "y": [0.5] * 20 + [0.5] * 20 + [0.5] * 3})}
    table = coverage.coverage_table(g, splits, thin_windows=10)
    errors = coverage.cell_errors(g, pd.DataFrame({"x": [0.5, 1.5], "y": [0.5, 0.5], "error_m": [0.2, 4.0]}))
    settings = defaults(waypoints.SurveySettings, waypoints=100, error_quantile=0.5)
    ranked = waypoints.rank_waypoints(table, errors, settings)
    assert ranked["reason"].tolist() == ["unvisited"] * 8 + ["thin", "high_error"]
    assert ranked.iloc[0][["x", "y"]].tolist() == [0.5, 2.5]  # the farthest from any visited cell
    assert ranked.iloc[-1][["x", "y"]].tolist() == [1.5, 0.5]
    assert ranked["rank"].tolist() == list(range(1, 11))
    assert len(waypoints.rank_waypoints(table, errors, defaults(waypoints.SurveySettings, waypoints=3))) == 3


def test_the_best_model_has_the_lowest_mean_error_over_its_seeds():
    # the table leads with the mean over seeds; the first seed alone would pick the LSTM
    models = pd.DataFrame({"key": ["knn", "lstm", "mlp"], "mean_m": [2.0, 1.2, 1.8], "seed_mean_m": [2.0, 1.9, 1.7]})
    assert coverage.best_model(models) == "mlp"


def test_waypoints_stand_clear_of_every_obstacle_and_wall():
    """A desk across the middle of a cell: the waypoint moves off it, keeping the planner's clearance."""
    room = FloorPlan(walls=ROOM.walls, obstacles=((1.4, 1.4, 3.0, 1.6),))
    g = coverage.floor_grid(room, np.array([0.5]), np.array([0.5]), cell_m=1.0)
    table = coverage.coverage_table(g, {"train": pd.DataFrame({"x": [0.5] * 20, "y": [0.5] * 20})}, 10)
    settings = defaults(waypoints.SurveySettings, waypoints=100)
    ranked = waypoints.rank_waypoints(table, coverage.cell_errors(g, pd.DataFrame(
        {"x": [], "y": [], "error_m": []})), settings, room, cell_m=1.0)
    points = ranked[["x", "y"]].to_numpy()
    assert (waypoints.clearance(room, points) >= settings.clearance_m - 1e-9).all()
    assert len(ranked) < table["unvisited"].sum()  # cells with no standing point are not proposed
    centred = waypoints.rank_waypoints(table, coverage.cell_errors(g, pd.DataFrame(
        {"x": [], "y": [], "error_m": []})), settings)
    assert not (waypoints.clearance(room, centred[["x", "y"]].to_numpy()) >= settings.clearance_m).all()  # centres would not
