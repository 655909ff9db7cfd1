"""The twin's settings: what the site reads, and what a session reads (no heavy imports: the rule
files read the key lists at every Snakemake start)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

from visrssi.core.settings import Block, StepSettings, block


@dataclass(frozen=True)
class CameraSettings(Block):
    """`twin.camera`: the rendered images."""

    width: int
    height: int
    hfov_deg: float
    texels_per_m: float


@dataclass(frozen=True)
class DegradeSettings(Block):
    """`twin.degrade`: what a real camera does to an image (docs/twin.md)."""

    enabled: bool
    exposure_time_s: float
    vibration_px: float
    defocus_px: float
    read_noise: float
    shot_noise: float
    exposure_drift_ev: float
    exposure_tau_s: float
    auto_exposure: float
    white_balance_drift: float
    vignetting: float
    radial_k1: float
    jpeg_quality: int


@dataclass(frozen=True)
class PatrolSettings(Block):
    """`twin.robot.patrol`: the loop of stops a patrolling robot drives."""

    waypoints: int
    jitter_m: float
    detour_prob: float
    pause_prob: float
    pause_s: tuple[float, float]


@dataclass(frozen=True)
class RobotSettings(Block):
    """`twin.robot`: how the robot walks and where its camera sits."""

    walk: str
    patrol: PatrolSettings = block(PatrolSettings)
    speed_min_m_s: float
    speed_max_m_s: float
    max_turn_rate_deg_s: float
    max_turn_accel_deg_s2: float
    radius_m: float
    clearance_m: float
    lookahead_m: float
    explore_scale_m: float
    turn_speed_m_s: float
    camera_forward_m: float


@dataclass(frozen=True)
class WallLossSettings(Block):
    light: float
    heavy: float


@dataclass(frozen=True)
class RadioSettings(Block):
    """`twin.radio`: the BLE channel, the gateways' clocks and uploads (docs/twin.md has each source)."""

    rssi_1m_dbm: float
    rssi_1m_spread_db: float
    tx_power_spread_db: float
    path_loss_exponent: tuple[float, float]
    wall_loss_db: WallLossSettings = block(WallLossSettings)
    shadowing_sigma_db: float
    shadowing_decorrelation_m: float
    drift_sigma_db: float
    drift_tau_s: float
    rician_k_db: float
    channel_offset_sigma_db: float
    heading_loss_db: float
    sensitivity_dbm: float
    loss_base: float
    loss_d50_m: float
    loss_width_m: float
    interference_noise_db: float
    interference_loss: float
    adv_delay_max_ms: float
    clock_offset_sigma_s: float
    clock_drift_ppm: float
    upload_interval_s: float
    upload_jitter_s: float
    duplicate_filter: bool
    latency_median_s: float
    missed_upload_prob: float
    dropout_rate_per_h: float
    dropout_mean_s: float


@dataclass(frozen=True)
class TwinSiteSettings(StepSettings):
    """The twin keys the site (site.json, reference images) reads."""

    section: ClassVar[str] = "twin"
    seed: int
    world: str
    world_overrides: Mapping[str, Any]  # a partial world file, merged over the world's (twin/world.py)
    camera: CameraSettings = block(CameraSettings)
    degrade: DegradeSettings = block(DegradeSettings)


@dataclass(frozen=True)
class TwinSessionSettings(TwinSiteSettings):
    """Every twin key a session reads: all but `twin.sessions`, so adding sessions changes no old one."""

    duration_s: float
    camera_hz: float
    render: bool
    robot: RobotSettings = block(RobotSettings)
    radio: RadioSettings = block(RadioSettings)
    changes: tuple  # twin.changes: every session's, each session applies its own
