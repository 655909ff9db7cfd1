"""The survey steps' settings: coverage and the next waypoints.

They live apart from the steps' code, which imports numpy, pandas and scipy: the rule files
import these classes at every Snakemake start (each `dvc repro` stage's too), and a settings class
needs only the standard library.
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
