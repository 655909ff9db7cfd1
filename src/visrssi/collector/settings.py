"""Load the collector's own YAML settings, validated against settings.schema.yaml with defaults."""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from visrssi.core import config as visrssi_config
from visrssi.core.settings import Block, StepSettings, block
from visrssi.locate.settings import PositionSettings

SCHEMA = Path(__file__).with_name("settings.schema.yaml")


class SettingsError(ValueError):
    """The collector settings file is invalid. The message names the file and the key."""


@dataclass(frozen=True)
class ListenSettings(Block):
    host: str
    port: int


@dataclass(frozen=True)
class LimitSettings(Block):
    max_body_bytes: int
    rate_per_s: float
    burst: int


@dataclass(frozen=True)
class OpenCVSettings(Block):
    device: int | str
    width: int
    height: int
    fps: float


@dataclass(frozen=True)
class RealSenseSettings(Block):
    serial: str | None
    width: int
    height: int
    fps: int


@dataclass(frozen=True)
class TwinCameraSettings(Block):
    raw_dir: str
    session: str
    speed: float


@dataclass(frozen=True)
class CameraSettings(Block):
    """`camera`: the back-end, how frames pair with payloads, and each back-end's own block."""

    backend: str
    mode: str
    jpeg_quality: int
    first_frame_timeout_s: float
    max_frame_age_s: float
    opencv: OpenCVSettings = block(OpenCVSettings)
    realsense: RealSenseSettings = block(RealSenseSettings)
    twin: TwinCameraSettings = block(TwinCameraSettings)


@dataclass(frozen=True)
class CollectorSettings(StepSettings):
    """The service's settings, one field per top-level key of the settings file. `site` and the
    `gateways` are records of site.json (its keys besides the gateways; each gateway with its token),
    kept as the file writes them."""

    raw_dir: str
    session: str | None
    notes: str
    listen: ListenSettings = block(ListenSettings)
    site: Mapping[str, Any]
    gateways: tuple[Mapping[str, Any], ...]
    limits: LimitSettings = block(LimitSettings)
    camera: CameraSettings = block(CameraSettings)
    session_json_every_s: float
    positions: PositionSettings = block(PositionSettings)


def validate(settings: dict[str, Any], source: str = "collector settings") -> dict[str, Any]:
    """Return a validated copy with defaults filled in, or raise SettingsError."""
    try:
        resolved = visrssi_config.validate(settings, visrssi_config.load_schema(SCHEMA))
    except visrssi_config.ConfigError as err:
        raise SettingsError(f"{source}: {err}") from None
    for field in ("mac", "name", "token"):
        repeated = [v for v, n in Counter(g[field] for g in resolved["gateways"]).items() if n > 1]
        if repeated:
            shown = "<hidden>" if field == "token" else repeated[0]
            raise SettingsError(f"{source}: gateways: {field} {shown} is used by more than one gateway")
    positions = resolved["positions"]
    if positions["model"] and not positions["token"]:
        raise SettingsError(f"{source}: positions.token is needed to serve positions.model's positions")
    if positions["token"] in {g["token"] for g in resolved["gateways"]}:
        raise SettingsError(f"{source}: positions.token must not be a gateway's token (readers and gateways "
                            "are told apart by their tokens)")
    return resolved


def load(path: Path | str, overrides: dict[str, Any] | None = None) -> CollectorSettings:
    """Read a settings file, deep-merge command-line overrides, validate."""
    try:
        with open(path) as f:
            settings = yaml.safe_load(f) or {}
    except (OSError, yaml.YAMLError) as err:
        raise SettingsError(f"{path}: cannot read collector settings: {err}") from None
    if not isinstance(settings, dict):
        raise SettingsError(f"{path}: collector settings must be a mapping of keys")
    return CollectorSettings.from_selected(validate(visrssi_config.merge(settings, overrides or {}), source=str(path)))
