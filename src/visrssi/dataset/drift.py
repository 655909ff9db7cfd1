"""Radio-map drift between sessions: does the same place sound the same in two sessions?

For each pair of sessions and each gateway, every labelled window of one session whose gateway was
heard is paired with the windows of the other session, same beacon, that stand within
`drift.radius_m` of it; the window's RSSI minus the mean of those neighbours is its local shift.
Per pair of sessions and gateway this gives

- the mean shift in dB, with a cluster-robust standard error (windows cluster by floor cell of the
  radius' size, since windows close in space share their shadowing and the robot's heading);
- the spread of the local shifts about that mean, in dB: a change of the map's shape, so a gateway
  moved along a wall, louder on one side and quieter on the other, shows even where its mean
  shift is small;
- the Bhattacharyya distance between the two sessions' RSSI distributions at the paired places.

A session's value for a gateway is the median over the other sessions, so one changed session
does not make the unchanged ones look changed (with only two sessions the two cannot be told
apart, and both carry the same value). The flags compare the mean shift and the spread with the
between-session noise of the unchanged site, estimated from the data: the median and the median
absolute deviation (MAD) over every (session, gateway) cell, the cell's own standard error added in
quadrature. A cell is flagged when either modified z-score (v - median) / sqrt((1.4826 MAD)^2 +
se^2) exceeds `drift.outlier_z` (the mean shift's in absolute value). 3.5 is the cut-off Iglewicz
and Hoaglin recommend for modified z-scores ("How to Detect and Handle Outliers", ASQC 1993).
Median and MAD hold while fewer than half of the cells changed. The mean shifts of an unchanged
site spread with each gateway's slow gain drift; the spread statistic does not see a uniform
offset at all, only a change of shape. A gateway heard in other sessions but in no window of one
is flagged there as silent.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from itertools import permutations
from pathlib import Path
from typing import ClassVar

import numpy as np
import pandas as pd
from scipy.spatial import cKDTree

from visrssi.dataset.io import write_json
from visrssi.dataset.contract import flag_columns, gateway_names, rssi_columns
from visrssi.dataset.split import bhattacharyya
from visrssi.settings import StepSettings

MAD_TO_SD = 1.4826  # MAD of a normal sample times this estimates its standard deviation
RSSI_BIN_DB = 1.0  # the gateways report whole dB


@dataclass(frozen=True)
class DriftSettings(StepSettings):
    section: ClassVar[str] = "drift"
    radius_m: float
    min_pairs: int
    outlier_z: float


@dataclass(frozen=True)
class LocalShifts:
    """One gateway, one ordered pair of sessions: per window of the first, its local shift."""

    shift_db: np.ndarray
    cluster: np.ndarray
    here_db: np.ndarray  # the first session's RSSI at the paired windows
    there_db: np.ndarray  # the second session's RSSI at their neighbours (each once)


def heard(table: pd.DataFrame, gateway: str) -> pd.DataFrame:
    """The labelled windows in which `gateway` was measured (not interpolated)."""
    column = rssi_columns([gateway])[0]
    keep = table[column].notna() & table["x"].notna() & table["y"].notna()
    flag = flag_columns([column])[0]
    if flag in table:
        keep &= ~table[flag].astype(bool)
    return table.loc[keep, ["beacon", "x", "y", column]].rename(columns={column: "rssi"})


def local_shifts(here: pd.DataFrame, there: pd.DataFrame, radius_m: float) -> LocalShifts:
    """Each `here` window's RSSI minus the mean of the `there` windows, same beacon, within radius."""
    shifts, clusters, here_db, there_db = [], [], [], []
    for beacon, mine in here.groupby("beacon", sort=True):
        theirs = there[there["beacon"] == beacon]
        if theirs.empty:
            continue
        xy = mine[["x", "y"]].to_numpy()
        neighbours = cKDTree(theirs[["x", "y"]].to_numpy()).query_ball_point(xy, radius_m)
        found = np.array([len(n) > 0 for n in neighbours], bool)
        if not found.any():
            continue
        values = theirs["rssi"].to_numpy(float)
        r = mine["rssi"].to_numpy(float)[found]
        shifts.append(r - np.array([values[n].mean() for n in neighbours if n]))
        here_db.append(r)
        there_db.append(values[np.unique(np.concatenate([n for n in neighbours if n]))])
        cells = np.floor(xy[found] / radius_m).astype(np.int64)
        clusters.append(cells[:, 0] * 100_003 + cells[:, 1])
    if not shifts:
        empty = np.zeros(0)
        return LocalShifts(empty, empty.astype(np.int64), empty, empty)
    return LocalShifts(*(np.concatenate(parts) for parts in (shifts, clusters, here_db, there_db)))


def clustered_se(values: np.ndarray, cluster: np.ndarray) -> float:
    """Standard error of the mean of `values`, robust to correlation within clusters."""
    n = len(values)
    if n < 2:
        return float("nan")
    residual = values - values.mean()
    _, index = np.unique(cluster, return_inverse=True)
    per_cluster = np.bincount(index, weights=residual)
    groups = len(per_cluster)
    if groups < 2:
        return float("nan")
    return float(np.sqrt(groups / (groups - 1) * np.sum(per_cluster ** 2)) / n)


def bhattacharyya_distance(a_db: np.ndarray, b_db: np.ndarray) -> float:
    """-ln of the Bhattacharyya coefficient of two RSSI samples' 1-dB histograms."""
    lo, hi = np.floor(min(a_db.min(), b_db.min())), np.ceil(max(a_db.max(), b_db.max())) + RSSI_BIN_DB
    edges = np.arange(lo, hi + RSSI_BIN_DB, RSSI_BIN_DB)
    p, _ = np.histogram(a_db, edges)
    q, _ = np.histogram(b_db, edges)
    return float(-np.log(max(float(bhattacharyya(p, q)), 1e-12)))


def _spread(shifts: LocalShifts) -> dict:
    """The standard deviation of the local shifts about their mean, and its standard error (delta
    method on the clustered mean of the squared deviations)."""
    deviation = shifts.shift_db - shifts.shift_db.mean()
    spread = float(np.sqrt(np.mean(deviation ** 2)))
    se = clustered_se(deviation ** 2, shifts.cluster) / (2 * spread) if spread > 0 else np.nan
    return {"spread_db": spread, "spread_se_db": se}


def pair_table(tables: Mapping[str, pd.DataFrame], settings: DriftSettings) -> pd.DataFrame:
    """One row per ordered pair of sessions and gateway: the statistics of the local shifts."""
    gateways = gateway_names(next(iter(tables.values())))
    rows = []
    for gateway in gateways:
        windows = {s: heard(t, gateway) for s, t in tables.items()}
        for session, other in permutations(tables, 2):
            shifts = local_shifts(windows[session], windows[other], settings.radius_m)
            n = len(shifts.shift_db)
            enough = n >= settings.min_pairs
            rows.append({
                "session": session, "other": other, "gateway": gateway, "pairs": n,
                "mean_shift_db": float(shifts.shift_db.mean()) if enough else np.nan,
                "mean_shift_se_db": clustered_se(shifts.shift_db, shifts.cluster) if enough else np.nan,
                **(_spread(shifts) if enough else {"spread_db": np.nan, "spread_se_db": np.nan}),
                "bhattacharyya_distance": (bhattacharyya_distance(shifts.here_db, shifts.there_db)
                                           if enough else np.nan),
            })
    return pd.DataFrame(rows)


def robust_z(values: np.ndarray, se: np.ndarray) -> np.ndarray:
    """Modified z-scores (v - median) / sqrt((1.4826 MAD)^2 + se^2) over the finite values, NaN
    elsewhere: the spread across cells, plus each cell's own sampling error, so a cell is not
    flagged for a difference its own windows cannot resolve."""
    finite = values[np.isfinite(values)]
    z = np.full(len(values), np.nan)
    if len(finite) < 3:
        return z
    median = np.median(finite)
    scale = np.hypot(MAD_TO_SD * np.median(np.abs(finite - median)), np.nan_to_num(se))
    with np.errstate(divide="ignore", invalid="ignore"):
        z = np.where(scale > 0, (values - median) / scale, np.nan)
    return z


def session_table(tables: Mapping[str, pd.DataFrame], pairs: pd.DataFrame,
                  settings: DriftSettings) -> pd.DataFrame:
    """One row per session and gateway: its median statistics against the other sessions, how
    many windows heard the gateway, the robust z-scores of its mean shift and of its spread, and
    the flag."""
    statistics = ["mean_shift_db", "mean_shift_se_db", "spread_db", "spread_se_db", "bhattacharyya_distance"]
    medians = pairs.groupby(["session", "gateway"], sort=False)[statistics].median()
    compared = pairs.groupby(["session", "gateway"], sort=False)["pairs"].sum().rename("pairs")
    table = medians.join(compared).reset_index()
    table["windows_heard"] = [len(heard(tables[s], g)) for s, g in zip(table["session"], table["gateway"])]
    table["z_mean"] = robust_z(table["mean_shift_db"].to_numpy(float), table["mean_shift_se_db"].to_numpy(float))
    table["z_spread"] = robust_z(table["spread_db"].to_numpy(float), table["spread_se_db"].to_numpy(float))
    heard_elsewhere = table.groupby("gateway")["windows_heard"].transform("sum") - table["windows_heard"]
    silent = (table["windows_heard"] == 0) & (heard_elsewhere > 0)
    shifted = (table["z_mean"].abs() > settings.outlier_z) | (table["z_spread"] > settings.outlier_z)
    table["flag"] = np.where(silent, "silent", np.where(shifted, "shifted", ""))
    return table


def main(filled: list[str], pairs_csv: str, sessions_csv: str, summary: str,
         settings: DriftSettings) -> pd.DataFrame:
    """Write the pair and session tables and a summary with the flags; returns the session table."""
    tables = {}
    for path in filled:
        table = pd.read_parquet(path)
        tables[str(table["session"].iloc[0]) if len(table) else path] = table
    pairs = pair_table(tables, settings)
    sessions = session_table(tables, pairs, settings)
    for table, path in ((pairs, pairs_csv), (sessions, sessions_csv)):
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        table.to_csv(path, index=False, float_format="%.4f")
    noise = {}
    for column in ("mean_shift_db", "spread_db"):
        values = sessions[column].dropna()
        median = float(values.median()) if len(values) else None
        noise[column] = {"median": median,
                         "mad": float((values - median).abs().median()) if len(values) else None}
    write_json({
        "radius_m": settings.radius_m, "outlier_z": settings.outlier_z, "sessions": list(tables),
        "noise": noise,
        "flags": sessions.loc[sessions["flag"] != "", ["session", "gateway", "flag", "mean_shift_db",
                                                        "mean_shift_se_db", "z_mean", "spread_db", "z_spread"]]
                 .round(4).to_dict(orient="records"),
    }, summary)
    return sessions
