"""Drift between sessions on hand-made window tables: the statistics, the tests and the flags."""

import numpy as np
import pandas as pd
import pytest

from visrssi.dataset import drift

from visrssi.testing.project import defaults

GATEWAYS = ("gw1", "gw2", "gw3", "gw4", "gw5")


def session(name, rng, change=None, offsets=None, n=900, sweeps=0):
    """A walk over a 10 x 6 m floor, at random places or sweeping x from 0 to 10 `sweeps` times (so
    that where it is and when go together); each gateway's map is smooth in space, each window adds
    4-dB noise; `change(gateway, x, y)` adds dB, `offsets` a per-gateway gain offset."""
    x = 10 * ((np.arange(n) * sweeps / n) % 1.0) if sweeps else rng.uniform(0, 10, n)
    y = rng.uniform(0, 6, n)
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
    return np.where(x < 5, 3.0, -3.0) if gateway == "gw2" else 0.0


def flags(tables, **section):
    table, noise = drift.session_table(tables, defaults(drift.DriftSettings, **section))
    return table, {(r.session, r.gateway, r.flag) for r in table.itertuples() if r.flag}


def test_a_changed_shape_is_flagged_in_its_session_only():
    rng = np.random.default_rng(1)
    tables = {f"s0{k}": session(f"s0{k}", rng, tilt if k == 3 else None) for k in range(1, 5)}
    table, raised = flags(tables)
    assert raised == {("s03", "gw2", "shape")}
    moved = table.set_index(["session", "gateway"]).loc[("s03", "gw2")]
    assert abs(moved["mean_shift_db"]) < 1.0 and moved["shape_p"] < 1e-6


def test_unchanged_sessions_with_gain_offsets_raise_no_flag():
    rng = np.random.default_rng(2)
    tables = {f"s0{k}": session(f"s0{k}", rng, offsets={g: rng.normal(0, 2.0) for g in GATEWAYS})
              for k in range(1, 4)}
    table, raised = flags(tables)
    assert raised == set() and (table["dof"] > 0).all()


def test_offsets_of_sessions_that_walked_different_halves_raise_no_shape_flag():
    """s03 heard gw1 5 dB louder and walked mostly the left half, s04 5 dB quieter and mostly the
    right: pooled as they are, the others' cell means step by 10 dB at x = 5, a change of shape to
    the sessions tested against them."""
    rng = np.random.default_rng(7)
    tables = {f"s0{k}": session(f"s0{k}", rng) for k in (1, 2)}
    for name, offset, left in (("s03", 5.0, 0.9), ("s04", -5.0, 0.1)):
        walk = session(name, rng, offsets={"gw1": offset}, n=1800)
        on_left = walk["x"] < 5
        keep = np.where(on_left, rng.random(len(walk)) < left, rng.random(len(walk)) < 1 - left)
        tables[name] = walk[keep].reset_index(drop=True)
    levels = drift.session_levels({s: drift.heard(t, "gw1", 1.0) for s, t in tables.items()}, degree=0)
    assert levels["s03"][0] - levels["s04"][0] == pytest.approx(10.0, abs=0.5)
    assert {(s, g) for s, g, flag in flags(tables)[1] if "shape" in flag} == set()


def test_a_session_whose_gain_drifts_while_it_sweeps_is_not_flagged_but_a_move_still_is():
    """s03's gain rises 12 dB over its two sweeps: each cell's mean then holds the drift at the times
    the sweeps passed it, a tilt along x, which its revisits tell apart from a change of place."""
    rng = np.random.default_rng(8)
    tables = {f"s0{k}": session(f"s0{k}", rng) for k in (1, 2, 4)}
    rising = session("s03", rng, n=1800, sweeps=2)
    for g in GATEWAYS:
        rising[f"rssi_{g}"] += np.linspace(-6.0, 6.0, len(rising)).astype(np.float32)
    assert flags({**tables, "s03": rising}, trend_degree=1)[1] == set()
    assert any(s == "s03" for s, _, _ in flags({**tables, "s03": rising}, trend_degree=0)[1])
    moved = session("s03", rng, n=1800, sweeps=2, change=tilt)
    assert {(s, g) for s, g, _ in flags({**tables, "s03": moved}, trend_degree=1)[1]} == {("s03", "gw2")}


def test_a_gateway_turned_down_in_one_session_is_flagged_by_its_offset():
    rng = np.random.default_rng(6)
    tables = {f"s0{k}": session(f"s0{k}", rng, offsets={"gw3": -10.0} if k == 2 else None) for k in range(1, 5)}
    table, raised = flags(tables)
    assert raised == {("s02", "gw3", "offset")}
    assert table.set_index(["session", "gateway"]).loc[("s02", "gw3"), "mean_shift_db"] == pytest.approx(-10, abs=1)


def test_a_silent_gateway_is_flagged_silent():
    rng = np.random.default_rng(3)
    tables = {f"s0{k}": session(f"s0{k}", rng) for k in range(1, 4)}
    tables["s02"]["rssi_gw4"] = np.nan
    assert ("s02", "gw4", "silent") in flags(tables)[1]


def test_the_mean_shift_and_its_error_recover_a_uniform_offset():
    rng = np.random.default_rng(4)
    cell_m = 1.0
    a, b = (drift.heard(session(s, rng, offsets=o), "gw1", cell_m) for s, o in (("s01", None), ("s02", {"gw1": 3.0})))
    result = drift.compare(b, a, min_cells=10)
    assert result["mean_shift_db"] == pytest.approx(3.0, abs=3 * result["mean_shift_se_db"])
    assert 0.1 < result["mean_shift_se_db"] < 0.5
    assert result["dof"] == result["cells"] - 1 and 0.5 < result["chi2"] / result["dof"] < 1.6
    assert result["bhattacharyya_distance"] > 0


def test_only_cells_both_sessions_visited_are_compared():
    here = pd.DataFrame({"rssi": [-60.0, -62.0, -70.0, -71.0], "cell": [1, 1, 2, 2]})
    there = pd.DataFrame({"rssi": [-65.0, -67.0, -80.0, -82.0], "cell": [1, 1, 3, 3]})
    result = drift.compare(here, there, min_cells=1)
    assert result["cells"] == 1 and result["mean_shift_db"] == 5.0 and result["dof"] == 0
    assert drift.compare(here, there, min_cells=2)["dof"] == 0  # too few shared cells: untested


def test_a_gateway_off_for_a_whole_session_is_the_only_one_silent():
    """Without gw4 no window of s02 is complete, so its filled table is empty; its windows still
    show the other gateways heard."""
    rng = np.random.default_rng(5)
    windows = {f"s0{k}": session(f"s0{k}", rng) for k in range(1, 4)}
    windows["s02"]["rssi_gw4"] = np.nan
    filled = {**windows, "s02": windows["s02"].iloc[:0]}
    table, _ = drift.session_table(filled, defaults(drift.DriftSettings), windows)
    assert {(r.session, r.gateway, r.flag) for r in table.itertuples() if r.flag} == {("s02", "gw4", "silent")}


def test_two_sessions_are_each_others_mirror():
    """With one other session there is no pool to level: both directions compare the sessions as
    measured, so the shifts are opposite, the shape statistics equal and the flags the same."""
    rng = np.random.default_rng(7)
    tables = {s: session(s, rng, tilt if s == "s02" else None, offsets={"gw1": 2.0} if s == "s02" else None,
                         n=300, sweeps=1) for s in ("s01", "s02")}
    table, raised = flags(tables)
    rows = table.set_index(["session", "gateway"])
    for g in GATEWAYS:
        one, two = rows.loc[("s01", g)], rows.loc[("s02", g)]
        assert one["mean_shift_db"] == pytest.approx(-two["mean_shift_db"], abs=1e-5)
        assert one["chi2"] == pytest.approx(two["chi2"], rel=1e-5) and one["dof"] == two["dof"]
    assert {(g, f) for s, g, f in raised if s == "s01"} == {(g, f) for s, g, f in raised if s == "s02"}


def test_a_gain_a_few_spreads_out_among_few_sessions_is_no_offset():
    """Four sessions whose gains scatter by 0.5 dB, and one (s01, gw2) 6 dB out: a spread estimated
    from 15 contrasts is too uncertain to call that a change (a normal tail would)."""
    rng = np.random.default_rng(9)
    gains = {f"s0{k}": {g: float(v) for g, v in zip(GATEWAYS, np.clip(rng.normal(0, 0.5, 5), -0.75, 0.75))}
             for k in range(1, 5)}
    gains["s01"]["gw2"] = 6.0
    table, raised = flags({s: session(s, rng, offsets=o) for s, o in gains.items()})
    assert raised == set()
    shifts = table.set_index(["session", "gateway"])
    assert shifts.loc[("s01", "gw2"), "offset_p"] < 0.05  # seen, but not beyond the family-wise level
