"""The survey steps' settings: coverage and the next waypoints.

Apart from the steps' code, which needs pandas: the rule files import these at every Snakemake
start (docs/config.md).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from visrssi.core.settings import StepSettings, config_key


@dataclass(frozen=True)
class CoverageSettings(StepSettings):
    section: ClassVar[str] = "coverage"
    cell_m: float
    thin_windows: int


@dataclass(frozen=True)
class SurveySettings(StepSettings):
    section: ClassVar[str] = "survey"
    waypoints: int
    error_quantile: float
    robot_radius_m: float = config_key("twin.robot.radius_m")
    planner_margin_m: float = config_key("twin.robot.clearance_m")

    @property
    def clearance_m(self) -> float:
        return self.robot_radius_m + self.planner_margin_m
