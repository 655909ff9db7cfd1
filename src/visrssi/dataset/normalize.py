"""Z-score the RSSI columns with statistics from the training split only.

`norm.json` keeps the column order with each column's mean and std, so inference can apply the
same transform to new readings. Labels stay in metres.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pandas as pd

from visrssi.dataset.contract import gateway_names, rssi_columns, write_dataset_table
from visrssi.dataset.io import write_json


class NormalizeError(ValueError):
    """The tables cannot be normalised; the message names the column or split."""


def fit(train: pd.DataFrame) -> dict:
    """Mean and std (population) per rssi_<gw> column of the training rows."""
    columns = rssi_columns(gateway_names(train))
    if train.empty:
        raise NormalizeError("the train split is empty; check split.fractions and results/dataset/split.json")
    values = train[columns].to_numpy(dtype=np.float64)
    if np.isnan(values).any():
        raise NormalizeError("the train split holds NaN RSSI; the interpolate step must drop those rows")
    std = values.std(axis=0)
    # A gateway that reads the same value on every training row carries no information: scale 1.
    std = np.where(std > 0, std, 1.0)
    return {"columns": columns, "source": "train", "rows": len(train),
            "mean": dict(zip(columns, values.mean(axis=0).round(9).tolist())),
            "std": dict(zip(columns, std.round(9).tolist()))}


def _statistics(norm: Mapping, columns: list[str]) -> tuple[np.ndarray, np.ndarray]:
    return np.array([norm["mean"][c] for c in columns]), np.array([norm["std"][c] for c in columns])


def apply(table: pd.DataFrame, norm: dict, split: str = "table") -> pd.DataFrame:
    """A copy of `table` with the norm's columns z-scored as float32; refuses to emit NaN."""
    columns = norm["columns"]
    mean, std = _statistics(norm, columns)
    z = (table[columns].to_numpy(dtype=np.float64) - mean) / std
    if np.isnan(z).any():
        bad = [c for c, has in zip(columns, np.isnan(z).any(axis=0)) if has]
        raise NormalizeError(f"{split}: NaN in {', '.join(bad)} after normalising; no NaN may reach a model")
    out = table.copy()
    out[columns] = z.astype(np.float32)
    return out


def to_dbm(zscores: np.ndarray, columns: list[str], norm: Mapping) -> np.ndarray:
    """Undo `apply` on RSSI values: z-scores of `columns` (last axis) back to dBm."""
    mean, std = _statistics(norm, columns)
    return zscores.astype(np.float64) * std + mean


def main(inputs: Mapping[str, str], outputs: Mapping[str, str], norm_path: str) -> None:
    """Fit on inputs["train"], apply to every split, write the normalised tables and norm.json."""
    norm = fit(pd.read_parquet(inputs["train"]))
    for name, path in inputs.items():
        write_dataset_table(apply(pd.read_parquet(path), norm, name), outputs[name])
    write_json(norm, norm_path)
