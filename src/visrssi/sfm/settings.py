"""The settings of each SfM step, read from the `keyframes`, `sfm`, `align` and `poses` sections.

No pycolmap here: the rule files read the key lists at every Snakemake start.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from visrssi.core.settings import StepSettings, config_key, nested
from visrssi.trajectory.settings import TrajectoryLabelSettings


@dataclass(frozen=True)
class KeyframeSettings(StepSettings):
    section: ClassVar[str] = "keyframes"
    select: str
    interval_s: float
    min_flow_px: float
    max_interval_s: float


@dataclass(frozen=True)
class FeatureSettings(StepSettings):
    """No `deterministic`: the step uses every core, and its database does not depend on the threads."""

    section: ClassVar[str] = "sfm"
    max_num_features: int
    first_octave: int
    others: str = config_key("keyframes.others")


@dataclass(frozen=True)
class MatchSettings(StepSettings):
    """No `deterministic`: the step uses every core, and its database does not depend on the threads."""

    section: ClassVar[str] = "sfm"
    matcher: str
    overlap: int
    reference_pairs: int
    loop_pairs: int
    vocabulary_words: int
    seed: int
    others: str = config_key("keyframes.others")


@dataclass(frozen=True)
class AlignSettings(StepSettings):
    section: ClassVar[str] = "align"
    min_common_images: int
    max_error_m: float
    max_outlier_fraction: float
    max_speed_m_s: float
    min_kept_fraction: float
    planar_prior: bool


@dataclass(frozen=True)
class MapSettings(StepSettings):
    """`sfm.fallback` judges a model by the alignment's check, so the map step holds its settings,
    and by the gaps the poses step bridges (`poses.max_gap_s`)."""

    section: ClassVar[str] = "sfm"
    mapper: str
    global_above: int
    chunk_images: int
    chunk_overlap: int
    min_registered_fraction: float
    seed: int
    deterministic: bool
    fallback: bool
    others: str = config_key("keyframes.others")
    max_gap_s: float = config_key("poses.max_gap_s")
    align: AlignSettings = nested(AlignSettings)


@dataclass(frozen=True)
class PoseSettings(StepSettings):
    """The gap SfM poses bridge, the labels' self-checks (`flags.py`: the alignment's speed and
    error bounds among them), and how a session labelled by its own trajectory is read."""

    section: ClassVar[str] = "poses"
    max_gap_s: float
    max_off_floor_m: float
    min_points: int
    max_reprojection_px: float
    max_speed_m_s: float = config_key("align.max_speed_m_s")
    max_error_m: float = config_key("align.max_error_m")
    trajectory: TrajectoryLabelSettings = nested(TrajectoryLabelSettings)
