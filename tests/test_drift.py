"""Drift between sessions on hand-made window tables: the statistics and the flag rule."""

import numpy as np
import pandas as pd
import pytest

from visrssi.dataset import drift

from conftest import defaults

GATEWAYS = ("gw1", "gw2", "gw3", "gw4", "gw5")


def session(name, rng, change=None, offsets=None, n=900):
    """A walk over a 10 x 6 m floor; each gateway's map is smooth in space, each window adds 4-dB
    noise; `change(gateway, x, y)` adds dB, `offsets` a per-gateway calibration offset."""
    x, y = rng.uniform(0, 10, n), rng.uniform(0, 6, n)
    table = pd.DataFrame({"session": name, "beacon": rng.choice(["b1", "b2"], n), "t": np.arange(n),
                          "segment": 0, "x": x, "y": y})
    for k, g in enumerate(GATEWAYS):
        base = -60 - 3 * np.hypot(x - 2 * k, y - 3) + 2 * np.sin(x + k)
        value = base + rng.normal(0, 4, n) + (offsets or {}).get(g, 0.0)
        if change is not None:
            value = value + change(g, x, y)
        table[f"rssi_{g}"] = value.astype(np.float32)
        table[f"filled_rssi_{g}"] = False
    return table


def tilt(gateway, x, y):
    """gw2 moved along the wall: louder on one side, quieter on the other, little change on average."""
    return np.where(x < 5, 6.0, -6.0) if gateway == "gw2" else 0.0


def settings(**section):
    return defaults(drift.DriftSettings, **section)


def flags(tables):
    s = settings()
    table = drift.session_table(tables, drift.pair_table(tables, s), s)
    return table, {(r.session, r.gateway, r.flag) for r in table.itertuples() if r.flag}


def test_a_changed_map_is_flagged_in_its_session_only():
    rng = np.random.default_rng(1)
    tables = {f"s0{k}": session(f"s0{k}", rng, tilt if k == 3 else None) for k in range(1, 5)}
    table, raised = flags(tables)
    assert raised == {("s03", "gw2", "shifted")}
    moved = table.set_index(["session", "gateway"]).loc[("s03", "gw2")]
    unchanged = table.set_index(["session", "gateway"]).drop(("s03", "gw2"))
    assert abs(moved["mean_shift_db"]) < 2.0  # louder on one side, quieter on the other
    assert moved["spread_db"] > unchanged["spread_db"].max() + 2.0


def test_unchanged_sessions_with_gain_offsets_raise_no_flag():
    rng = np.random.default_rng(2)
    tables = {f"s0{k}": session(f"s0{k}", rng, offsets={g: rng.normal(0, 2.0) for g in GATEWAYS})
              for k in range(1, 4)}
    assert flags(tables)[1] == set()


def test_a_gateway_turned_down_in_one_session_is_flagged_by_its_mean_shift():
    rng = np.random.default_rng(6)
    tables = {f"s0{k}": session(f"s0{k}", rng, offsets={"gw3": -10.0} if k == 2 else None) for k in range(1, 5)}
    table, raised = flags(tables)
    assert raised == {("s02", "gw3", "shifted")}
    assert table.set_index(["session", "gateway"]).loc[("s02", "gw3"), "z_mean"] < -3.5


def test_a_silent_gateway_is_flagged_silent():
    rng = np.random.default_rng(3)
    tables = {f"s0{k}": session(f"s0{k}", rng) for k in range(1, 4)}
    tables["s02"]["rssi_gw4"] = np.nan
    assert ("s02", "gw4", "silent") in flags(tables)[1]


def test_the_mean_shift_and_its_error_recover_a_uniform_offset():
    rng = np.random.default_rng(4)
    a, b = session("s01", rng), session("s02", rng, offsets={"gw1": 3.0})
    pairs = drift.pair_table({"s01": a, "s02": b}, settings())
    row = pairs.set_index(["session", "other", "gateway"]).loc[("s02", "s01", "gw1")]
    assert row["mean_shift_db"] == pytest.approx(3.0, abs=3 * row["mean_shift_se_db"])
    assert 0.05 < row["mean_shift_se_db"] < 0.6
    assert row["bhattacharyya_distance"] > 0


def test_windows_farther_apart_than_the_radius_are_not_paired():
    here = pd.DataFrame({"beacon": ["b"], "x": [0.0], "y": [0.0], "rssi": [-60.0]})
    there = pd.DataFrame({"beacon": ["b", "b", "c"], "x": [0.3, 2.0, 0.0], "y": [0.0, 0.0, 0.0],
                          "rssi": [-70.0, -90.0, -50.0]})
    shifts = drift.local_shifts(here, there, radius_m=0.5)
    assert shifts.shift_db.tolist() == [10.0]
    assert shifts.there_db.tolist() == [-70.0]


def test_clustered_error_grows_when_windows_share_a_cluster():
    rng = np.random.default_rng(5)
    values = np.repeat(rng.normal(0, 1, 50), 10)
    iid = drift.clustered_se(values, np.arange(len(values)))
    clustered = drift.clustered_se(values, np.repeat(np.arange(50), 10))
    assert clustered > 2.5 * iid
