"""A twin world's description: the YAML file found by name or path, merged with the config's
overrides and checked against `world.schema.yaml`; and the check of `twin.changes` against it.

Apart from the world's geometry (visrssi.twin.world, which needs numpy): the Snakefile checks the
changes at every start.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Iterable, Mapping

import yaml

from visrssi.core.config import ConfigError, load_schema, merge, validate
from visrssi.twin import changes as site_changes

WORLDS_DIR = Path(__file__).parent / "worlds"
SCHEMA = Path(__file__).with_name("world.schema.yaml")


class WorldError(ValueError):
    """The world description is inconsistent; the message names the world and the entry."""


def world_spec(spec: Mapping[str, Any], source: str) -> dict:
    """A world description checked against world.schema.yaml, with its defaults filled in."""
    try:
        return validate(spec, load_schema(SCHEMA))
    except ConfigError as err:
        raise WorldError(f"world {source}: {err}; see docs/twin.md for the format") from None


def world_file_spec(name_or_path: str, overrides: Mapping[str, Any] | None = None) -> tuple[dict, Path]:
    """A bundled world by name (`office-160m2`) or a YAML path: its description with config overrides
    merged in and checked, and its path."""
    path = Path(name_or_path)
    if not path.suffix:
        path = WORLDS_DIR / f"{name_or_path}.yaml"
    if not path.is_file():
        bundled = sorted(p.stem for p in WORLDS_DIR.glob("*.yaml"))
        raise WorldError(f"twin.world {name_or_path!r}: no such world; bundled: {', '.join(bundled)} "
                         "(or give a path to a .yaml file)")
    with open(path) as f:
        spec = yaml.safe_load(f)
    return world_spec(merge(spec, overrides or {}), str(path)), path


def check_changes(source: str, twin: Mapping[str, Any], sessions: Iterable[str]) -> None:
    """Raise ChangeError unless `twin.changes` fits the build: only with source: twin, each naming
    one of its sessions and the world's gateways (visrssi.twin.changes.check)."""
    if not twin["changes"]:
        return
    if source != "twin":
        raise site_changes.ChangeError(f"twin.changes lists {len(twin['changes'])} change(s), which only a twin "
                                       f"build applies (source: {source}); remove them or set source: twin")
    site_changes.check(twin["changes"], sessions, world_file_spec(twin["world"], twin.get("world_overrides"))[0])
