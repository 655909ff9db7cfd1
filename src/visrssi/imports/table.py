"""`visrssi import-table`: a labelled RSSI recording from another system, as raw sessions of our own.

The input has one row per time with the robot's position and one RSSI column per receiver (blank or
a sentinel where a receiver heard nothing). Each heard cell becomes what a gateway would have
posted: one payloads.jsonl line whose body is a Minew JSON-LONG upload of that receiver (its
Gateway element, then one reading of the robot's beacon at the row's time), received at that time
and attributed to the receiver in the line's `gateway` key. The positions become the session's
trajectory.csv and the receivers the gateways of site.json, so parse, window, dataset and models
run on it unchanged and every cell is accounted for (session.json `imported` reconciles them).

RSSI is an integer in the contract, as gateways send it; averaged values (some receivers average
several radios) are rounded to the nearest dBm, and the largest change is recorded.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import logging
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from visrssi.collector.storage import write_json_atomically
from visrssi.contract.sessions import SESSION_ID
from visrssi.contract.site import MAC, SiteError, load_site, normalise_mac
from visrssi.trajectory.io import TIME_UNITS, TrajectoryError, to_epoch_ns, write_trajectory

log = logging.getLogger(__name__)


class TableError(ValueError):
    """The table or an option cannot be imported; the message names the file and what to do."""


@dataclass(frozen=True)
class Receiver:
    column: str
    name: str
    mac: str
    position: tuple[float, float, float] | None


@dataclass(frozen=True)
class Columns:
    """Which table columns hold what."""

    time: str = "t"
    x: str = "x"
    y: str = "y"
    z: str | None = None
    yaw: str | None = None
    rssi: str = "rssi_{id}"  # a receiver's RSSI column; {id} is the receiver's id


def derived_mac(*parts: str) -> str:
    """A stable, locally administered MAC (first byte 02) for a device the table names but gives
    no MAC for, so two imports of one table give the same site."""
    return "02" + hashlib.sha1("/".join(parts).encode()).hexdigest()[:10].upper()


def read_table(path: Path) -> pd.DataFrame:
    try:
        return pd.read_parquet(path) if path.suffix == ".parquet" else pd.read_csv(path)
    except FileNotFoundError:
        raise TableError(f"{path}: no such file") from None
    except (ValueError, OSError, pd.errors.ParserError) as err:
        raise TableError(f"{path}: cannot be read as a table ({err})") from None


def _rssi_pattern(template: str) -> re.Pattern:
    if template.count("{id}") != 1:
        raise TableError(f"--rssi-columns '{template}' must hold {{id}} once, where the receiver's id stands")
    before, after = template.split("{id}")
    return re.compile(re.escape(before) + "(?P<id>.+)" + re.escape(after))


def receivers_of(table: pd.DataFrame, where: Path, columns: Columns, site: str,
                 receivers_path: Path | None) -> list[Receiver]:
    """The receivers in table-column order; names, MACs and positions from the receivers file
    (columns id, then optional name, mac, and x, y, z together) where one is given."""
    pattern = _rssi_pattern(columns.rssi)
    found = {m["id"]: c for c in table.columns if (m := pattern.fullmatch(str(c)))}
    if receivers_path is None:
        if not found:
            raise TableError(f"{where}: no column matches --rssi-columns '{columns.rssi}'; "
                             f"the columns are {', '.join(map(str, table.columns))}")
        return [Receiver(column=c, name=i, mac=derived_mac(site, "gateway", i), position=None)
                for i, c in found.items()]
    listed = read_table(receivers_path)
    if "id" not in listed.columns:
        raise TableError(f"{receivers_path}: needs an 'id' column (the {{id}} of --rssi-columns)")
    has_position = {"x", "y", "z"} <= set(listed.columns)
    receivers = []
    for row in listed.itertuples(index=False):
        rid = str(row.id)
        if rid not in found:
            raise TableError(f"{where}: no column '{columns.rssi.format(id=rid)}' for receiver {rid} "
                             f"of {receivers_path}")
        name = str(getattr(row, "name", rid))
        mac = normalise_mac(str(getattr(row, "mac", derived_mac(site, "gateway", name))))
        if not MAC.fullmatch(mac):
            raise TableError(f"{receivers_path}: receiver {rid}: '{row.mac}' is not a 12-hex-digit MAC")
        position = tuple(float(getattr(row, k)) for k in "xyz") if has_position else None
        receivers.append(Receiver(column=found[rid], name=name, mac=mac, position=position))
    return receivers


def floor_plan_from(path: Path) -> dict:
    """site.json's `floor_plan` from JSON (that object) or CSV (x, y: one wall polyline, or several
    with a `wall` column naming each point's polyline). site.json's reader checks it."""
    if path.suffix == ".json":
        try:
            return json.loads(path.read_text())
        except (OSError, ValueError) as err:
            raise TableError(f"{path}: cannot be read as a floor plan ({err})") from None
    points = read_table(path)
    if not {"x", "y"} <= set(points.columns):
        raise TableError(f"{path}: a floor plan CSV needs x and y columns (and optionally 'wall')")
    groups = points.groupby("wall", sort=False) if "wall" in points.columns else [(0, points)]
    return {"walls": [[[float(x), float(y)] for x, y in zip(g["x"], g["y"])] for _, g in groups]}


def _iso(ns: np.ndarray) -> np.ndarray:
    """UTC ns as ISO-8601 with microseconds and a Z."""
    return np.datetime_as_string(ns.astype("datetime64[ns]"), unit="us").astype(object) + "Z"


def _session_names(name: str, pieces: int) -> list[str]:
    if not re.fullmatch(SESSION_ID, name):
        raise TableError(f"session name '{name}' may hold only letters, digits, '_' and '-'; give --session")
    return [name] if pieces == 1 else [f"{name}-{i}" for i in range(1, pieces + 1)]


def import_table(table_path: Path | str, raw_dir: Path | str, columns: Columns = Columns(),
                 time_unit: str = "auto", yaw_unit: str = "rad", missing: tuple[float, ...] = (),
                 receivers_path: Path | str | None = None, beacon_mac: str | None = None,
                 session: str | None = None, site: str | None = None, split_gap_s: float | None = None,
                 floor_plan: Path | str | None = None) -> list[Path]:
    """Write one raw session per piece of the table (pieces split where time jumps by more than
    `split_gap_s`) and site.json; returns the session folders."""
    table_path, raw_dir = Path(table_path), Path(raw_dir)
    table = read_table(table_path)
    site = site or table_path.stem
    absent = [c for c in (columns.time, columns.x, columns.y, columns.z, columns.yaw)
              if c is not None and c not in table.columns]
    if absent:
        raise TableError(f"{table_path}: no column {', '.join(absent)} (the columns are "
                         f"{', '.join(map(str, table.columns))}); name the time and position columns "
                         "with --time, --x, --y (and --z, --yaw)")
    try:
        t = to_epoch_ns(table[columns.time], time_unit, where=f"{table_path}: column {columns.time}")
    except TrajectoryError as err:
        raise TableError(str(err)) from None
    receivers = receivers_of(table, table_path, columns, site, Path(receivers_path) if receivers_path else None)
    beacon = normalise_mac(beacon_mac) if beacon_mac else derived_mac(site, "beacon")
    if not MAC.fullmatch(beacon):
        raise TableError(f"--beacon-mac '{beacon_mac}' is not a 12-hex-digit MAC")

    order = np.argsort(t, kind="stable")
    table, t = table.iloc[order].reset_index(drop=True), t[order]
    cuts = np.flatnonzero(np.diff(t) > split_gap_s * 1e9) + 1 if split_gap_s else np.array([], dtype=int)
    bounds = np.r_[0, cuts, len(t)]
    names = _session_names(session or table_path.stem, len(bounds) - 1)
    for name in names:
        if (raw_dir / "sessions" / name).exists():
            raise TableError(f"{raw_dir / 'sessions' / name} exists already; remove it or give another --session")

    rssi = table[[r.column for r in receivers]].apply(pd.to_numeric, errors="coerce").to_numpy(dtype=np.float64)
    blank = np.isnan(rssi)
    sentinel = np.isin(rssi, np.asarray(missing, dtype=np.float64)) & ~blank
    heard = ~blank & ~sentinel
    rounded = np.rint(np.where(heard, rssi, 0)).astype(np.int64)
    write_site(raw_dir / "site.json", site, receivers, beacon, floor_plan_from(Path(floor_plan)) if floor_plan else None)

    folders = []
    for name, start, end in zip(names, bounds[:-1], bounds[1:]):
        rows = slice(int(start), int(end))
        folder = raw_dir / "sessions" / name
        folder.mkdir(parents=True)
        lines = _payload_lines(t[rows], heard[rows], rounded[rows], receivers, beacon)
        (folder / "payloads.jsonl").write_text("".join(lines))
        position = table.iloc[rows]
        trajectory = pd.DataFrame({"t": t[rows], "x": position[columns.x].to_numpy(dtype=np.float64),
                                   "y": position[columns.y].to_numpy(dtype=np.float64)})
        if columns.z:
            trajectory["z"] = position[columns.z].to_numpy(dtype=np.float64)
        if columns.yaw:
            yaw = position[columns.yaw].to_numpy(dtype=np.float64)
            trajectory["yaw"] = np.deg2rad(yaw) if yaw_unit == "deg" else yaw
        located = trajectory.notna().all(axis=1).to_numpy()
        write_trajectory(trajectory[located], folder / "trajectory.csv")
        cells = heard[rows].size
        imported = {
            "table": table_path.name, "md5": hashlib.md5(table_path.read_bytes()).hexdigest(),
            "rows": int(end - start), "rows_without_position": int((~located).sum()),
            "receivers": [r.name for r in receivers], "beacon": beacon,
            "cells": int(cells), "readings": int(heard[rows].sum()), "blank": int(blank[rows].sum()),
            "sentinel": int(sentinel[rows].sum()), "payload_lines": len(lines),
            "rssi_rounding_max_db": float(np.abs(np.where(heard[rows], rssi[rows] - rounded[rows], 0)).max(initial=0)),
        }
        write_json_atomically(folder / "session.json", {
            "session": name, "start_time": _iso(t[[start]])[0], "end_time": _iso(t[[end - 1]])[0],
            "camera": None, "notes": f"imported from {table_path.name} by visrssi import-table",
            "imported": imported})
        log.info("%s: %d rows, %d readings in %d payload lines, %d blank and %d sentinel cells",
                 folder, imported["rows"], imported["readings"], len(lines), imported["blank"], imported["sentinel"])
        folders.append(folder)
    return folders


def _payload_lines(t: np.ndarray, heard: np.ndarray, rssi: np.ndarray, receivers: list[Receiver],
                   beacon: str) -> list[str]:
    """One line per heard cell, in time then receiver order, seq counting from 1."""
    stamps = _iso(t)
    rows, cols = np.nonzero(heard)
    lines = []
    for seq, (row, col) in enumerate(zip(rows.tolist(), cols.tolist()), start=1):
        receiver, stamp = receivers[col], stamps[row]
        body = json.dumps([{"timestamp": stamp, "type": "Gateway", "mac": receiver.mac},
                           {"timestamp": stamp, "type": "Unknown", "mac": beacon, "rssi": int(rssi[row, col])}],
                          separators=(",", ":"))
        lines.append(json.dumps({"seq": seq, "received_at": stamp, "gateway_hint": "import-table",
                                 "gateway": {"name": receiver.name, "mac": receiver.mac},
                                 "image": None, "body": body}) + "\n")
    return lines


def write_site(path: Path, site: str, receivers: list[Receiver], beacon: str, floor_plan: dict | None) -> None:
    """site.json with the receivers as gateways; an existing one must describe the same site."""
    description = {
        "site": site,
        "gateways": [{"mac": r.mac, "name": r.name, **({"position": list(r.position)} if r.position else {})}
                     for r in receivers],
        "beacons": [{"mac": beacon, "role": "target"}],
        **({"floor_plan": floor_plan} if floor_plan else {}),
    }
    if path.exists():
        if json.loads(path.read_text()) != description:
            raise TableError(f"{path} exists and describes another site; import into another --raw-dir")
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    write_json_atomically(path, description)
    try:
        load_site(path)  # what we wrote must read back under the contract
    except SiteError as err:
        path.unlink()
        raise TableError(str(err)) from None


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "import-table", help="turn a labelled RSSI table from another system into raw sessions",
        description="One row per time with x, y and an RSSI column per receiver, into raw sessions with "
                    "trajectories and a site.json (docs/real-data.md).")
    parser.add_argument("table", type=Path, help="CSV or Parquet table")
    parser.add_argument("--raw-dir", required=True, type=Path, help="the raw data folder to write (e.g. data/raw)")
    parser.add_argument("--time", default="t", help="time column (default t)")
    parser.add_argument("--time-unit", default="auto", choices=TIME_UNITS,
                        help="auto tells ISO-8601, epoch seconds and epoch ns apart")
    parser.add_argument("--x", default="x", help="x column, site metres")
    parser.add_argument("--y", default="y", help="y column, site metres")
    parser.add_argument("--z", help="optional z column")
    parser.add_argument("--yaw", help="optional heading column (counter-clockwise from +x)")
    parser.add_argument("--yaw-unit", default="rad", choices=("rad", "deg"))
    parser.add_argument("--rssi-columns", default="rssi_{id}",
                        help="name of a receiver's RSSI column, {id} standing for its id (default rssi_{id})")
    parser.add_argument("--missing", type=float, action="append", default=[],
                        help="a sentinel meaning 'not heard' (e.g. -200 or 100); repeatable; blanks always are")
    parser.add_argument("--receivers", type=Path,
                        help="CSV with id and optional name, mac, x, y, z per receiver (positions in metres)")
    parser.add_argument("--beacon-mac", help="the robot beacon's MAC (default: derived from the site name)")
    parser.add_argument("--session", help="session name (default: the table's file name); pieces get -1, -2, ...")
    parser.add_argument("--site", help="site name (default: the table's file name)")
    parser.add_argument("--split-gap-s", type=float,
                        help="start a new session where the time jumps by more than this many seconds")
    parser.add_argument("--floor-plan", type=Path,
                        help="walls as CSV (x, y, optional wall) or JSON (site.json's floor_plan)")
    parser.set_defaults(func=_main)


def _main(args: argparse.Namespace) -> int:
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    columns = Columns(time=args.time, x=args.x, y=args.y, z=args.z, yaw=args.yaw, rssi=args.rssi_columns)
    try:
        folders = import_table(args.table, args.raw_dir, columns, time_unit=args.time_unit, yaw_unit=args.yaw_unit,
                               missing=tuple(args.missing), receivers_path=args.receivers,
                               beacon_mac=args.beacon_mac, session=args.session, site=args.site,
                               split_gap_s=args.split_gap_s, floor_plan=args.floor_plan)
    except TableError as err:
        raise SystemExit(f"visrssi import-table: {err}") from None
    print(f"wrote {len(folders)} sessions under {Path(args.raw_dir) / 'sessions'} and {Path(args.raw_dir) / 'site.json'}")
    return 0
