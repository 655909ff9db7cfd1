"""Ray-cast the twin world through a level pinhole camera (numpy only), with trilinear mip-mapping.

The camera is level (no pitch or roll), like the robot's, so every image column is one vertical
plane of the world: a 2-D ray cast per column finds the full-height walls and the furniture boxes
it passes, and each row then only needs the height along that ray. This keeps a 640x480 frame to a
few numpy passes over the pixels.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from visrssi.twin.settings import CameraSettings
from visrssi.twin.textures import ALONG_Y, HORIZONTAL, Atlas, build_atlas, world_surfaces
from visrssi.twin.world import World


@dataclass(frozen=True)
class Camera:
    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    @classmethod
    def from_config(cls, camera: CameraSettings) -> "Camera":
        w, h = int(camera.width), int(camera.height)
        f = 0.5 * w / math.tan(math.radians(camera.hfov_deg) / 2)
        return cls(w, h, f, f, 0.5 * w, 0.5 * h)

    def site_json(self, radial_k1: float = 0.0) -> dict:
        """The camera entry of site.json (COLMAP model); SIMPLE_RADIAL when frames are distorted."""
        if radial_k1:
            return {"model": "SIMPLE_RADIAL", "width": self.width, "height": self.height,
                    "params": [round(self.fx, 4), self.cx, self.cy, radial_k1]}
        return {"model": "PINHOLE", "width": self.width, "height": self.height,
                "params": [round(self.fx, 4), round(self.fy, 4), self.cx, self.cy]}


class Renderer:
    """Renders RGB float images in [0, 1] of `world` for camera poses (x, y, z, yaw in radians)."""

    def __init__(self, world: World, camera: Camera, seed: int, texels_per_m: float):
        self.world, self.camera = world, camera
        self.surfaces = world_surfaces(world)
        self.atlas: Atlas = build_atlas(world, self.surfaces, seed, texels_per_m)
        self.full = np.array([b.z0 <= 0 and b.z1 >= world.height - 1e-6 for b in world.boxes])
        self.partial = np.nonzero(~self.full)[0]
        self.box_z = np.array([[b.z0, b.z1] for b in world.boxes])
        # Per-pixel ray constants: column direction in the camera frame, row slope of height per metre.
        xn = (np.arange(camera.width) + 0.5 - camera.cx) / camera.fx
        yn = (np.arange(camera.height) + 0.5 - camera.cy) / camera.fy
        self.col_norm = np.sqrt(1.0 + xn**2)
        self.xn = xn
        self.slope = (-yn[:, None] / self.col_norm[None, :]).astype(np.float32)  # [H, W]
        self.stretch = np.sqrt(1.0 + self.slope**2)  # 3-D length per metre of floor distance
        # Lookup tables, so each pixel needs one row gather per table instead of one per property.
        sf, a = self.surfaces, self.atlas
        # Stored property-major: np.take along axis 1 then yields contiguous per-property planes.
        self.surface_table = np.stack([
            sf.kind, sf.origin[:, 0], sf.origin[:, 1], sf.origin[:, 2], sf.origin[:, 2] + sf.size[:, 1],
            sf.shade, a.scale_s[:, 0],
        ]).astype(np.float32)
        self.level_table = np.stack([a.scale_s, a.scale_t, a.width - 1, a.height - 1, a.x0, a.y0]
                                    ).reshape(6, -1).astype(np.float32)

    def _column_rays(self, x, y, yaw):
        forward = np.array([math.cos(yaw), math.sin(yaw)])
        right = np.array([math.sin(yaw), -math.cos(yaw)])
        d = (forward[None] + self.xn[:, None] * right[None]) / self.col_norm[:, None]
        d = np.where(np.abs(d) < 1e-9, 1e-9, d)
        o = np.array([x, y])
        t1 = (self.world.box_lo[None] - o) / d[:, None]
        t2 = (self.world.box_hi[None] - o) / d[:, None]
        tmin, tmax = np.minimum(t1, t2), np.maximum(t1, t2)
        t_near, t_far = tmin.max(axis=2), tmax.min(axis=2)
        hit = (t_near <= t_far) & (t_far > 1e-6)
        # Entering through an x-slab means an x-facing face: -x face (0) when moving towards +x.
        along_y = tmin[..., 0] >= tmin[..., 1]
        face = np.where(along_y, np.where(d[:, None, 0] > 0, 0, 1), np.where(d[:, None, 1] > 0, 2, 3))
        return d, t_near, t_far, hit, face

    def geometry(self, x, y, z, yaw):
        """Per pixel: surface index, floor distance along the column ray. Both [H, W]."""
        d, t_near, t_far, hit, face = self._column_rays(x, y, yaw)
        h_room = self.world.height
        wall_t = np.where(hit & self.full[None], t_near, np.inf)
        wall_box = wall_t.argmin(axis=1)
        cols = np.arange(self.camera.width)
        wall_d = wall_t[cols, wall_box]
        wall_surface = 5 * wall_box + face[cols, wall_box]
        z_wall = z + self.slope * wall_d[None]
        surface = np.broadcast_to(wall_surface[None], self.slope.shape).copy()
        dist = np.broadcast_to(wall_d[None], self.slope.shape).astype(np.float32)
        with np.errstate(divide="ignore"):
            floor_d = -z / self.slope
            ceil_d = (h_room - z) / self.slope
        below, above = z_wall < 0, z_wall > h_room
        surface[below], dist[below] = self.surfaces.floor, floor_d[below]
        surface[above], dist[above] = self.surfaces.ceiling, ceil_d[above]
        for b in self.partial:
            c = np.nonzero(hit[:, b] & (t_near[:, b] < wall_d))[0]
            if c.size == 0:
                continue
            z0, z1 = self.box_z[b]
            d_in, d_out = t_near[c, b], t_far[c, b]
            slope = self.slope[:, c]
            z_in = z + slope * d_in[None]
            side = (z_in >= z0) & (z_in <= z1)
            with np.errstate(divide="ignore", invalid="ignore"):
                d_top = (z1 - z) / slope
            top = (z_in > z1) & (slope < 0) & (d_top <= d_out[None])
            d_box = np.where(side, d_in[None], np.where(top, d_top, np.inf))
            s_box = np.where(side, 5 * b + face[c, b][None], 5 * b + 4)
            sub_d = dist[:, c]
            nearer = d_box < sub_d
            dist[:, c] = np.where(nearer, d_box, sub_d)
            surface[:, c] = np.where(nearer, s_box, surface[:, c])
        return surface, dist, d

    def render(self, x: float, y: float, z: float, yaw: float) -> np.ndarray:
        surface, dist, d = self.geometry(x, y, z, yaw)
        kind, ox, oy, oz, top_edge, shade, scale0 = np.take(self.surface_table, surface, axis=1)
        px = (x + dist * d[None, :, 0]).astype(np.float32)
        py = (y + dist * d[None, :, 1]).astype(np.float32)
        pz = (z + dist * self.slope).astype(np.float32)
        horizontal = kind == HORIZONTAL
        along_y = kind == ALONG_Y
        s = np.where(along_y, py - oy, px - ox)
        # Texture rows run downwards, so a wall's t counts from its top edge.
        t = np.where(horizontal, py - oy, top_edge - pz)
        # Incidence cosine, for the mip level of surfaces seen at a grazing angle.
        ray_xy = np.where(along_y, np.abs(d[None, :, 0]), np.abs(d[None, :, 1])).astype(np.float32)
        cos_inc = np.where(horizontal, np.abs(self.slope), ray_xy) / self.stretch
        footprint = (dist * self.stretch) / (self.camera.fx * np.sqrt(np.maximum(cos_inc, 0.02)))
        colour = self._sample(surface, s, t, footprint * scale0)
        # Walls darken towards the floor, away from the ceiling lights.
        shade = np.where(horizontal, shade, shade * (0.8 + 0.2 * pz / self.world.height))
        img = colour * (shade * np.float32(1.0 / 255.0))[..., None]
        return np.minimum(img, 1.0, out=img)

    def _sample(self, surface, s, t, footprint_texels):
        """Trilinear lookup: OpenCV bilinear remaps of the two mip levels around each footprint."""
        levels = self.atlas.levels
        lod = np.log2(np.maximum(footprint_texels, 1e-6))
        lod = np.minimum(np.maximum(lod, 0.0), levels - 1.001)
        lo = lod.astype(np.int32)
        frac = (lod - lo).astype(np.float32)[..., None]
        key = surface.astype(np.int32) * levels + lo
        near = self._bilinear(key, s, t)
        far = self._bilinear(key + 1, s, t)
        return near + (far - near) * frac

    def _bilinear(self, key, s, t):
        """Bilinear texels of (surface, level) `key` = surface * levels + level, as float RGB 0-255."""
        scale_s, scale_t, u_max, v_max, x0, y0 = np.take(self.level_table, key, axis=1)
        map_x = np.minimum(np.maximum(s * scale_s - 0.5, 0.0), u_max) + x0
        map_y = np.minimum(np.maximum(t * scale_t - 0.5, 0.0), v_max) + y0
        sampled = cv2.remap(self.atlas.image, map_x.astype(np.float32), map_y.astype(np.float32),
                            cv2.INTER_LINEAR)
        return sampled.astype(np.float32)
