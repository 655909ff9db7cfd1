"""Fill short gaps in the windows, linearly in time, and keep a flag per filled cell.

A gap is the time between the measured values on either side of a run of missing cells; it is
bridged only when that is at most `max_gap_s`. Nothing is extrapolated past the first or last
measured value of a beacon's series, and measured cells are never touched. Rows that stay
incomplete are dropped and counted by reason; `segment` numbers the runs of kept rows with no
dropped row inside, so sequence windows never span a gap.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import pandas as pd

from visrssi.dataset.contract import LABELS, flag_columns, gateway_names, rssi_columns
from visrssi.dataset.io import write_json, write_table
from visrssi.dataset.settings import InterpolateSettings

log = logging.getLogger(__name__)

NO_LABEL = "no_label"
NO_RSSI = "no_rssi"


@dataclass
class FillResult:
    table: pd.DataFrame
    report: dict


def fill_gaps(values: np.ndarray, t: np.ndarray, series: np.ndarray, max_gap_ns: int
              ) -> tuple[np.ndarray, np.ndarray]:
    """Linear fill of NaN cells in `values` (rows x columns), within each series.

    Rows must be sorted by (series, t). Returns the filled values and the mask of filled cells.
    """
    n = len(values)
    if n == 0:
        return values.copy(), np.zeros(values.shape, dtype=bool)
    rows = np.arange(n)[:, None]
    measured = ~np.isnan(values)
    prev = np.maximum.accumulate(np.where(measured, rows, -1), axis=0)
    nxt = np.minimum.accumulate(np.where(measured, rows, n)[::-1], axis=0)[::-1]
    bounded = (prev >= 0) & (nxt < n)
    p, q = np.clip(prev, 0, n - 1), np.clip(nxt, 0, n - 1)
    same_series = (series[p] == series[:, None]) & (series[q] == series[:, None])
    span = t[q] - t[p]
    fill = ~measured & bounded & same_series & (span <= max_gap_ns)
    frac = np.divide((t[:, None] - t[p]).astype(np.float64), span, out=np.zeros(span.shape), where=span > 0)
    v_p = np.take_along_axis(values, p, axis=0)
    v_q = np.take_along_axis(values, q, axis=0)
    filled = np.where(fill, v_p + frac * (v_q - v_p), values)
    return filled, fill


def fill_session(windows: pd.DataFrame, settings: InterpolateSettings, labelled: bool = True) -> FillResult:
    """The filled table of one session (docs/artifacts.md) and a report of what was filled and dropped.

    `labelled=False` (locating a session without poses) fills and checks the RSSI columns only.
    """
    windows = windows.sort_values(["beacon", "t"], kind="stable").reset_index(drop=True)
    rssi = rssi_columns(gateway_names(windows))
    labels = LABELS if labelled else []
    columns = rssi + labels
    series = pd.factorize(windows["beacon"])[0]
    t = windows["t"].to_numpy(dtype=np.int64)
    values, filled = fill_gaps(windows[columns].to_numpy(dtype=np.float64), t, series,
                               int(round(settings.max_gap_s * 1e9)))
    table = windows.copy()
    for i, c in enumerate(columns):
        table[c] = values[:, i].astype(windows[c].dtype)
    table[flag_columns(columns)] = filled

    no_label = np.isnan(values[:, len(rssi):]).any(axis=1)
    no_rssi = np.isnan(values[:, :len(rssi)]).any(axis=1) & ~no_label
    keep = ~(no_label | no_rssi)
    # A segment starts at each kept row whose predecessor was dropped or belongs to another beacon.
    starts = keep & np.r_[True, ~keep[:-1] | (series[1:] != series[:-1])]
    table["segment"] = np.cumsum(starts) - 1
    table = table[keep].reset_index(drop=True)

    report = {
        "session": str(windows["session"].iloc[0]) if len(windows) else None,
        "windows": len(windows),
        "kept": int(keep.sum()),
        "dropped": {NO_LABEL: int(no_label.sum()), NO_RSSI: int(no_rssi.sum())},
        "unfilled_cells_in_dropped_rows": {c: int(np.isnan(values[~keep, i]).sum()) for i, c in enumerate(columns)},
        "filled_cells": {c: int(filled[keep, i].sum()) for i, c in enumerate(columns)},
        "segments": int(starts.sum()),
        "windows_per_beacon": int(len(np.unique(t))),
    }
    return FillResult(table=table, report=report)


def main(windows: str, output: str, report: str, settings: InterpolateSettings) -> None:
    result = fill_session(pd.read_parquet(windows), settings)
    log.info("%s: kept %d of %d windows, dropped %s", result.report["session"], result.report["kept"],
             result.report["windows"], result.report["dropped"])
    write_table(result.table, output)
    write_json(result.report, report)
