"""The pretraining's radio fit and twin world of a recorded site (fast unit tests, no workflow build)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from visrssi.contract.site import Beacon, FloorPlan, Gateway, Site
from visrssi.dataset.contract import flag_columns, rssi_columns
from visrssi.pretrain import radio_fit
from visrssi.pretrain.sample import _fading_db, rician_k_db
from visrssi.pretrain.site_world import SiteWorldError, site_world

# A 6 x 4 m flat drawn as one closed outline with a wall stub down to y = 3 at x = 3, and a wall from
# the bottom up to y = 2 below it: a door at y 2-3 between the two rooms.
OUTLINE = ((0.0, 0.0), (6.0, 0.0), (6.0, 4.0), (3.05, 4.0), (3.05, 3.0), (2.95, 3.0), (2.95, 4.0), (0.0, 4.0),
           (0.0, 0.0))
INNER_WALL = ((3.0, 0.0), (3.0, 2.0))
GATEWAYS = (Gateway("AAAAAAAAAA01", "a", (1.0, 1.0, 2.5)), Gateway("AAAAAAAAAA02", "b", (5.0, 3.0, 2.0)))
BEACON_HEIGHT_M = 1.2


def flat(walls=(OUTLINE, INNER_WALL), gateways=GATEWAYS) -> Site:
    return Site("flat", gateways, (Beacon("BBBBBBBBBBBB", "target"),), floor_plan=FloorPlan(walls=walls))


def test_site_world_blocks_walls_and_the_outside_of_the_outline():
    world = site_world(flat(), BEACON_HEIGHT_M, 100.0)
    assert world.width >= 6.0 and world.depth >= 4.0
    free = ~world.inside_any_box(np.array([[1.5, 2.0], [4.5, 2.0], [3.0, 2.5]]))
    assert free.tolist() == [True, True, True]  # both rooms and the door
    assert world.inside_any_box(np.array([[3.0, 1.5], [6.5, 2.0]])).all()  # the wall, and outside the flat
    crossings = world.wall_crossings(np.array([[1.5, 1.5], [1.5, 1.5]]), np.array([[4.5, 1.5], [2.5, 1.5]])).sum(axis=1)
    assert crossings[0] >= 1 and crossings[1] == 0  # through the wall, and within a room


def test_site_world_refuses_a_site_without_floor_plan_or_gateway_positions():
    with pytest.raises(SiteWorldError, match="floor_plan"):
        site_world(Site("flat", GATEWAYS, (), floor_plan=None), BEACON_HEIGHT_M, 100.0)
    with pytest.raises(SiteWorldError, match="no position"):
        site_world(flat(gateways=(Gateway("AAAAAAAAAA01", "a"),)), BEACON_HEIGHT_M, 100.0)


@pytest.mark.filterwarnings("ignore::sklearn.exceptions.ConvergenceWarning")  # white noise: the length runs to its bound
def test_the_fit_recovers_known_path_loss_wall_loss_and_noise():
    """Windows made with a known radio per gateway: the least squares gives back its exponent, 1 m
    power and wall loss, and the process's shadowing and fading together hold the noise's spread."""
    world = site_world(flat(), BEACON_HEIGHT_M, 100.0)
    rng = np.random.default_rng(3)
    xy = rng.uniform([0.3, 0.3], [5.7, 3.7], (600, 2))
    xy = xy[~world.inside_any_box(xy, margin=0.1)]
    truth = {"a": (-48.0, 2.2, 6.0), "b": (-52.0, 1.7, 9.0)}
    table = pd.DataFrame({"x": xy[:, 0], "y": xy[:, 1]})
    for g, (name, params) in enumerate(truth.items()):
        d, walls = radio_fit.geometry(world, g, xy, BEACON_HEIGHT_M)
        column = rssi_columns([name])[0]
        table[column] = radio_fit.path_loss(np.array(params), d, walls) + rng.normal(0.0, 2.0, len(xy))
        table[flag_columns([column])[0]] = False
    # A cell the interpolate step filled is no measurement: a wild value there must not count.
    table.loc[:9, "rssi_a"], table.loc[:9, "filled_rssi_a"] = 0.0, True
    fits, radio_map = radio_fit.fit(table, world, BEACON_HEIGHT_M, gp_samples=150, seed=0)
    for fitted, (p1m, exponent, wall_loss) in zip(fits, truth.values()):
        assert fitted.rssi_1m_dbm == pytest.approx(p1m, abs=1.0)
        assert fitted.path_loss_exponent == pytest.approx(exponent, abs=0.15)
        assert fitted.wall_loss_db == pytest.approx(wall_loss, abs=1.0)
        assert np.hypot(fitted.fading_sd_db, fitted.shadowing_sd_db) == pytest.approx(2.0, abs=0.3)
        assert fitted.path_loss_residual_sd_db == pytest.approx(2.0, abs=0.2)
    assert fits[0].windows == len(xy) - 10
    assert set(radio_map["gateway"]) == {"a", "b"} and radio_map["shadow_db"].abs().max() < 2.0


def test_rician_k_gives_the_fitted_fading_spread():
    normals = np.random.default_rng(1).standard_normal((2, 100_000))
    for spread in (1.5, 3.0, 5.0):
        k_db, mean_db = rician_k_db(spread)
        assert _fading_db(k_db, normals).std() == pytest.approx(spread, abs=0.05)
        assert _fading_db(k_db, normals).mean() == pytest.approx(mean_db, abs=0.05)
    assert rician_k_db(20.0)[0] == -30.0  # beyond Rayleigh: the twin's bound
