"""Radio-map drift between sessions: does the same place sound the same in each session?

Windows stand at the same place when their labels fall in one square cell of side `drift.cell_m`.
Per gateway, each session is compared with the other sessions pooled, cell by cell, over the cells
both visited:

- d_c, the session's mean RSSI in cell c minus the others', with variance s2/n + s2_o/n_o from the
  pooled within-cell variances (fast fading, the robot's heading);
- the mean shift in dB, the weighted mean of d_c, with its standard error;
- the shape change chi2 = sum over cells of (d_c - mean shift)^2 / var(d_c), on C - 1 degrees of
  freedom: a uniform offset leaves it alone, a moved gateway (louder on one side, quieter on the
  other, little change on average) does not;
- the move statistic: the part of that chi2 a moved gateway explains. Moving a gateway by a small
  step delta changes its log-distance path loss at a cell c by about k (c - g) . delta / r_c^2
  (g the gateway's surveyed position from site.json, r_c the distance to it with its height, k =
  10 n / ln 10), so d_c is regressed on the two columns of (c - g) / r_c^2 beside the mean shift
  (weighted least squares); the drop of chi2 is the move statistic, on 2 degrees of freedom. It
  gathers a move's whole pattern (louder on one side, quieter on the other) into 2 degrees of
  freedom where the shape test spreads it over C - 1, and is left out for a gateway without a
  surveyed position;
- the Bhattacharyya distance between the session's RSSI and the others' in those cells.

**The noise of an unchanged site comes from the data.** Cells visited at different times differ by
more than their within-cell variance (slow gain drift, people), so chi2 / dof is inflated by a
dispersion phi, estimated as the median of chi2 / dof over every (session, gateway) and at least 1,
as in quasi-likelihood; the mean shifts between two sessions spread with the gateways' slow drift,
by a standard deviation estimated from every pair's shift (1.4826 x their median absolute value).
Both medians hold while fewer than half of the (session, gateway) changed.

**The flags** are tests at a family-wise `drift.significance` over the m (session, gateway) tested
(Bonferroni: each test at significance / m). `moved`: the move statistic / phi beyond the
chi-square quantile on 2 degrees of freedom; `shape`: chi2 / phi beyond the chi-square quantile;
per gateway the most changed session (the smallest of both p-values) is then set aside and the
others tested again without it, so a changed session does not leak into their reference. `offset`: the mean shift against every other
session beyond the normal quantile (an intersection-union test, Berger 1982: an offset only if it
differs from all of them). `silent`: heard in other sessions but in no window of this one. With
two sessions the two cannot be told apart, and both carry the same flags.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from itertools import permutations
from typing import ClassVar

import numpy as np
import pandas as pd
from scipy import stats

from visrssi.contract.site import Site, load_site
from visrssi.dataset.contract import flag_columns, gateway_names, rssi_columns
from visrssi.dataset.io import write_json
from visrssi.dataset.split import bhattacharyya
from visrssi.core.settings import StepSettings

MAD_TO_SD = 1.4826  # MAD of a normal sample times this estimates its standard deviation
RSSI_BIN_DB = 1.0  # the gateways report whole dB


SUPERSCRIPT = str.maketrans("-0123456789", "\u207b\u2070\u00b9\u00b2\u00b3\u2074\u2075\u2076\u2077\u2078\u2079")


def format_p(p: float) -> str:
    """A p-value as papers print it, to two significant digits: 0.45, 0.012, 0.0031, and 7.6 × 10⁻⁴
    below 0.001 (where the Bonferroni levels lie); blank where untested."""
    if p is None or not np.isfinite(p):
        return ""
    if p >= 0.001:
        return f"{p:.2g}"
    mantissa, exponent = f"{p:.1e}".split("e")
    return f"{mantissa} \u00d7 10{str(int(exponent)).translate(SUPERSCRIPT)}"


@dataclass(frozen=True)
class DriftSettings(StepSettings):
    section: ClassVar[str] = "drift"
    cell_m: float
    min_cells: int
    significance: float


def heard(table: pd.DataFrame, gateway: str, cell_m: float) -> pd.DataFrame:
    """The labelled windows in which `gateway` was measured (not interpolated), with their cell."""
    column = rssi_columns([gateway])[0]
    keep = table[column].notna() & table["x"].notna() & table["y"].notna()
    flag = flag_columns([column])[0]
    if flag in table:
        keep &= ~table[flag].astype(bool)
    windows = table.loc[keep, ["x", "y", column]].rename(columns={column: "rssi"})
    i, j = np.floor(windows["x"] / cell_m).astype(np.int64), np.floor(windows["y"] / cell_m).astype(np.int64)
    return windows.assign(cell=i * 1_000_003 + j)


def cell_means(windows: pd.DataFrame) -> tuple[pd.DataFrame, float]:
    """Per cell: windows, mean RSSI and mean position; and the pooled within-cell variance (NaN if
    no cell has two)."""
    cells = windows.groupby("cell").agg(n=("rssi", "size"), mean=("rssi", "mean"), x=("x", "mean"), y=("y", "mean"))
    groups = windows.groupby("cell")["rssi"]
    squares = groups.apply(lambda v: float(((v - v.mean()) ** 2).sum())).sum()
    dof = int((cells["n"] - 1).sum())
    return cells, float(squares / dof) if dof > 0 else float("nan")


def bhattacharyya_distance(a_db: np.ndarray, b_db: np.ndarray) -> float:
    """-ln of the Bhattacharyya coefficient of two RSSI samples' 1-dB histograms."""
    lo, hi = np.floor(min(a_db.min(), b_db.min())), np.ceil(max(a_db.max(), b_db.max()))
    edges = np.arange(lo, hi + 2 * RSSI_BIN_DB, RSSI_BIN_DB)
    p, _ = np.histogram(a_db, edges)
    q, _ = np.histogram(b_db, edges)
    return float(-np.log(max(float(bhattacharyya(p, q)), 1e-12)))


def move_chi2(d: np.ndarray, weight: np.ndarray, shift: float, cells: pd.DataFrame,
              gateway_xyz: tuple[float, float, float] | None) -> float:
    """The drop of chi2 when d_c is fitted by a small move of the gateway beside the mean shift (see
    the module docstring); NaN without a surveyed position or with fewer than 4 cells."""
    if gateway_xyz is None or len(d) < 4:
        return np.nan
    gx, gy, gz = gateway_xyz
    offset = np.column_stack([cells["x"].to_numpy() - gx, cells["y"].to_numpy() - gy])
    design = offset / ((offset ** 2).sum(axis=1) + gz ** 2)[:, None]  # the gateway's height keeps r > 0
    design = design - (weight[:, None] * design).sum(axis=0) / weight.sum()  # beside the mean shift
    normal = design.T @ (weight[:, None] * design)
    if np.linalg.cond(normal) > 1e12:  # cells all in one line from the gateway: no direction to fit
        return np.nan
    score = design.T @ (weight * (d - shift))
    return float(score @ np.linalg.solve(normal, score))


def compare(here: pd.DataFrame, others: pd.DataFrame, min_cells: int,
            gateway_xyz: tuple[float, float, float] | None = None) -> dict:
    """One session's windows of a gateway against the other sessions' (pooled), cell by cell;
    `gateway_xyz`, its surveyed position, adds the move statistic."""
    empty = {"cells": 0, "mean_shift_db": np.nan, "mean_shift_se_db": np.nan, "chi2": np.nan, "dof": 0,
             "move_chi2": np.nan, "bhattacharyya_distance": np.nan}
    if here.empty or others.empty:
        return empty
    mine, var_mine = cell_means(here)
    theirs, var_theirs = cell_means(others)
    both = mine.join(theirs.add_suffix("_o"), how="inner")
    if len(both) < min_cells or not np.isfinite(var_mine) or not np.isfinite(var_theirs):
        return {**empty, "cells": len(both)}
    d = (both["mean"] - both["mean_o"]).to_numpy()
    weight = 1.0 / (var_mine / both["n"].to_numpy() + var_theirs / both["n_o"].to_numpy())
    shift = float(np.sum(weight * d) / np.sum(weight))
    return {"cells": len(both), "mean_shift_db": shift, "mean_shift_se_db": float(np.sqrt(1.0 / weight.sum())),
            "chi2": float(np.sum(weight * (d - shift) ** 2)), "dof": len(both) - 1,
            "move_chi2": move_chi2(d, weight, shift, both, gateway_xyz),
            "bhattacharyya_distance": bhattacharyya_distance(here.loc[here["cell"].isin(both.index), "rssi"].to_numpy(),
                                                             others.loc[others["cell"].isin(both.index), "rssi"].to_numpy())}


def _windows(tables: dict[str, pd.DataFrame], gateway: str, cell_m: float) -> dict[str, pd.DataFrame]:
    return {s: heard(t, gateway, cell_m) for s, t in tables.items()}


def pair_shifts(tables: dict[str, pd.DataFrame], settings: DriftSettings) -> pd.DataFrame:
    """Every ordered pair of sessions and gateway: the first's mean shift against the second's."""
    rows = []
    for gateway in gateway_names(next(iter(tables.values()))):
        windows = _windows(tables, gateway, settings.cell_m)
        for a, b in permutations(tables, 2):
            result = compare(windows[a], windows[b], settings.min_cells)
            rows.append({"gateway": gateway, "session": a, "other": b, "mean_shift_db": result["mean_shift_db"],
                         "mean_shift_se_db": result["mean_shift_se_db"]})
    return pd.DataFrame(rows)


def _against_pool(windows: dict[str, pd.DataFrame], sessions: list[str], gateway: str,
                  settings: DriftSettings, gateway_xyz: tuple[float, float, float] | None) -> list[dict]:
    """Each of `sessions` against the others of `sessions` pooled, for one gateway."""
    rows = []
    for session in sessions:
        others = [windows[s] for s in sessions if s != session]
        pooled = pd.concat(others) if others else windows[session].iloc[:0]
        rows.append({"session": session, "gateway": gateway, "windows_heard": len(windows[session]),
                     **compare(windows[session], pooled, settings.min_cells, gateway_xyz)})
    return rows


def _p_values(rows: pd.DataFrame, dispersion: float) -> pd.DataFrame:
    """The shape and move tests' p-values, and the smaller of both (what sets a session aside)."""
    tested = rows["dof"] > 0
    shape = np.where(tested, stats.chi2.sf(rows["chi2"] / dispersion, rows["dof"].clip(lower=1)), np.nan)
    move = np.where(tested & rows["move_chi2"].notna(), stats.chi2.sf(rows["move_chi2"] / dispersion, 2), np.nan)
    return rows.assign(shape_p=shape, move_p=move, changed_p=np.fmin(shape, move))


def shape_tests(tables: dict[str, pd.DataFrame], settings: DriftSettings,
                positions: Mapping[str, tuple[float, float, float]] | None = None
                ) -> tuple[pd.DataFrame, float, float]:
    """Every session and gateway against the other sessions pooled, with the shape and move tests
    (`positions`: the gateways' surveyed positions); returns the table, the dispersion and the
    per-test level.

    Per gateway, the session that differs most is set aside when a test rejects, and the others
    are compared again without it, until none rejects (as in Rosner's generalized ESD): so a changed
    session does not leak into the others' reference. Of two sessions left, neither can be told from
    the other, and both are flagged or neither.
    """
    sessions = list(tables)
    positions = positions or {}
    windows = {g: _windows(tables, g, settings.cell_m) for g in gateway_names(next(iter(tables.values())))}
    first = pd.DataFrame([r for g, w in windows.items()
                          for r in _against_pool(w, sessions, g, settings, positions.get(g))])
    tested = first["dof"] > 0
    ratio = first.loc[tested, "chi2"] / first.loc[tested, "dof"]
    dispersion = max(float(ratio.median()), 1.0) if len(ratio) else 1.0
    level = settings.significance / max(int(tested.sum()), 1)
    final = []
    for gateway, gateway_windows in windows.items():
        remaining = sessions
        rows = _p_values(first[first["gateway"] == gateway], dispersion)
        while True:
            changed = rows[rows["changed_p"] < level]
            if changed.empty or len(remaining) <= 2:
                final.append(rows)
                break
            worst = changed.loc[changed["changed_p"].idxmin()]
            final.append(rows[rows["session"] == worst["session"]])
            remaining = [s for s in remaining if s != worst["session"]]
            rows = _p_values(pd.DataFrame(_against_pool(gateway_windows, remaining, gateway, settings,
                                                        positions.get(gateway))), dispersion)
    table = pd.concat(final, ignore_index=True).drop(columns="changed_p").sort_values(["session", "gateway"],
                                                                                        kind="stable")
    table["mean_shift_se_db"] *= np.sqrt(dispersion)
    return table.reset_index(drop=True), dispersion, level


def session_table(tables: dict[str, pd.DataFrame], settings: DriftSettings,
                  positions: Mapping[str, tuple[float, float, float]] | None = None) -> tuple[pd.DataFrame, dict]:
    """One row per session and gateway: its comparison with the other sessions, the tests and the
    flag; and the noise model estimated from all of them. `positions`: the gateways' surveyed
    positions, for the move test."""
    table, dispersion, level = shape_tests(tables, settings, positions)
    pairs = pair_shifts(tables, settings).dropna(subset=["mean_shift_db"])
    # a pair's shift is a difference of two sessions' offsets: centred on 0, spread by its MAD about 0
    shift_sd = MAD_TO_SD * float(pairs["mean_shift_db"].abs().median()) if len(pairs) else float("nan")
    pairs["offset_p"] = 2 * stats.norm.sf(
        pairs["mean_shift_db"].abs() / np.hypot(shift_sd, pairs["mean_shift_se_db"] * np.sqrt(dispersion)))
    # Intersection-union test (Berger 1982): an offset only if it differs from every other session.
    table = table.merge(pairs.groupby(["session", "gateway"])["offset_p"].max().reset_index(),
                        on=["session", "gateway"], how="left")
    heard_elsewhere = table.groupby("gateway")["windows_heard"].transform("sum") - table["windows_heard"]
    silent = (table["windows_heard"] == 0) & (heard_elsewhere > 0)
    tests = {"moved": table["move_p"] < level, "shape": table["shape_p"] < level, "offset": table["offset_p"] < level}
    raised = ["+".join(name for name, hit in zip(tests, row) if hit) for row in zip(*tests.values())]
    table["flag"] = np.where(silent, "silent", np.array(raised, dtype=object))
    noise = {"dispersion": round(dispersion, 4), "mean_shift_sd_db": round(shift_sd, 4),
             "tests": int((table["dof"] > 0).sum()), "level_per_test": level}
    return table, noise


def gateway_positions(site: Site) -> dict[str, tuple[float, float, float]]:
    return {g.name: g.position for g in site.gateways if g.position is not None}


def main(windows: list[str], site: str, sessions_csv: str, summary: str, settings: DriftSettings) -> pd.DataFrame:
    """Write the session table and a summary with the noise model and the flags; returns the table.

    It reads the sessions' windows before interpolation: every measured window counts, also those a
    gateway missing for longer than interpolate.max_gap_s keeps out of the dataset (a gateway off
    for a whole session leaves that session no complete window, yet the others' maps still compare)."""
    tables = {}
    for path in windows:
        table = pd.read_parquet(path)
        tables[str(table["session"].iloc[0]) if len(table) else Path(path).stem] = table
    sessions, noise = session_table(tables, settings, gateway_positions(load_site(site)))
    Path(sessions_csv).parent.mkdir(parents=True, exist_ok=True)
    sessions.to_csv(sessions_csv, index=False, float_format="%.6g")
    write_json({
        "cell_m": settings.cell_m, "significance": settings.significance, "sessions": list(tables),
        "noise": noise,
        "flags": sessions.loc[sessions["flag"] != "", ["session", "gateway", "flag", "mean_shift_db",
                                                        "mean_shift_se_db", "offset_p", "chi2", "dof", "shape_p",
                                                        "move_chi2", "move_p"]]
                 .to_dict(orient="records"),
    }, summary)
    return sessions
