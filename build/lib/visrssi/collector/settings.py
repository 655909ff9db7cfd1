"""Load the collector's own YAML settings, validated against settings.schema.yaml with defaults."""

from __future__ import annotations

from collections import Counter
from pathlib import Path
from typing import Any

import yaml

from visrssi import config as visrssi_config

SCHEMA = Path(__file__).with_name("settings.schema.yaml")


class SettingsError(ValueError):
    """The collector settings file is invalid. The message names the file and the key."""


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
    return resolved


def load(path: Path | str, overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    """Read a settings file, deep-merge command-line overrides, validate."""
    try:
        with open(path) as f:
            settings = yaml.safe_load(f) or {}
    except (OSError, yaml.YAMLError) as err:
        raise SettingsError(f"{path}: cannot read collector settings: {err}") from None
    if not isinstance(settings, dict):
        raise SettingsError(f"{path}: collector settings must be a mapping of keys")
    return validate(visrssi_config.merge(settings, overrides or {}), source=str(path))
