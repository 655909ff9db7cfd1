"""The settings of the pretraining stages (no heavy imports: the rule files read the key lists).

`pretrain` (docs/models.md, "Pretraining on a twin of the recorded site"): with `source: recorded`
the radio model is fitted to the recording's training windows (`PretrainFitSettings`), walks over a
twin of the site sample windows with it (`PretrainSampleSettings`), and every network trains on those
before it trains on the recording (`PretrainTrainSettings`, part of each model job's training).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from visrssi.core.settings import StepSettings, block, config_key, nested
from visrssi.dataset.settings import InterpolateSettings, WindowSettings
from visrssi.twin.settings import RadioSettings, RobotSettings

SOURCES = ("path_loss", "gaussian_process")


@dataclass(frozen=True)
class PretrainFitSettings(StepSettings):
    """What the radio fit reads: where the beacon rides and how many windows the radio map's
    Gaussian process may fit (its cost grows with the cube of that)."""

    section: ClassVar[str] = "pretrain"
    beacon_height_m: float
    map_max_samples: int
    seed: int


@dataclass(frozen=True)
class PretrainSampleSettings(StepSettings):
    """What the sampling reads: the walks, the pretraining source, the twin's robot and the parts
    of its radio the fit does not give (packet loss, uploads, sensitivity), and the window step's
    settings, so the twin's windows are made as the recording's were."""

    section: ClassVar[str] = "pretrain"
    source: str
    walks: int
    walk_duration_s: float
    walk: str
    advertising_interval_ms: float
    beacon_height_m: float
    seed: int
    robot: RobotSettings = block(RobotSettings, "twin.robot")
    radio: RadioSettings = block(RadioSettings, "twin.radio")
    window: WindowSettings = nested(WindowSettings)
    interpolate: InterpolateSettings = nested(InterpolateSettings)


@dataclass(frozen=True)
class PretrainTrainSettings(StepSettings):
    """How a network pretrains: for at most `max_epochs` on the twin's windows, stopped by `patience`
    on the recording's val split, before its usual training on the recording."""

    section: ClassVar[str] = "pretrain"
    enabled: bool
    max_epochs: int
    patience: int
    source_kind: str = config_key("source")

    @property
    def active(self) -> bool:
        """Pretraining applies to recorded data only: a twin build has its own volume."""
        return self.enabled and self.source_kind == "recorded"
