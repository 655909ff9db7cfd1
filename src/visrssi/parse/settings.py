"""The parse step's settings.

They live apart from the steps' code, which imports numpy, pandas and scipy: the rule files
import these classes at every Snakemake start (each `dvc repro` stage's too), and a settings class
needs only the standard library.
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
