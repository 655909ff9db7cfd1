"""Column names shared by every dataset table, so each step spells them the same way."""

from __future__ import annotations

from collections.abc import Iterable

import pandas as pd

KEYS = ["session", "beacon", "t"]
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
