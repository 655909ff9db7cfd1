"""The parse step's settings.

Apart from the steps' code, which needs pandas: the rule files import these at every Snakemake
start (docs/config.md).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from visrssi.core.settings import StepSettings


@dataclass(frozen=True)
class ParseSettings(StepSettings):
    section: ClassVar[str] = "parse"
    rssi_min_dbm: int
    rssi_max_dbm: int
    session_slack_s: float
