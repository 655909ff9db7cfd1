"""The twin's settings: what the site reads, and what a session reads (no heavy imports: the rule
files read the key lists at every Snakemake start)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

from visrssi.core.settings import StepSettings


@dataclass(frozen=True)
class TwinSiteSettings(StepSettings):
    """The twin keys the site (site.json, reference images) reads."""

    section: ClassVar[str] = "twin"
    seed: int
    world: str
    world_overrides: Mapping[str, Any]
    camera: Mapping[str, Any]
    degrade: Mapping[str, Any]


@dataclass(frozen=True)
class TwinSessionSettings(TwinSiteSettings):
    """Every twin key a session reads: all but `twin.sessions`, so adding sessions changes no old one."""

    duration_s: float
    camera_hz: float
    render: bool
    robot: Mapping[str, Any]
    radio: Mapping[str, Any]
    changes: tuple  # twin.changes: every session's, each session applies its own
