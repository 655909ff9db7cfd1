"""Radio-map drift between sessions: does the same place sound the same in each session?

Windows stand at the same place when their labels fall in one square cell of side `drift.cell_m`.
Per gateway, each session is compared with the other sessions pooled, cell by cell, over the cells
both visited. Each session's gain moves slowly while it runs (temperature, people, furniture), as
a polynomial in time of degree `drift.trend_degree` about its own offset. Before pooling, each of
the others is moved by its offset and drift (an additive cell + session model fitted to them), so
that these do not vary the pool from cell to cell; the tested session loses its own drift
(fitted against the pool) but keeps its offset:

- d_c, the session's mean RSSI in cell c minus the others', with variance s2/n + s2_o/n_o from the
  pooled within-cell variances (fast fading, the robot's heading);
- the mean shift in dB, the weighted mean of d_c, with its standard error;
- the shape change chi2 = sum over cells of (d_c - mean shift)^2 / var(d_c), on C - 1 degrees of
  freedom: a uniform offset leaves it alone, a moved gateway (louder on one side, quieter on the
  other, little change on average) does not;
- the Bhattacharyya distance between the session's RSSI and the others' in those cells.

**The noise of an unchanged site comes from the data.** Cells visited at different times differ by
more than their within-cell variance (slow gain drift, people), so chi2 / dof is inflated by a
dispersion phi, estimated as the median of chi2 / dof over every (session, gateway) and at least 1,
as in quasi-likelihood; the mean shifts between two sessions spread with the gateways' slow drift,
by a standard deviation estimated from every pair's shift (1.4826 x their median absolute value).
Both medians hold while fewer than half of the (session, gateway) changed. A spread estimated from
a few sessions is itself uncertain, so a shift is read against Student's t rather than the normal,
on the degrees of freedom of that estimate (`offset_dof`): with four sessions and five gateways, a
normal tail flags one session's gain lying 4 spreads out, which a 2-dB drift gives by chance.

**The flags** are tests at a family-wise `drift.significance` over the m (session, gateway) tested
(Bonferroni: each at significance / m). `shape`: chi2 / phi beyond the chi-square quantile; per
gateway the most changed session is then set aside and the others tested again without it, so a
changed session does not leak into their reference. `offset`: the mean shift against every other
session beyond the t quantile (an intersection-union test, Berger 1982: an offset only if it
differs from all of them). `silent`: heard in other sessions but in no window of this one, counted
in the windows before interpolation (a gateway off for a whole session leaves that session no
complete window to test, yet only that gateway is silent). With
two sessions the two cannot be told apart: neither loses its drift (a pool of one cannot level it),
each is the other's mirror, and both carry the same flags.
"""

from __future__ import annotations

from pathlib import Path
from itertools import permutations

import numpy as np
import pandas as pd
from scipy import sparse, stats
from scipy.sparse.linalg import lsqr

from visrssi.dataset.contract import flag_columns, gateway_names, rssi_columns
from visrssi.dataset.io import write_json
from visrssi.dataset.split import bhattacharyya
from visrssi.dataset.settings import DriftSettings

MAD_TO_SD = 1.4826  # MAD of a normal sample times this estimates its standard deviation
MAD_EFFICIENCY = 0.37  # Gaussian efficiency of the MAD (Rousseeuw and Croux, JASA 88(424), 1993)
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


def heard(table: pd.DataFrame, gateway: str, cell_m: float) -> pd.DataFrame:
    """The labelled windows in which `gateway` was measured (not interpolated), with their cell."""
    column = rssi_columns([gateway])[0]
    keep = table[column].notna() & table["x"].notna() & table["y"].notna()
    flag = flag_columns([column])[0]
    if flag in table:
        keep &= ~table[flag].astype(bool)
    windows = table.loc[keep, ["t", "x", "y", column]].rename(columns={column: "rssi"})
    i, j = np.floor(windows["x"] / cell_m).astype(np.int64), np.floor(windows["y"] / cell_m).astype(np.int64)
    return windows.assign(cell=i * 1_000_003 + j)


def cell_means(windows: pd.DataFrame) -> tuple[pd.DataFrame, float]:
    """Per cell: windows and mean RSSI; and the pooled within-cell variance (NaN if no cell has two)."""
    cells = windows.groupby("cell")["rssi"].agg(n="size", mean="mean", var="var")
    squares = float((cells["var"].fillna(0.0) * (cells["n"] - 1)).sum())
    dof = int((cells["n"] - 1).sum())
    return cells[["n", "mean"]], squares / dof if dof > 0 else float("nan")


def bhattacharyya_distance(a_db: np.ndarray, b_db: np.ndarray) -> float:
    """-ln of the Bhattacharyya coefficient of two RSSI samples' 1-dB histograms."""
    lo, hi = np.floor(min(a_db.min(), b_db.min())), np.ceil(max(a_db.max(), b_db.max()))
    edges = np.arange(lo, hi + 2 * RSSI_BIN_DB, RSSI_BIN_DB)
    p, _ = np.histogram(a_db, edges)
    q, _ = np.histogram(b_db, edges)
    return float(-np.log(max(float(bhattacharyya(p, q)), 1e-12)))


def compare(here: pd.DataFrame, others: pd.DataFrame, min_cells: int) -> dict:
    """One session's windows of a gateway against the other sessions' (pooled), cell by cell."""
    empty = {"cells": 0, "mean_shift_db": np.nan, "mean_shift_se_db": np.nan, "chi2": np.nan, "dof": 0,
             "bhattacharyya_distance": np.nan}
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


def time_terms(t: np.ndarray, degree: int) -> np.ndarray:
    """Powers 1..degree of the session's time scaled to [-1, 1]: its slow gain drift as a polynomial."""
    t = np.asarray(t, dtype=np.float64)
    span = t.max() - t.min() if len(t) else 0.0
    u = 2.0 * (t - t.min()) / span - 1.0 if span > 0 else np.zeros_like(t)
    return np.column_stack([u ** k for k in range(1, degree + 1)]) if degree else np.empty((len(t), 0))


def session_levels(windows: dict[str, pd.DataFrame], degree: int) -> dict[str, np.ndarray]:
    """Each session's level at each of its windows in the additive model rssi = cell level + session
    offset + session drift (a polynomial in time of `degree`), by least squares (scipy's sparse LSQR),
    centred so that the windows' mean offset is 0."""
    names = list(windows)
    table = pd.concat([w.assign(session=s) for s, w in windows.items()], ignore_index=True)
    if table.empty:
        return {s: np.zeros(len(w)) for s, w in windows.items()}
    n = len(table)
    rows = np.arange(n)
    cell = pd.factorize(table["cell"])[0]
    session = pd.Categorical(table["session"], categories=names).codes
    blocks = [sparse.csr_matrix((np.ones(n), (rows, cell))),
              sparse.csr_matrix((np.ones(n), (rows, session)), shape=(n, len(names)))]
    terms = np.zeros((n, len(names) * degree))
    for k, name in enumerate(names):
        mine = session == k
        terms[mine, k * degree:(k + 1) * degree] = time_terms(table.loc[mine, "t"].to_numpy(), degree)
    blocks.append(sparse.csr_matrix(terms))
    solution = lsqr(sparse.hstack(blocks).tocsr(), table["rssi"].to_numpy(np.float64), atol=1e-10, btol=1e-10)[0]
    offsets = solution[cell.max() + 1:cell.max() + 1 + len(names)]
    offsets -= offsets[session].mean()
    slopes = solution[cell.max() + 1 + len(names):].reshape(len(names), degree)
    return {name: offsets[k] + time_terms(windows[name]["t"].to_numpy(), degree) @ slopes[k]
            for k, name in enumerate(names)}


def levelled_pool(windows: dict[str, pd.DataFrame], degree: int) -> pd.DataFrame:
    """The sessions' windows pooled, each moved by its own gain offset and drift to one level:
    sessions heard louder or quieter throughout (a gateway's gain, a body in the way) would otherwise
    make the pool's cell means depend on which session visited which cell, which looks like a change
    of shape to the session tested against them."""
    levels = session_levels(windows, degree)
    return pd.concat([w.assign(rssi=w["rssi"] - levels[s]) for s, w in windows.items()])


def without_own_drift(here: pd.DataFrame, pooled: pd.DataFrame, degree: int) -> pd.DataFrame:
    """The tested session's windows less its own drift, fitted against the pool's cell means (its
    offset stays: the mean shift is reported and tested)."""
    if not degree or here.empty or pooled.empty:
        return here
    reference = pooled.groupby("cell")["rssi"].mean()
    shared = here["cell"].isin(reference.index).to_numpy()
    if shared.sum() <= degree + 1:
        return here
    terms = time_terms(here["t"].to_numpy(), degree)
    residual = here["rssi"].to_numpy(np.float64)[shared] - reference.loc[here.loc[shared, "cell"]].to_numpy()
    coefficients = np.linalg.lstsq(np.column_stack([np.ones(shared.sum()), terms[shared]]), residual, rcond=None)[0]
    return here.assign(rssi=here["rssi"] - terms @ coefficients[1:])


def _against_pool(windows: dict[str, pd.DataFrame], sessions: list[str], gateway: str,
                  settings: DriftSettings) -> list[dict]:
    """Each of `sessions` against the others of `sessions` pooled at one level, for one gateway."""
    rows = []
    # Against one other session, a drift in time cannot be told from the two walks' places (a pool of
    # one has no second session in the same cells), and each must be the other's mirror: both as measured.
    degree = settings.trend_degree if len(sessions) > 2 else 0
    for session in sessions:
        others = {s: windows[s] for s in sessions if s != session}
        pooled = levelled_pool(others, degree) if others else windows[session].iloc[:0]
        result = compare(without_own_drift(windows[session], pooled, degree), pooled, settings.min_cells)
        # the drift's coefficients were fitted to the same cells: fewer degrees of freedom are left
        result["dof"] = max(result["dof"] - degree, 0)
        rows.append({"session": session, "gateway": gateway, "windows_heard": len(windows[session]), **result})
    return rows


def _shape_p(rows: pd.DataFrame, dispersion: float) -> np.ndarray:
    return np.where(rows["dof"] > 0, stats.chi2.sf(rows["chi2"] / dispersion, rows["dof"].clip(lower=1)), np.nan)


def shape_tests(tables: dict[str, pd.DataFrame], settings: DriftSettings) -> tuple[pd.DataFrame, float, float]:
    """Every session and gateway against the other sessions pooled, with the shape test; returns the
    table, the dispersion and the per-test level.

    Per gateway, the session that differs most is set aside when its test rejects, and the others
    are compared again without it, until none rejects (as in Rosner's generalized ESD): so a changed
    session does not leak into the others' reference. Of two sessions left, neither can be told from
    the other, and both are flagged or neither.
    """
    sessions = list(tables)
    windows = {g: _windows(tables, g, settings.cell_m) for g in gateway_names(next(iter(tables.values())))}
    first = pd.DataFrame([r for g, w in windows.items() for r in _against_pool(w, sessions, g, settings)])
    tested = first["dof"] > 0
    ratio = first.loc[tested, "chi2"] / first.loc[tested, "dof"]
    dispersion = max(float(ratio.median()), 1.0) if len(ratio) else 1.0
    level = settings.significance / max(int(tested.sum()), 1)
    final = []
    for gateway, gateway_windows in windows.items():
        remaining = sessions
        rows = first[first["gateway"] == gateway].assign(shape_p=lambda t: _shape_p(t, dispersion))
        while True:
            changed = rows[rows["shape_p"] < level]
            if changed.empty or len(remaining) <= 2:
                final.append(rows)
                break
            worst = changed.loc[changed["shape_p"].idxmin()]
            final.append(rows[rows["session"] == worst["session"]])
            remaining = [s for s in remaining if s != worst["session"]]
            rows = pd.DataFrame(_against_pool(gateway_windows, remaining, gateway, settings))
            rows["shape_p"] = _shape_p(rows, dispersion)
    table = pd.concat(final, ignore_index=True).sort_values(["session", "gateway"], kind="stable")
    table["mean_shift_se_db"] *= np.sqrt(dispersion)
    return table.reset_index(drop=True), dispersion, level


def windows_heard(windows: dict[str, pd.DataFrame]) -> pd.DataFrame:
    """Per session and gateway: the windows (before interpolation) in which the gateway was measured."""
    return pd.DataFrame([{"session": s, "gateway": g, "windows_heard": int(t[rssi_columns([g])[0]].notna().sum())}
                         for s, t in windows.items() for g in gateway_names(t)])


def offset_dof(sessions: int, gateways: int) -> float:
    """Degrees of freedom of the offset spread: per gateway, `sessions` - 1 independent level
    contrasts, times the MAD's Gaussian efficiency (a MAD of n values estimates a spread about as
    well as a standard deviation of 0.37 n)."""
    return MAD_EFFICIENCY * gateways * max(sessions - 1, 1)


def session_table(tables: dict[str, pd.DataFrame], settings: DriftSettings,
                  windows: dict[str, pd.DataFrame] | None = None) -> tuple[pd.DataFrame, dict]:
    """One row per session and gateway: its comparison with the other sessions, both tests and the
    flag; and the noise model estimated from all of them. `windows`, the sessions' windows before
    interpolation, count where each gateway was heard (else the filled `tables` do)."""
    table, dispersion, level = shape_tests(tables, settings)
    if windows is not None:
        table = table.drop(columns="windows_heard").merge(windows_heard(windows), on=["session", "gateway"], how="left")
    pairs = pair_shifts(tables, settings).dropna(subset=["mean_shift_db"])
    # a pair's shift is a difference of two sessions' offsets: centred on 0, spread by its MAD about 0
    shift_sd = MAD_TO_SD * float(pairs["mean_shift_db"].abs().median()) if len(pairs) else float("nan")
    pairs["offset_p"] = 2 * stats.t.sf(
        pairs["mean_shift_db"].abs() / np.hypot(shift_sd, pairs["mean_shift_se_db"] * np.sqrt(dispersion)),
        offset_dof(len(tables), pairs["gateway"].nunique()))
    # Intersection-union test (Berger 1982): an offset only if it differs from every other session.
    table = table.merge(pairs.groupby(["session", "gateway"])["offset_p"].max().reset_index(),
                        on=["session", "gateway"], how="left")
    heard_elsewhere = table.groupby("gateway")["windows_heard"].transform("sum") - table["windows_heard"]
    silent = (table["windows_heard"] == 0) & (heard_elsewhere > 0)
    shape, offset = table["shape_p"] < level, table["offset_p"] < level
    table["flag"] = np.select([silent, shape & offset, shape, offset], ["silent", "shape+offset", "shape", "offset"],
                              default="")
    noise = {"dispersion": round(dispersion, 4), "mean_shift_sd_db": round(shift_sd, 4),
             "tests": int((table["dof"] > 0).sum()), "level_per_test": level}
    return table, noise


def _by_session(paths: list[str]) -> dict[str, pd.DataFrame]:
    tables = {}
    for path in paths:
        table = pd.read_parquet(path)
        tables[str(table["session"].iloc[0]) if len(table) else Path(path).stem] = table
    return tables


def main(filled: list[str], windows: list[str], sessions_csv: str, summary: str, settings: DriftSettings
         ) -> pd.DataFrame:
    """Write the session table and a summary with the noise model and the flags; returns the table."""
    tables = _by_session(filled)
    sessions, noise = session_table(tables, settings, _by_session(windows))
    Path(sessions_csv).parent.mkdir(parents=True, exist_ok=True)
    sessions.to_csv(sessions_csv, index=False, float_format="%.6g")
    write_json({
        "cell_m": settings.cell_m, "significance": settings.significance, "sessions": list(tables),
        "noise": noise,
        "flags": sessions.loc[sessions["flag"] != "", ["session", "gateway", "flag", "mean_shift_db",
                                                        "mean_shift_se_db", "offset_p", "chi2", "dof", "shape_p"]]
                 .to_dict(orient="records"),
    }, summary)
    return sessions
