"""Sequence windows over the dataset tables: sample i sees the rows of its segment ending at i."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from visrssi.dataset.contract import KEYS, LABELS, RSSI_PREFIX


class DatasetError(ValueError):
    """A dataset table cannot be turned into model inputs."""


@dataclass(frozen=True)
class Windows:
    """Model inputs for one split: `features` is (samples, steps, gateways), `labels` (samples, 2) m."""

    features: np.ndarray
    labels: np.ndarray
    keys: pd.DataFrame  # session, beacon, t, segment of each sample, in sample order

    def __len__(self) -> int:
        return len(self.labels)

    def subset(self, rows: np.ndarray) -> "Windows":
        return Windows(self.features[rows], self.labels[rows], self.keys.iloc[rows].reset_index(drop=True))


def gateway_columns(table: pd.DataFrame) -> list[str]:
    """The z-scored RSSI columns, in table order (which is site.json order)."""
    columns = [c for c in table.columns if c.startswith(RSSI_PREFIX)]
    if not columns:
        raise DatasetError(f"no '{RSSI_PREFIX}<gateway>' columns in the dataset table; "
                           "rebuild results/normalized/ (see docs/dataset.md)")
    return columns


def step_seconds(table: pd.DataFrame) -> float:
    """The time step between consecutive rows of a segment (1 s for the default window)."""
    steps = table.groupby("segment", sort=False)["t"].diff().dropna()
    if steps.empty:
        return 1.0
    return float(steps.median()) / 1e9


def window_rows(window_s: float, step_s: float) -> int:
    return max(1, int(round(window_s / step_s)))


def build_windows(table: pd.DataFrame, window_s: float, step_s: float | None = None) -> Windows:
    """One sample per row: the `window_s` seconds of rows ending at that row, inside its segment.

    Rows near a segment's start have less history; their window repeats the segment's first row,
    so every model predicts every row and all models are scored on the same test samples.
    """
    missing = [c for c in LABELS + KEYS if c not in table.columns]
    if missing:
        raise DatasetError(f"dataset table lacks columns {missing}; rebuild results/normalized/")
    columns = gateway_columns(table)
    table = table.sort_values(["segment", "t"], kind="stable").reset_index(drop=True)
    values = table[columns].to_numpy(np.float32)
    if not np.isfinite(values).all():
        raise DatasetError("dataset RSSI columns hold NaN or inf; the normalize stage must fill them")
    steps = window_rows(window_s, step_s if step_s is not None else step_seconds(table))
    segment = table["segment"].to_numpy()
    row = np.arange(len(table))
    is_start = np.r_[True, segment[1:] != segment[:-1]] if len(table) else np.zeros(0, bool)
    segment_start = np.maximum.accumulate(np.where(is_start, row, 0)) if len(table) else row
    history = row[:, None] - (steps - 1) + np.arange(steps)[None, :]
    history = np.maximum(history, segment_start[:, None])
    return Windows(features=values[history], labels=table[LABELS].to_numpy(np.float32),
                   keys=table[KEYS].copy())


def segment_share(table: pd.DataFrame, percent: float, seed: int) -> pd.DataFrame:
    """`percent` % of the rows as whole segments in a seeded order, the last one cut short, for the
    training-size ablation.

    The shares are nested (a larger one holds the smaller) and, in expectation, spread over the walk
    as the whole table is, so they differ in the amount of data only. A prefix in time would also
    change where train has been (on the default run the first half of train is all of s01), and each
    share's windows keep their segment's history."""
    ordered = table.sort_values(["segment", "t"], kind="stable")
    keep = int(round(len(ordered) * percent / 100.0))
    segments = ordered["segment"].unique()
    order = np.random.default_rng(seed).permutation(len(segments))
    rank = pd.Series(np.argsort(order), index=segments)  # each segment's place in the drawn order
    drawn = ordered.assign(_rank=ordered["segment"].map(rank).to_numpy())
    drawn = drawn.sort_values(["_rank", "t"], kind="stable")
    return drawn.iloc[:keep].drop(columns="_rank").sort_values(["segment", "t"], kind="stable")
