"""The twin's world: one description of the site, shared by the renderer, the radio model and plots.

A world is data (a YAML file under `worlds/`, or any path) that `world.schema.yaml` describes and
fills with its defaults; this module loads it, applies config overrides, checks it and answers
geometric questions: which boxes a radio ray crosses, which floor
points are free, what the robot may reach.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any, Iterable, Mapping

import numpy as np
import yaml

from visrssi.contract.site import FloorPlan
from visrssi.core.config import ConfigError, load_schema, merge, validate
from visrssi.twin import changes as site_changes

WORLDS_DIR = Path(__file__).parent / "worlds"
SCHEMA = Path(__file__).with_name("world.schema.yaml")
WALL_CLASSES = ("none", "light", "heavy")


class WorldError(ValueError):
    """The world description is inconsistent; the message names the world and the entry."""


@dataclass(frozen=True)
class Box:
    name: str
    lo: np.ndarray  # [xmin, ymin]
    hi: np.ndarray  # [xmax, ymax]
    z0: float
    z1: float
    material: str


@dataclass(frozen=True)
class Gateway:
    name: str
    mac: str
    position: np.ndarray  # [x, y, z]
    powered: bool  # false: off for the session (twin.changes gateway_off)


@dataclass(frozen=True)
class Beacon:
    mac: str
    role: str  # "target" (on the robot) or "static"
    advertising_interval_ms: float
    ibeacon: bool
    minor: int
    position: np.ndarray | None  # static beacons: [x, y, z]
    offset: np.ndarray | None  # targets: [forward, left, up] from the robot's floor point
    facing_deg: float  # targets: antenna main lobe relative to the robot heading


class World:
    def __init__(self, spec: Mapping[str, Any], source: str):
        self.spec = world_spec(spec, source)
        self.source = source
        try:
            self._parse(self.spec)
        except (KeyError, TypeError, ValueError) as err:
            raise WorldError(f"world {source}: {err!r}; see docs/twin.md for the format") from None
        self._check()

    def _parse(self, s: Mapping[str, Any]) -> None:
        self.name = str(s["name"])
        self.width, self.depth, self.height = (float(v) for v in s["size"])
        self.materials = {k: dict(v) for k, v in s["materials"].items()}
        self.floor_material = s["floor"]
        self.ceiling_material = s["ceiling"]
        self.boxes = [
            Box(b["name"], np.array(b["min"], float), np.array(b["max"], float),
                float(b["z"][0]), float(b["z"][1]), b["material"])
            for b in s["boxes"]
        ]
        self.gateways = [Gateway(g["name"], g["mac"].upper(), np.array(g["position"], float), g["powered"])
                         for g in s["gateways"]]
        self.beacons = [
            Beacon(
                mac=b["mac"].upper(),
                role=b["role"],
                advertising_interval_ms=float(b["advertising_interval_ms"]),
                ibeacon=b["ibeacon"],
                minor=b["minor"],
                position=np.array(b["position"], float) if "position" in b else None,
                offset=np.array(b["offset"], float) if "offset" in b else None,
                facing_deg=float(b["facing_deg"]),
            )
            for b in s["beacons"]
        ]
        self.foreign_devices = s["foreign_devices"]
        self.camera_height = float(s["camera_height_m"])
        self.reference_poses = np.array(s["reference_poses"], float).reshape(-1, 4)
        zone = s["interference"]
        self.interference_center = np.array(zone["center"], float)
        self.interference_radius = float(zone["radius_m"])

    def _check(self) -> None:
        where = f"world {self.source}"
        for box in self.boxes:
            if box.material not in self.materials:
                raise WorldError(f"{where}: box {box.name} uses unknown material {box.material!r}")
            if np.any(box.hi <= box.lo) or box.z1 <= box.z0:
                raise WorldError(f"{where}: box {box.name} has an empty extent")
        for surface in (self.floor_material, self.ceiling_material):
            if surface not in self.materials:
                raise WorldError(f"{where}: floor/ceiling material {surface!r} is not defined")
        for beacon in self.beacons:
            if beacon.role == "target" and beacon.offset is None:
                raise WorldError(f"{where}: target beacon {beacon.mac} needs an `offset` on the robot")
            if beacon.role == "static" and beacon.position is None:
                raise WorldError(f"{where}: static beacon {beacon.mac} needs a `position`")
            if beacon.role not in ("target", "static"):
                raise WorldError(f"{where}: beacon {beacon.mac} role must be target or static")
        if len(self.reference_poses) < 3:
            raise WorldError(f"{where}: needs at least 3 reference_poses for the Sim3 alignment")
        inside = self.inside_any_box(self.reference_poses[:, :2], margin=0.05)
        if inside.any():
            raise WorldError(f"{where}: reference pose {int(np.argmax(inside)) + 1} lies in an obstacle")

    # ----------------------------------------------------------------------------- geometry
    @cached_property
    def box_lo(self) -> np.ndarray:
        return np.array([b.lo for b in self.boxes])

    @cached_property
    def box_hi(self) -> np.ndarray:
        return np.array([b.hi for b in self.boxes])

    def floor_plan(self) -> FloorPlan:
        """The room outline as one closed wall, and every wall, pillar and furniture box."""
        w, d = float(self.width), float(self.depth)
        return FloorPlan(walls=(((0.0, 0.0), (w, 0.0), (w, d), (0.0, d), (0.0, 0.0)),),
                         obstacles=tuple((*map(float, b.lo), *map(float, b.hi)) for b in self.boxes))

    @property
    def targets(self) -> list[Beacon]:
        return [b for b in self.beacons if b.role == "target"]

    @property
    def statics(self) -> list[Beacon]:
        return [b for b in self.beacons if b.role == "static"]

    def inside_any_box(self, points: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """Which floor points [N, 2] lie within `margin` of a box footprint (or outside the room)."""
        p = np.asarray(points, float)[:, None, :]
        inside = np.all((p > self.box_lo - margin) & (p < self.box_hi + margin), axis=2).any(axis=1)
        outside = ((points[:, 0] < margin) | (points[:, 0] > self.width - margin)
                   | (points[:, 1] < margin) | (points[:, 1] > self.depth - margin))
        return inside | outside

    def clearance(self, points: np.ndarray) -> np.ndarray:
        """Euclidean distance from floor points [N, 2] to the nearest box or room wall (0 inside)."""
        p = np.asarray(points, float)
        gap = np.maximum(np.maximum(self.box_lo[None] - p[:, None], p[:, None] - self.box_hi[None]), 0.0)
        to_box = np.sqrt((gap**2).sum(axis=2)).min(axis=1)
        to_room = np.minimum.reduce([p[:, 0], self.width - p[:, 0], p[:, 1], self.depth - p[:, 1]])
        return np.minimum(to_box, np.maximum(to_room, 0.0))

    def wall_crossings(self, a: np.ndarray, b: np.ndarray, boxes: np.ndarray | None = None) -> np.ndarray:
        """Which boxes (all, or the indices `boxes`) the floor segments a[N,2] -> b[N,2] cross.

        Returns bool [N, boxes], from a 2-D slab test.
        """
        lo, hi = (self.box_lo, self.box_hi) if boxes is None else (self.box_lo[boxes], self.box_hi[boxes])
        d = b - a
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / np.where(np.abs(d) < 1e-12, 1e-12, d)
            t1 = (lo[None] - a[:, None]) * inv[:, None]
            t2 = (hi[None] - a[:, None]) * inv[:, None]
        t_near = np.minimum(t1, t2).max(axis=2)
        t_far = np.maximum(t1, t2).min(axis=2)
        return (t_near <= t_far) & (t_far > 0.0) & (t_near < 1.0)

    def wall_class_index(self) -> np.ndarray:
        """Per box: 0 none, 1 light, 2 heavy (COST-231 classes)."""
        return np.array([WALL_CLASSES.index(self.materials[b.material]["wall"])
                         for b in self.boxes])

    def interference_weight(self, points: np.ndarray) -> np.ndarray:
        """1 inside the interference zone, falling smoothly to 0 over one radius outside it."""
        r = np.linalg.norm(np.asarray(points)[..., :2] - self.interference_center, axis=-1)
        return np.clip(2.0 - r / self.interference_radius, 0.0, 1.0)

    def free_cells(self, cell_m: float = 1.0) -> np.ndarray:
        """Centres [N, 2] of floor cells on a `cell_m` grid whose floor is at least half free."""
        fine = 10
        nx, ny = int(round(self.width / cell_m)), int(round(self.depth / cell_m))
        xs = (np.arange(nx * fine) + 0.5) * cell_m / fine
        ys = (np.arange(ny * fine) + 0.5) * cell_m / fine
        gx, gy = np.meshgrid(xs, ys, indexing="ij")
        blocked = self.inside_any_box(np.column_stack([gx.ravel(), gy.ravel()]))
        fraction = 1.0 - blocked.reshape(nx, fine, ny, fine).mean(axis=(1, 3))
        ix, iy = np.nonzero(fraction >= 0.5)
        return np.column_stack([(ix + 0.5) * cell_m, (iy + 0.5) * cell_m])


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


def load_world(name_or_path: str, overrides: Mapping[str, Any] | None = None,
               changes: Iterable[Mapping[str, Any]] = ()) -> World:
    """The world (world_file_spec) with one session's `twin.changes` applied (visrssi.twin.changes)."""
    spec, path = world_file_spec(name_or_path, overrides)
    if changes:
        spec, _ = site_changes.apply(spec, changes)
    return World(spec, str(path))


def check_changes(source: str, twin: Mapping[str, Any], sessions: Iterable[str]) -> None:
    """Raise ChangeError unless `twin.changes` fits the build: only with source: twin, each naming
    one of its sessions and the world's gateways (visrssi.twin.changes.check)."""
    if not twin["changes"]:
        return
    if source != "twin":
        raise site_changes.ChangeError(f"twin.changes lists {len(twin['changes'])} change(s), which only a twin "
                                       f"build applies (source: {source}); remove them or set source: twin")
    site_changes.check(twin["changes"], sessions, world_file_spec(twin["world"], twin.get("world_overrides"))[0])
