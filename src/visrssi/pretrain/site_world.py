"""A radio-only twin world of a recorded site, from its site.json: the floor plan and the gateways.

The twin's World describes walls as boxes. A recorded floor plan draws walls as polylines (the
outline of a flat, as Kolakowski's `layout.csv`, is one closed polyline around its rooms) and
obstacles as boxes. On a RASTER_M grid a cell is blocked when it lies outside every closed
polyline (when the plan has one), within half a wall's thickness of a wall, or in an obstacle; the
blocked cells are merged into as few boxes as a row-by-row sweep gives. Every box is a light
(COST-231) wall, so a radio ray loses one fitted wall loss per box it crosses: the fit
(pretrain/radio_fit.py) counts crossings on this same world, so fit and sampling agree.
"""

from __future__ import annotations

import numpy as np
from matplotlib.path import Path as Polygon
from scipy import ndimage

from visrssi.contract.site import Site
from visrssi.twin.world import World

RASTER_M = 0.1
WALL_THICKNESS_M = 0.1
ROOM_HEIGHT_M = 3.0
BEACON_MAC = "AC233FA0FFFF"  # the twin's one target beacon; the windows name the recording's


class SiteWorldError(ValueError):
    """site.json cannot be turned into a twin world; the message says what it lacks."""


def _segment_distance(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ab = b - a
    t = np.clip(((points - a) @ ab) / max(float(ab @ ab), 1e-12), 0.0, 1.0)
    return np.linalg.norm(points - (a + t[:, None] * ab), axis=1)


def blocked_raster(site: Site, width: float, depth: float) -> np.ndarray:
    """[nx, ny] bool: the RASTER_M cells the robot cannot stand in and a radio ray counts as wall."""
    nx, ny = int(np.ceil(width / RASTER_M)), int(np.ceil(depth / RASTER_M))
    gx, gy = np.meshgrid((np.arange(nx) + 0.5) * RASTER_M, (np.arange(ny) + 0.5) * RASTER_M, indexing="ij")
    cells = np.column_stack([gx.ravel(), gy.ravel()])
    walls = [np.asarray(w, float) for w in site.floor_plan.walls]
    closed = [w for w in walls if len(w) > 3 and np.allclose(w[0], w[-1])]
    blocked = np.zeros(len(cells), bool)
    if closed:
        inside = np.zeros(len(cells), bool)
        for outline in closed:
            inside ^= Polygon(outline).contains_points(cells)  # even-odd: an inner outline is a hole
        blocked |= ~inside
    for wall in walls:
        for a, b in zip(wall[:-1], wall[1:]):
            blocked |= _segment_distance(cells, a, b) <= WALL_THICKNESS_M / 2 + 1e-6  # a line between two cells blocks both
    for x0, y0, x1, y1 in site.floor_plan.obstacles:
        blocked |= (cells[:, 0] >= x0) & (cells[:, 0] <= x1) & (cells[:, 1] >= y0) & (cells[:, 1] <= y1)
    return blocked.reshape(nx, ny)


def raster_boxes(blocked: np.ndarray) -> list[tuple[float, float, float, float]]:
    """The blocked cells as boxes (x0, y0, x1, y1): runs along y per column, merged across columns."""
    boxes, open_runs = [], {}  # (j0, j1) -> first column of a run still growing
    for i in range(blocked.shape[0] + 1):
        column = blocked[i] if i < blocked.shape[0] else np.zeros(blocked.shape[1], bool)
        edges = np.diff(np.r_[0, column.astype(int), 0])
        runs = set(zip(np.nonzero(edges == 1)[0].tolist(), np.nonzero(edges == -1)[0].tolist()))
        for run in set(open_runs) - runs:
            start = open_runs.pop(run)
            boxes.append((start * RASTER_M, run[0] * RASTER_M, i * RASTER_M, run[1] * RASTER_M))
        for run in runs - set(open_runs):
            open_runs[run] = i
    return sorted(boxes)


def site_world(site: Site, beacon_height_m: float, advertising_interval_ms: float) -> World:
    """The twin World of a recorded site: its floor plan as boxes, its gateways, one target beacon."""
    if site.floor_plan is None or not (site.floor_plan.walls or site.floor_plan.obstacles):
        raise SiteWorldError(f"site {site.name}: site.json has no floor_plan; a twin of the site needs its "
                             "walls (import-table --floor-plan, docs/real-data.md)")
    missing = [g.name for g in site.gateways if g.position is None]
    if missing:
        raise SiteWorldError(f"site {site.name}: gateways {', '.join(missing)} have no position in site.json; "
                             "a twin of the site needs every gateway's [x, y, z]")
    points = np.array([p for w in site.floor_plan.walls for p in w]
                      + [p for b in site.floor_plan.obstacles for p in (b[:2], b[2:])]
                      + [g.position[:2] for g in site.gateways], float)
    if (points < 0).any():
        raise SiteWorldError(f"site {site.name}: the floor plan or a gateway has a negative coordinate; the twin's "
                             "floor starts at (0, 0), so shift the site frame")
    width, depth = np.round(np.ceil(points.max(axis=0) / RASTER_M + 1) * RASTER_M, 6).tolist()
    blocked = blocked_raster(site, width, depth)
    free = np.argwhere(ndimage.distance_transform_edt(~blocked) > 2)  # cells with room around them
    if len(free) < 3:
        raise SiteWorldError(f"site {site.name}: the floor plan leaves no free floor")
    # Reference poses are for SfM, which a radio-only twin does not run; the World needs three.
    reference = [[(i + 0.5) * RASTER_M, (j + 0.5) * RASTER_M, beacon_height_m, 0.0]
                 for i, j in free[np.linspace(0, len(free) - 1, 3).astype(int)]]
    spec = {
        "name": f"{site.name}-radio-twin", "size": [width, depth, ROOM_HEIGHT_M],
        "materials": {"wall": {"wall": "light", "base": [200, 200, 200]}, "floor": {"base": [120, 120, 120]}},
        "floor": "floor", "ceiling": "floor",
        "boxes": [{"name": f"wall{k}", "min": [x0, y0], "max": [x1, y1], "z": [0.0, ROOM_HEIGHT_M],
                   "material": "wall"} for k, (x0, y0, x1, y1) in enumerate(raster_boxes(blocked))],
        "gateways": [{"name": g.name, "mac": g.mac, "position": list(g.position)} for g in site.gateways],
        "beacons": [{"mac": BEACON_MAC, "role": "target", "advertising_interval_ms": advertising_interval_ms,
                     "offset": [0.0, 0.0, beacon_height_m]}],
        "camera_height_m": beacon_height_m,
        "reference_poses": reference,
        "interference": {"center": [-1000.0, -1000.0], "radius_m": 1.0},  # none on the site
    }
    return World(spec, f"{site.name} site.json")
