"""`visrssi import-table`: a labelled table from another system, round trip through the parser."""

import json

import numpy as np
import pandas as pd
import pytest

from visrssi.cli import main
from visrssi.contract.site import load_site
from visrssi.imports.table import Columns, TableError, import_table
from visrssi.parse import parse_session
from visrssi.parse.settings import ParseSettings
from visrssi.testing.project import defaults
from visrssi.trajectory.io import read_trajectory

T0 = 1_627_997_452_227_000_000  # ns


def table(rows=6, gap_after=None):
    """A table shaped like the Kolakowski 2021 calibration runs: ts in ns (as float), fractional
    RSSI, blanks and a sentinel."""
    t = T0 + np.arange(rows) * 333_333_333
    if gap_after is not None:
        t[gap_after:] += 120 * 10**9
    return pd.DataFrame({
        "Unnamed: 0": range(rows), "ts": t.astype(float), "x": np.linspace(1, 2, rows),
        "heading": np.full(rows, 0.5), "y": np.linspace(3, 4, rows),
        "rssi_1": [-54.0, -52.4, np.nan, -60.6, -200.0, -70.0][:rows],
        "rssi_2": [-56.49, np.nan, -63.0, -61.0, -62.4, np.nan][:rows],
    })


@pytest.fixture
def receivers(tmp_path):
    path = tmp_path / "anchors.csv"
    pd.DataFrame({"id": [1, 2], "x": [5.48, 0.79], "y": [2.41, 6.75], "z": [2.08, 2.62]}).to_csv(path, index=False)
    return path


def test_every_heard_cell_becomes_one_reading_that_parses_back(tmp_path, receivers):
    source = tmp_path / "calibration.csv"
    frame = table()
    frame.to_csv(source, index=False)
    raw = tmp_path / "raw"
    [folder] = import_table(source, raw, Columns(time="ts", yaw="heading"), missing=(-200,),
                            receivers_path=receivers, session="run")
    site = load_site(raw / "site.json")
    assert site.gateway_names == ["1", "2"] and site.gateways[0].position == (5.48, 2.41, 2.08)
    assert len(site.target_beacons) == 1

    result = parse_session(folder / "payloads.jsonl", folder / "session.json", raw / "site.json", defaults(ParseSettings))
    assert result.report["reconciles"] and result.report["readings"]["quarantined"] == 0
    readings = result.readings.assign(gateway=result.readings["gateway"].map({g.mac: g.name for g in site.gateways}))
    # The heard cells, rounded to whole dBm, at their rows' times; blanks and the sentinel are not readings.
    expected = [("1", 0, -54), ("2", 0, -56), ("1", 1, -52), ("2", 2, -63), ("1", 3, -61), ("2", 3, -61),
                ("2", 4, -62), ("1", 5, -70)]
    got = [(g, int(round((t - T0) / 333_333_333)), r) for g, t, r in
           readings[["gateway", "t", "rssi"]].itertuples(index=False)]
    assert sorted(got) == sorted(expected)
    imported = json.loads((folder / "session.json").read_text())["imported"]
    assert (imported["readings"], imported["blank"], imported["sentinel"]) == (8, 3, 1)
    assert imported["readings"] + imported["blank"] + imported["sentinel"] == imported["cells"] == 12
    assert imported["rssi_rounding_max_db"] == pytest.approx(0.49)

    trajectory = read_trajectory(folder / "trajectory.csv")
    np.testing.assert_allclose(trajectory["x"], frame["x"], atol=1e-6)
    np.testing.assert_allclose(trajectory["yaw"], frame["heading"], atol=1e-6)
    assert (trajectory["t"] - frame["ts"].astype("int64")).abs().max() < 1000


def test_a_time_gap_splits_the_table_into_sessions_through_the_command(tmp_path, receivers, capsys):
    source = tmp_path / "calibration.csv"
    table(gap_after=3).to_csv(source, index=False)
    plan = tmp_path / "layout.csv"
    pd.DataFrame({"x": [0, 8, 8, 0, 0], "y": [0, 0, 7, 7, 0]}).to_csv(plan, index=False)
    assert main(["import-table", str(source), "--raw-dir", str(tmp_path / "raw"), "--time", "ts",
                 "--receivers", str(receivers), "--split-gap-s", "60", "--session", "run",
                 "--floor-plan", str(plan)]) == 0
    assert sorted(p.name for p in (tmp_path / "raw/sessions").iterdir()) == ["run-1", "run-2"]
    assert len(read_trajectory(tmp_path / "raw/sessions/run-2/trajectory.csv")) == 3
    assert load_site(tmp_path / "raw/site.json").floor_plan.walls[0][2] == (8.0, 7.0)


def test_a_table_without_time_or_position_columns_is_refused_by_name(tmp_path):
    source = tmp_path / "fingerprints.csv"
    table().drop(columns=["ts", "y"]).to_csv(source, index=False)
    with pytest.raises(TableError, match=r"fingerprints.csv: no column ts, y .*--time, --x, --y"):
        import_table(source, tmp_path / "raw", Columns(time="ts"))
    with pytest.raises(SystemExit, match=r"no column t\b"):
        main(["import-table", str(source), "--raw-dir", str(tmp_path / "raw")])
    assert not (tmp_path / "raw").exists()


def test_sentinel_and_unit_options_and_missing_receiver_columns(tmp_path, receivers):
    source = tmp_path / "table.csv"
    frame = pd.DataFrame({"time": [1_700_000_000.0, 1_700_000_001.0], "px": [0.0, 1.0], "py": [0.0, 0.0],
                          "rss_1": [100, -70], "rss_2": [-80, 100]})
    frame.to_csv(source, index=False)
    [folder] = import_table(source, tmp_path / "raw", Columns(time="time", x="px", y="py", rssi="rss_{id}"),
                            missing=(100,), receivers_path=receivers)
    assert json.loads((folder / "session.json").read_text())["imported"]["sentinel"] == 2
    assert json.loads((folder / "session.json").read_text())["start_time"] == "2023-11-14T22:13:20.000000Z"
    with pytest.raises(TableError, match="no column 'rssi_1' for receiver 1"):
        import_table(source, tmp_path / "other", Columns(time="time", x="px", y="py"), receivers_path=receivers)
