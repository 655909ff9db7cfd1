"""The site description shared by all sessions: gateways, beacons and the camera."""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from pathlib import Path

MAC = re.compile(r"[0-9A-F]{12}")


class SiteError(ValueError):
    """site.json is missing or breaks the contract in docs/data-format.md."""


def normalise_mac(text: str) -> str:
    return text.replace(":", "").replace("-", "").upper()


@dataclass(frozen=True)
class Gateway:
    mac: str
    name: str
    position: tuple[float, float, float] | None = None


@dataclass(frozen=True)
class Beacon:
    mac: str
    role: str


@dataclass(frozen=True)
class FloorPlan:
    """What plots draw under positions: wall polylines and obstacle boxes, in site metres."""

    walls: tuple[tuple[tuple[float, float], ...], ...] = ()
    obstacles: tuple[tuple[float, float, float, float], ...] = ()  # (x_min, y_min, x_max, y_max)

    def as_json(self) -> dict:
        return {"walls": [[list(p) for p in wall] for wall in self.walls],
                "obstacles": [list(box) for box in self.obstacles]}


@dataclass(frozen=True)
class Site:
    name: str
    gateways: tuple[Gateway, ...]
    beacons: tuple[Beacon, ...]
    camera: dict | None = field(default=None)
    floor_plan: FloorPlan | None = field(default=None)

    @property
    def gateway_names(self) -> list[str]:
        """Gateway names in feature-column order."""
        return [g.name for g in self.gateways]

    @property
    def target_beacons(self) -> list[str]:
        return [b.mac for b in self.beacons if b.role == "target"]


def _require(condition: bool, path: Path, message: str) -> None:
    if not condition:
        raise SiteError(f"{path}: {message}; see docs/data-format.md for the site.json format")


def read_metadata(path: Path, error: type[ValueError], missing: str):
    """A raw-data JSON file, or `error` naming the file and what to do about it."""
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        raise error(f"{path}: {missing} (see docs/data-format.md)") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise error(f"{path}: not valid JSON ({err}); fix or regenerate the file") from None


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _floor_plan(raw, path: Path) -> FloorPlan | None:
    if raw is None:
        return None
    _require(isinstance(raw, dict), path, "'floor_plan' must be an object with 'walls' and 'obstacles'")
    walls = raw.get("walls", [])
    _require(isinstance(walls, list), path, "floor_plan.walls must be a list of polylines")
    for i, wall in enumerate(walls):
        _require(isinstance(wall, list) and len(wall) >= 2
                 and all(isinstance(p, list) and len(p) == 2 and all(map(_is_number, p)) for p in wall),
                 path, f"floor_plan.walls[{i}] must be a list of at least two [x, y] points")
    obstacles = raw.get("obstacles", [])
    _require(isinstance(obstacles, list), path, "floor_plan.obstacles must be a list of boxes")
    for i, box in enumerate(obstacles):
        _require(isinstance(box, list) and len(box) == 4 and all(map(_is_number, box))
                 and box[0] <= box[2] and box[1] <= box[3],
                 path, f"floor_plan.obstacles[{i}] must be [x_min, y_min, x_max, y_max]")
    return FloorPlan(walls=tuple(tuple((float(x), float(y)) for x, y in wall) for wall in walls),
                     obstacles=tuple(tuple(float(v) for v in box) for box in obstacles))


def load_site(path: Path | str) -> Site:
    path = Path(path)
    return site_from_json(read_metadata(path, SiteError, "site.json not found; every raw data folder needs one"), path)


def site_from_json(data, path: Path) -> Site:
    """The site described by site.json's decoded `data`; `path` names where it came from in errors."""
    _require(isinstance(data, dict), path, "the top level must be an object")
    gateways_raw = data.get("gateways")
    _require(isinstance(gateways_raw, list) and gateways_raw, path, "'gateways' must be a non-empty list")
    gateways = []
    for i, g in enumerate(gateways_raw):
        _require(isinstance(g, dict) and isinstance(g.get("mac"), str) and isinstance(g.get("name"), str),
                 path, f"gateways[{i}] needs string 'mac' and 'name'")
        mac = normalise_mac(g["mac"])
        _require(bool(MAC.fullmatch(mac)), path, f"gateways[{i}].mac '{g['mac']}' is not a 12-hex-digit MAC")
        position = g.get("position")
        if position is not None:
            _require(isinstance(position, list) and len(position) == 3
                     and all(isinstance(v, (int, float)) for v in position),
                     path, f"gateways[{i}].position must be [x, y, z] in metres")
            position = tuple(float(v) for v in position)
        gateways.append(Gateway(mac=mac, name=g["name"], position=position))
    _require(len({g.mac for g in gateways}) == len(gateways), path, "gateway MACs must be unique")
    _require(len({g.name for g in gateways}) == len(gateways), path, "gateway names must be unique")
    beacons_raw = data.get("beacons", [])
    _require(isinstance(beacons_raw, list), path, "'beacons' must be a list")
    beacons = []
    for i, b in enumerate(beacons_raw):
        _require(isinstance(b, dict) and isinstance(b.get("mac"), str) and b.get("role") in ("target", "static"),
                 path, f"beacons[{i}] needs a string 'mac' and a 'role' of 'target' or 'static'")
        mac = normalise_mac(b["mac"])
        _require(bool(MAC.fullmatch(mac)), path, f"beacons[{i}].mac '{b['mac']}' is not a 12-hex-digit MAC")
        beacons.append(Beacon(mac=mac, role=b["role"]))
    camera = data.get("camera")
    _require(camera is None or isinstance(camera, dict), path, "'camera' must be an object when given")
    return Site(name=str(data.get("site", path.parent.name)), gateways=tuple(gateways),
                beacons=tuple(beacons), camera=camera, floor_plan=_floor_plan(data.get("floor_plan"), path))
