"""How a trajectory becomes labels: the settings of the trajectory steps.

Apart from the steps' code, which needs pandas: the rule files import these at every Snakemake
start (docs/config.md).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from visrssi.core.settings import StepSettings, config_key


@dataclass(frozen=True)
class TrajectorySettings(StepSettings):
    """How a trajectory maps to the beacon's position, and the longest gap a position bridges."""

    section: ClassVar[str] = "poses.trajectory"
    beacon_offset_m: tuple[float, float, float]
    clock_offset_s: float
    max_gap_s: float = config_key("poses.max_gap_s")


@dataclass(frozen=True)
class TrajectoryLabelSettings(TrajectorySettings):
    """Also the window width, for labels at the window centres."""

    window_s: float = config_key("window.seconds")
