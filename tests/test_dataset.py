"""The dataset chain on small hand-made frames: windows, interpolation, splits, normalisation."""

import json
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest

from visrssi.contract.site import Beacon, Gateway, Site, site_from_json
from visrssi.dataset import export, normalize, publish, split
from visrssi.dataset.contract import GUARD, PARTS, SPLITS
from visrssi.dataset.interpolate import fill_session
from visrssi.dataset.io import write_json, write_table
from visrssi.dataset.settings import InterpolateSettings, SplitSettings, WindowSettings
from visrssi.dataset.split import SplitError, assign_splits
from visrssi.dataset.window import window_session
from visrssi.testing.project import defaults

S = 1_000_000_000  # one second in ns
T0 = 1_796_122_800 * S  # 2026-12-01T10:00:00Z, a whole second
GATEWAYS = ("gw1", "gw2")
SITE = Site(name="test", gateways=tuple(Gateway(mac=f"AC233FC0000{i}", name=n) for i, n in enumerate(GATEWAYS)),
            beacons=(Beacon(mac="AC233FA00001", role="target"), Beacon(mac="AC233FA00002", role="static")))
GW1, GW2 = (g.mac for g in SITE.gateways)
TARGET, STATIC = (b.mac for b in SITE.beacons)


def readings(rows):
    """rows: (seq, gateway, beacon, t_ns, rssi, received_at_ns) tuples."""
    frame = pd.DataFrame(rows, columns=["seq", "gateway", "beacon", "t", "rssi", "received_at"])
    return frame.assign(session="s01", image=None).astype({"rssi": "int16", "t": "int64",
                                                           "received_at": "int64"})


def poses(times_s, x, y, registered=None):
    n = len(times_s)
    return pd.DataFrame({"image": [f"images/{i:06d}.jpg" for i in range(n)],
                         "t": T0 + (np.asarray(times_s) * S).astype(np.int64), "x": x, "y": y, "z": 1.2,
                         "registered": np.ones(n, bool) if registered is None else registered,
                         "source": "truth"})


def windows_frame(values, x, y, beacons=("b1",), session="s01"):
    """A windows table with 1-s windows; `values` maps a gateway to one array per beacon."""
    n = len(x)
    frame = pd.DataFrame({"session": session, "beacon": np.repeat(beacons, n),
                          "t": np.tile(T0 + np.arange(n) * S + S // 2, len(beacons))})
    for gw in GATEWAYS:
        frame[f"rssi_{gw}"] = np.concatenate(values[gw]).astype(np.float32)
    for gw in GATEWAYS:
        frame[f"count_{gw}"] = np.where(np.isnan(frame[f"rssi_{gw}"]), 0, 1).astype(np.int32)
    frame["x"] = np.tile(np.asarray(x, float), len(beacons))
    frame["y"] = np.tile(np.asarray(y, float), len(beacons))
    return frame


def walk_dataset(sessions=2, seconds=600, beacons=("b1", "b2"), drifting=False, seed=0):
    """Filled tables of robots walking a 10 x 6 m floor, ready to split."""
    rng = np.random.default_rng(seed)
    tables = []
    for k in range(sessions):
        s = np.arange(seconds)
        if drifting:  # the walk drifts from the left of the floor to the right over all sessions
            x = 1 + 8 * (k * seconds + s) / (sessions * seconds) + 0.7 * np.sin(s / 5)
        else:
            x = 5 + 4.5 * np.sin(s / 37 + k)
        y = 3 + 2.5 * np.cos(s / 23 + 2 * k)
        values = {gw: [rng.normal(-70, 5, seconds) for _ in beacons] for gw in GATEWAYS}
        frame = windows_frame(values, x, y, beacons, session=f"s{k + 1:02d}")
        frame["t"] += k * 10_000 * S
        tables.append(fill_session(frame, defaults(InterpolateSettings)).table)
    return pd.concat(tables, ignore_index=True)


# --- window ---------------------------------------------------------------------------------

def test_aggregations_match_a_hand_computed_example():
    # Window [T0, T0+1s): gw1 hears the target at -60, -70, -62 (in that time order), gw2 at -80.
    # Window [T0+1s, T0+2s): only gw1, once at -75. The static beacon must be ignored.
    rows = [(1, GW1, TARGET, T0 + 100_000_000, -60, T0 + S), (1, GW1, TARGET, T0 + 400_000_000, -70, T0 + S),
            (1, GW1, TARGET, T0 + 900_000_000, -62, T0 + S), (1, GW1, STATIC, T0 + 950_000_000, -30, T0 + S),
            (2, GW2, TARGET, T0 + 500_000_000, -80, T0 + S), (3, GW1, TARGET, T0 + 1_200_000_000, -75, T0 + 2 * S)]
    walk = poses([0, 2], [0.0, 4.0], [1.0, 1.0])
    expected = {"mean": -64.0, "median": -62.0, "max": -60.0, "last": -62.0}
    for agg, value in expected.items():
        table = window_session(readings(rows), walk, SITE, "s01", defaults(WindowSettings, agg=agg, clock="gateway"))
        assert table["beacon"].tolist() == [TARGET, TARGET]
        assert table["rssi_gw1"].tolist() == [value, -75.0], agg
        assert table["rssi_gw2"].iloc[0] == -80.0 and np.isnan(table["rssi_gw2"].iloc[1])
        assert table["count_gw1"].tolist() == [3, 1] and table["count_gw2"].tolist() == [1, 0]
        # Labels at the window centres (0.5 s, 1.5 s), linear between the images at 0 s and 2 s.
        np.testing.assert_allclose(table["x"], [1.0, 3.0])
        assert table["t"].tolist() == [T0 + S // 2, T0 + 3 * S // 2]


def test_readings_move_to_the_collector_clock():
    # gw2's clock runs 3 s ahead: its readings carry t = true time + 3 s, received 0.1 s after.
    rows = [(seq, GW1, TARGET, T0 + k * S + 500_000_000, -60, T0 + k * S + 600_000_000)
            for seq, k in enumerate(range(5))]
    rows += [(10 + k, GW2, TARGET, T0 + (k + 3) * S + 500_000_000, -70, T0 + k * S + 600_000_000)
             for k in range(5)]
    walk = poses(np.arange(6), np.arange(6.0), np.zeros(6))
    corrected = window_session(readings(rows), walk, SITE, "s01", defaults(WindowSettings, clock="collector"))
    heard_together = corrected.dropna(subset=["rssi_gw1", "rssi_gw2"])
    assert len(heard_together) == 5  # both gateways now hear the beacon in the same windows
    raw = window_session(readings(rows), walk, SITE, "s01", defaults(WindowSettings, clock="gateway"))
    assert len(raw.dropna(subset=["rssi_gw1", "rssi_gw2"])) == 2  # only the 2 overlapping seconds


def test_unregistered_images_leave_labels_for_the_interpolate_step():
    rows = [(k, GW1, TARGET, T0 + k * S + 500_000_000, -60, T0 + (k + 1) * S) for k in range(6)]
    rows += [(10 + k, GW2, TARGET, T0 + k * S + 500_000_000, -65, T0 + (k + 1) * S) for k in range(6)]
    walk = poses(np.arange(7), np.arange(7.0), np.zeros(7), registered=np.array([1, 1, 0, 1, 1, 1, 1], bool))
    table = window_session(readings(rows), walk, SITE, "s01", defaults(WindowSettings, clock="gateway"))
    assert np.isnan(table["x"].to_numpy()[[1, 2]]).all()  # windows next to the unregistered image
    filled = fill_session(table, defaults(InterpolateSettings)).table
    np.testing.assert_allclose(filled["x"], np.arange(6) + 0.5)
    assert filled["filled_x"].tolist() == [False, True, True, False, False, False]


# --- interpolate ----------------------------------------------------------------------------

def test_interpolation_never_changes_a_measured_cell_and_respects_the_max_gap():
    rng = np.random.default_rng(3)
    n = 40
    gw1 = rng.normal(-70, 6, n)
    gw1[[0, 1]] = np.nan  # leading: nothing to interpolate from, no extrapolation
    gw1[5:8] = np.nan  # 3 missing: measured neighbours 4 s apart, bridged
    gw1[12:24] = np.nan  # 12 missing: neighbours 13 s apart, longer than max_gap_s = 10
    gw1[-1] = np.nan  # trailing
    gw2 = rng.normal(-80, 6, n)
    other = gw1.copy()  # a second beacon, so a gap at the series boundary cannot borrow across
    other[:3] = np.nan
    x = np.linspace(0, 10, n)
    x[30:32] = np.nan
    frame = windows_frame({"gw1": [gw1, other], "gw2": [gw2, gw2]}, x, x / 2, beacons=("b1", "b2"))
    result = fill_session(frame, InterpolateSettings(max_gap_s=10))
    filled = result.table
    # Measured cells come through bit for bit; every flag marks a cell that was NaN.
    merged = frame.merge(filled, on=["session", "beacon", "t"], suffixes=("", "_out"))
    for col in ["rssi_gw1", "rssi_gw2", "x", "y"]:
        measured = ~np.isnan(merged[col].to_numpy())
        np.testing.assert_array_equal(merged[col].to_numpy()[measured], merged[f"{col}_out"].to_numpy()[measured])
        assert not merged[f"filled_{col}"].to_numpy()[measured].any()
    b1 = filled[filled["beacon"] == "b1"]
    b1 = b1.set_index((b1["t"] - T0) // S)
    assert b1.index[b1["filled_rssi_gw1"]].tolist() == [5, 6, 7]
    # Linear in time: the 3 cells sit at 1/4, 2/4, 3/4 between the values at 4 s and 8 s.
    expected = gw1[4] + (gw1[8] - gw1[4]) * np.array([0.25, 0.5, 0.75])
    np.testing.assert_allclose(b1.loc[[5, 6, 7], "rssi_gw1"], expected, rtol=1e-6)
    # The long gap, the ends and the label gap's rows follow their rules: dropped or filled.
    assert not set(range(12, 24)) & set(b1.index)
    assert 0 not in b1.index and 1 not in b1.index and n - 1 not in b1.index
    assert b1.loc[[30, 31], "filled_x"].all()
    assert result.report["dropped"] == {"no_label": 0, "no_rssi": (2 + 12 + 1) + (3 + 12 + 1)}
    b2 = filled[filled["beacon"] == "b2"]
    assert ((b2["t"] - T0) // S).min() == 3  # b2's leading gap is not filled from b1's values
    # A dropped run ends a segment: b1 has segments 2-11 and 24-38.
    assert b1.groupby("segment").size().tolist() == [10, 15]


def test_zero_max_gap_fills_nothing():
    gw1 = np.array([-60, np.nan, -62, -63.0])
    frame = windows_frame({"gw1": [gw1], "gw2": [gw1 - 5]}, [0, 1, 2, 3], [0, 0, 0, 0])
    filled = fill_session(frame, InterpolateSettings(max_gap_s=0)).table
    assert len(filled) == 3 and not filled["filled_rssi_gw1"].any()


# --- split ----------------------------------------------------------------------------------

@pytest.mark.parametrize("method", ["sequential", "bhattacharyya"])
def test_no_window_straddles_a_split(method):
    table = walk_dataset()
    table = table[~(((table["t"] - T0) // S) % 97 == 50)]  # gaps the segments must respect
    table = resegment(table)
    result = assign_splits(table, defaults(SplitSettings, method=method, block_s=30))
    rows = pd.concat([t.assign(split=name) for name, t in result.tables.items()], ignore_index=True)
    assert len(rows) == len(table)
    per_segment = rows.groupby("segment").agg(splits=("split", "nunique"), sessions=("session", "nunique"),
                                              beacons=("beacon", "nunique"))
    assert (per_segment == 1).all().all()
    # Inside a segment rows are consecutive windows, so a 20-row sequence window is 20 s of one split.
    ordered = rows.sort_values(["segment", "t"])
    step = ordered.groupby("segment")["t"].diff().dropna()
    assert (step == S).all()
    length = 20
    segment = ordered["segment"].to_numpy()
    split = ordered["split"].to_numpy()
    ends = np.flatnonzero(np.r_[np.zeros(length - 1, bool), segment[length - 1:] == segment[:len(segment) - length + 1]])
    history = ends[:, None] - np.arange(length)[None, :]
    assert len(ends) > 0
    assert (split[history] == split[ends][:, None]).all()
    assert rows["segment"].nunique() > 3 and result.report["segments"]["val"] >= 1


def resegment(table):
    """Re-derive the per-session gap-free segments after rows were removed."""
    table = table.sort_values(["session", "beacon", "t"]).reset_index(drop=True)
    new = (table["t"].diff() != S) | (table["beacon"] != table["beacon"].shift()) | (
        table["session"] != table["session"].shift())
    return table.assign(segment=np.cumsum(new.to_numpy()) - 1)


def dealt(report):
    """The shares the splits were dealt: the guard's rows were dealt to train."""
    shares = report["achieved"]
    return [shares["train"] + shares[GUARD], shares["val"], shares["test"]]


def test_fractions_are_within_tolerance():
    table = walk_dataset(sessions=3, seconds=400)
    for fractions in ([0.7, 0.15, 0.15], [0.6, 0.2, 0.2], [0.5, 0.3, 0.2]):
        balanced = assign_splits(table, defaults(SplitSettings, method="bhattacharyya", fractions=fractions, block_s=20))
        achieved = dealt(balanced.report)
        assert balanced.report["rows"][GUARD] > 0  # the default guard is on
        assert np.all(np.abs(np.subtract(achieved, fractions)) <= 0.02), (fractions, achieved)
        sequential = assign_splits(table, defaults(SplitSettings, method="sequential", fractions=fractions))
        achieved = dealt(sequential.report)
        # Sequential cuts between moments: off by less than one moment's rows (2 beacons).
        assert np.all(np.abs(np.subtract(achieved, fractions)) <= 2 / len(table)), (fractions, achieved)


def test_too_few_blocks_fail_with_the_setting_to_change():
    table = walk_dataset(sessions=1, seconds=100)
    with pytest.raises(SplitError, match="split.block_s"):
        assign_splits(table, defaults(SplitSettings, method="bhattacharyya", block_s=50))


def test_a_long_recording_gets_long_blocks_so_its_sequence_windows_keep_their_history():
    short, long_ = walk_dataset(sessions=2, seconds=150), walk_dataset(sessions=3, seconds=1200)
    settings = defaults(SplitSettings, method="bhattacharyya", block_s=10, blocks=40)
    assert assign_splits(short, settings).report["block_length_s"] == 10  # 298 s / 40 is under block_s
    result = assign_splits(long_, settings)
    assert result.report["block_length_s"] == pytest.approx(3 * 1199 / 40, abs=0.01)
    held = result.tables["test"].sort_values(["segment", "t"])
    history = held.groupby(["segment"]).cumcount()  # rows before each one in its segment
    assert (history >= 19).mean() > 0.6  # most test rows have a 20-s window's history
    with_10_s = assign_splits(long_, replace(settings, blocks=10_000)).tables["test"].sort_values(["segment", "t"])
    assert (with_10_s.groupby(["segment"]).cumcount() >= 19).mean() < 0.1


def test_balanced_split_beats_the_sequential_one_on_a_drifting_walk():
    table = walk_dataset(sessions=2, seconds=600, drifting=True)
    sequential = assign_splits(table, defaults(SplitSettings, method="sequential", block_s=30)).report
    balanced = assign_splits(table, defaults(SplitSettings, method="bhattacharyya", block_s=30, seed=1)).report
    for pair in sequential["bhattacharyya"]:
        assert balanced["bhattacharyya"][pair]["coefficient"] > sequential["bhattacharyya"][pair]["coefficient"]
        assert balanced["bhattacharyya"][pair]["distance"] < sequential["bhattacharyya"][pair]["distance"]
    assert sequential["bhattacharyya"]["val-test"]["coefficient"] < 0.6  # the case really drifts
    # The local search, not just the random deal of blocks, lifts every pair well above it.
    assert min(v["coefficient"] for v in balanced["bhattacharyya"].values()) > 0.7
    again = assign_splits(table, defaults(SplitSettings, method="bhattacharyya", block_s=30, seed=1)).report
    assert again == balanced  # deterministic from the seed


@pytest.mark.parametrize("method", ["sequential", "bhattacharyya"])
def test_the_guard_takes_the_training_rows_near_val_and_test_and_loses_none(method):
    table = walk_dataset(sessions=2, seconds=300)
    settings = defaults(SplitSettings, method=method, block_s=10)
    open_, guarded = (assign_splits(table, replace(settings, guard_s=g)) for g in (0, 2))
    assert open_.tables[GUARD].empty and open_.report["rows"][GUARD] == 0
    # every row is in one part, and val and test keep the rows they were dealt
    assert sum(len(t) for t in guarded.tables.values()) == sum(guarded.report["rows"].values()) == len(table)
    for name in ("val", "test"):
        pd.testing.assert_frame_equal(guarded.tables[name].drop(columns="segment"),
                                      open_.tables[name].drop(columns="segment"))
    moments = lambda frame: set(zip(frame["session"], frame["t"]))  # noqa: E731
    assert moments(guarded.tables["train"]) | moments(guarded.tables[GUARD]) == moments(open_.tables["train"])
    # no training row lies within 2 s of a held-out row of its session; every guard row does
    held = pd.concat([guarded.tables["val"], guarded.tables["test"]])

    def nearest_held_s(frame):
        return np.array([np.abs(held["t"][held["session"] == s].to_numpy() - t).min(initial=2**62) / S
                         for s, t in zip(frame["session"], frame["t"])])

    assert nearest_held_s(guarded.tables["train"]).min() > 2
    assert nearest_held_s(guarded.tables[GUARD]).max() <= 2
    assert len(guarded.tables[GUARD]) > 0 and guarded.report["guard_s"] == 2
    assert guarded.report["achieved"]["train"] + guarded.report["achieved"][GUARD] == pytest.approx(
        open_.report["achieved"]["train"], abs=1e-5)


def _stations(x_per_row):
    """Filled windows of one session whose labels sit at the given x (y 1.5 m), one row per second."""
    n = len(x_per_row)
    values = {gw: [np.full(n, -70.0)] for gw in GATEWAYS}
    return fill_session(windows_frame(values, x_per_row, np.full(n, 1.5)), defaults(InterpolateSettings)).table


def test_a_split_whose_val_and_test_lie_where_train_has_no_data_says_so_in_valid_json():
    # Train stands at x 0.5 m, val at 5.5 m, test at 9.5 m: three disjoint places.
    table = _stations(np.repeat([0.5, 5.5, 9.5], [70, 15, 15]))
    report = assign_splits(table, defaults(SplitSettings, method="sequential")).report
    assert report["train_coverage"] == {"val": 0.0, "test": 0.0}
    assert report["bhattacharyya"]["val-test"] == {"coefficient": 0.0, "distance": None}
    json.dumps(report, allow_nan=False)  # no Infinity: every reader of JSON can read it
    # A walk that keeps coming back puts val and test where train has been.
    again = assign_splits(_stations(np.tile([0.5, 5.5, 9.5], 40)), defaults(SplitSettings, method="sequential")).report
    assert again["train_coverage"] == {"val": 1.0, "test": 1.0}
    assert again["bhattacharyya"]["val-test"]["distance"] == pytest.approx(0.0, abs=1e-6)


def test_a_value_that_is_not_a_number_is_written_as_null(tmp_path):
    write_json({"shift": float("nan"), "cells": [1.5, float("inf")], "per": {"g1": -float("inf")}},
               tmp_path / "a.json")
    assert json.loads((tmp_path / "a.json").read_text()) == {"shift": None, "cells": [1.5, None], "per": {"g1": None}}


# --- normalize and export -------------------------------------------------------------------

def test_val_and_test_data_leave_norm_json_unchanged(tmp_path):
    table = walk_dataset()
    settings = SplitSettings(method="sequential", fractions=(0.7, 0.15, 0.15), block_s=30, blocks=40, guard_s=0, seed=0,
                             tolerance=0.02, bin_m=1.0)

    def norm_json(frame, name):
        """split -> normalize through the rules' entry points; returns norm.json's bytes."""
        work = tmp_path / name
        filled = []
        for session, part in frame.groupby("session"):
            filled.append(work / f"filled_{session}.parquet")
            write_table(part, filled[-1])
        raw = {s: work / "split" / f"{s}.parquet" for s in PARTS}
        split.main(filled, raw, work / "split.json", settings)
        final = {s: work / f"{s}.parquet" for s in SPLITS}
        normalize.main({s: raw[s] for s in SPLITS}, final, work / "norm.json")
        for path in final.values():
            z = pd.read_parquet(path)
            assert np.isfinite(z[["rssi_gw1", "rssi_gw2"]].to_numpy()).all()
        return (work / "norm.json").read_bytes(), pd.read_parquet(raw["train"])

    baseline, train = norm_json(table, "baseline")
    in_train = table["t"].isin(set(train["t"])).to_numpy()
    changed = table.copy()
    changed.loc[~in_train, "rssi_gw1"] -= 25  # val and test only
    assert norm_json(changed, "val_test_changed")[0] == baseline
    changed = table.copy()
    changed.loc[in_train, "rssi_gw1"] -= 25  # the check can fail
    assert norm_json(changed, "train_changed")[0] != baseline
    norm = json.loads(baseline)
    assert norm["columns"] == ["rssi_gw1", "rssi_gw2"] and norm["rows"] == len(train)


def test_csv_keeps_the_original_layout(tmp_path):
    table = walk_dataset(sessions=1, seconds=50)
    export.write_csv(table, tmp_path / "train.csv")
    csv = pd.read_csv(tmp_path / "train.csv")
    assert csv.columns.tolist() == ["rssi_gw1", "rssi_gw2", "x", "y"]
    np.testing.assert_allclose(csv["rssi_gw2"], table["rssi_gw2"], atol=1e-4)


def test_statistics_count_pairs_images_and_seconds():
    table = walk_dataset(sessions=2, seconds=60)
    tables = assign_splits(table, defaults(SplitSettings, method="sequential")).tables
    walk = {s: poses(np.arange(10), np.zeros(10), np.zeros(10), registered=np.arange(10) < 7 + i)
            for i, s in enumerate(["s01", "s02"])}
    reports = {s: {"windows_per_beacon": 60, "dropped": {"no_label": 0, "no_rssi": 0}} for s in walk}
    stats = export.statistics(tables, walk, reports, window_s=1.0)
    assert [stats["sessions"][s]["registered_images"] for s in walk] == [7, 8]
    assert stats["total"] == {"pairs": len(table), "images": 20, "registered_images": 15, "seconds": 120}
    assert sum(stats["sessions"]["s02"]["pairs_per_split"].values()) == (table["session"] == "s02").sum()


def test_pseudonymised_macs_are_keyed_stable_and_keep_the_site_contract(tmp_path):
    key_file = tmp_path / "key"
    key_file.write_text("a secret\n")
    on = defaults(publish.PublishSettings, pseudonymise_macs=True, mac_key_file=str(key_file))
    key = publish.mac_key(on)
    site = {"site": "test", "gateways": [{"mac": "AC:23:3F:C0:00:01", "name": "gw1"}],
            "beacons": [{"mac": TARGET, "role": "target"}]}
    shipped = export.published_site(site, key)
    table = export.published_table(pd.DataFrame({"beacon": [TARGET, TARGET]}), key)
    assert table["beacon"].nunique() == 1 and table["beacon"].iloc[0] == shipped["beacons"][0]["mac"] != TARGET
    assert site_from_json(shipped, tmp_path / "site.json").gateways[0].mac != GW1  # still a valid site
    assert publish.pseudonym(TARGET, b"another key") != publish.pseudonym(TARGET, key)
    assert export.published_site(site, publish.mac_key(defaults(publish.PublishSettings))) == site  # off: as is
    with pytest.raises(publish.PublishError, match="publish.mac_key_file .*no such file"):
        publish.mac_key(defaults(publish.PublishSettings, pseudonymise_macs=True, mac_key_file=str(tmp_path / "no")))
