"""The dataset contract: split names, column names and column order of the dataset tables, and
their writer. The dataset steps and the models import these, so every one spells them the same way.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

import pandas as pd

from visrssi.dataset.io import write_table
from visrssi.dataset.settings import GUARD, PARTS, SPLITS  # noqa: F401 (part of the contract)

# A dataset row is one (session, target beacon, window); `segment` numbers its gap-free run.
KEYS = ["session", "beacon", "t", "segment"]
LABELS = ["x", "y"]
RSSI_PREFIX = "rssi_"


def rssi_columns(gateways: Iterable[str]) -> list[str]:
    return [f"{RSSI_PREFIX}{g}" for g in gateways]


def count_columns(gateways: Iterable[str]) -> list[str]:
    return [f"count_{g}" for g in gateways]


def flag_columns(columns: Iterable[str]) -> list[str]:
    """The provenance flag of each filled column: True where the value was interpolated."""
    return [f"filled_{c}" for c in columns]


def gateway_names(table: pd.DataFrame) -> list[str]:
    """Gateway names in feature-column order, read back from a table's rssi_<gw> columns."""
    return [c[len(RSSI_PREFIX):] for c in table.columns if c.startswith(RSSI_PREFIX)]


def dataset_columns(gateways: list[str]) -> list[str]:
    """Column order of the dataset tables (docs/dataset.md)."""
    rssi = rssi_columns(gateways)
    return KEYS + LABELS + rssi + flag_columns(rssi) + count_columns(gateways) + flag_columns(LABELS)


def write_dataset_table(table: pd.DataFrame, path: Path | str) -> None:
    """A dataset table, its columns in the contract's order."""
    write_table(table[dataset_columns(gateway_names(table))], path)
