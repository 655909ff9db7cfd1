"""Procedural, non-repeating surface textures for the twin, packed into one mip-mapped atlas.

Every visible surface of the world (each box face, the floor, the ceiling) gets its own texture,
drawn from its material (smooth multi-scale noise, fine grain, shapes, text, tiles, lights) with a
generator seeded by (seed, surface), so a site looks the same in every session and every process.
"""

from __future__ import annotations

import math
import string
from dataclasses import dataclass

import cv2
import numpy as np

from visrssi.twin.world import World

# Face kinds: the texture's s axis runs along y (0), along x (1), or the face is horizontal (2).
ALONG_Y, ALONG_X, HORIZONTAL = 0, 1, 2
_FONTS = (cv2.FONT_HERSHEY_SIMPLEX, cv2.FONT_HERSHEY_DUPLEX, cv2.FONT_HERSHEY_COMPLEX,
          cv2.FONT_HERSHEY_TRIPLEX, cv2.FONT_HERSHEY_PLAIN)
_GLYPHS = string.ascii_uppercase + string.digits + "-+#%&"


@dataclass(frozen=True)
class Surfaces:
    """Per surface: kind, texture origin (x0, y0, z0), extent in metres, shading and visibility.

    Surfaces 5*i .. 5*i+4 are box i's faces (-x, +x, -y, +y, top); then the floor and the ceiling.
    """

    kind: np.ndarray
    origin: np.ndarray
    size: np.ndarray
    shade: np.ndarray
    visible: np.ndarray
    material: list[str]

    @property
    def floor(self) -> int:
        return len(self.kind) - 2

    @property
    def ceiling(self) -> int:
        return len(self.kind) - 1


# Light falls from the ceiling and a window wall, so faces of each orientation differ in brightness.
_FACE_SHADE = (0.90, 0.78, 0.86, 0.82, 1.0)


def world_surfaces(world: World) -> Surfaces:
    kind, origin, size, shade, visible, material = [], [], [], [], [], []
    for box in world.boxes:
        (x0, y0), (x1, y1) = box.lo, box.hi
        h = box.z1 - box.z0
        along = np.linspace(0.02, 0.98, 25)
        ys, xs = y0 + along * (y1 - y0), x0 + along * (x1 - x0)
        faces = [
            (ALONG_Y, (x0, y0, box.z0), (y1 - y0, h), np.column_stack([np.full(25, x0 - 0.02), ys])),
            (ALONG_Y, (x1, y0, box.z0), (y1 - y0, h), np.column_stack([np.full(25, x1 + 0.02), ys])),
            (ALONG_X, (x0, y0, box.z0), (x1 - x0, h), np.column_stack([xs, np.full(25, y0 - 0.02)])),
            (ALONG_X, (x0, y1, box.z0), (x1 - x0, h), np.column_stack([xs, np.full(25, y1 + 0.02)])),
        ]
        for (k, o, sz, probes), face_shade in zip(faces, _FACE_SHADE):
            kind.append(k), origin.append(o), size.append(sz), shade.append(face_shade)
            # A face is drawn only where some of the floor just in front of it lies in the room.
            visible.append(not world.inside_any_box(probes).all())
            material.append(box.material)
        kind.append(HORIZONTAL), origin.append((x0, y0, box.z1)), size.append((x1 - x0, y1 - y0))
        shade.append(_FACE_SHADE[4]), visible.append(box.z1 < world.height - 1e-6)
        material.append(box.material)
    for z, mat, s in ((0.0, world.floor_material, 0.80), (world.height, world.ceiling_material, 1.0)):
        kind.append(HORIZONTAL), origin.append((0.0, 0.0, z)), size.append((world.width, world.depth))
        shade.append(s), visible.append(True), material.append(mat)
    return Surfaces(np.array(kind), np.array(origin, np.float32), np.array(size, np.float32),
                    np.array(shade, np.float32), np.array(visible), material)


def _smooth_noise(rng, h, w, size_m, scale_m, octaves=4):
    """Multi-octave value noise [h, w, 3] with zero mean: luminance plus a weaker colour part."""
    out = np.zeros((h, w, 3), np.float32)
    for octave in range(octaves):
        cell = scale_m / 2**octave
        gh = max(2, math.ceil(size_m[1] / cell) + 1)
        gw = max(2, math.ceil(size_m[0] / cell) + 1)
        grid = rng.standard_normal((gh, gw, 3)).astype(np.float32)
        grid[..., 1:] = grid[..., :1] + 0.35 * grid[..., 1:]
        grid[..., 0] = grid[..., 0] + 0.35 * rng.standard_normal((gh, gw)).astype(np.float32)
        out += cv2.resize(grid, (w, h), interpolation=cv2.INTER_CUBIC) / 1.7**octave
    return out


def _random_colour(rng):
    hsv = np.uint8([[[rng.integers(0, 180), rng.integers(40, 255), rng.integers(40, 250)]]])
    return tuple(int(c) for c in cv2.cvtColor(hsv, cv2.COLOR_HSV2RGB)[0, 0])


def _draw_shapes(rng, img, count, px_per_m):
    h, w = img.shape[:2]
    for _ in range(count):
        colour = _random_colour(rng)
        cx, cy = int(rng.integers(0, w)), int(rng.integers(0, h))
        # Log-uniform sizes: many small marks for close views, a few large ones for far views.
        size = max(2, int(math.exp(rng.uniform(math.log(0.02), math.log(0.5))) * px_per_m))
        shape = rng.integers(0, 5)
        if shape == 0:
            aspect = rng.uniform(0.3, 3.0)
            p2 = (cx + int(size * aspect), cy + size)
            cv2.rectangle(img, (cx, cy), p2, colour, -1 if rng.random() < 0.7 else 2, cv2.LINE_AA)
        elif shape == 1:
            cv2.circle(img, (cx, cy), size // 2, colour, -1 if rng.random() < 0.6 else 2, cv2.LINE_AA)
        elif shape == 2:
            cv2.ellipse(img, (cx, cy), (size, max(1, size // 3)), float(rng.uniform(0, 180)), 0, 360,
                        colour, -1, cv2.LINE_AA)
        elif shape == 3:
            pts = (rng.uniform(-1, 1, (int(rng.integers(3, 7)), 2)) * size + (cx, cy)).astype(np.int32)
            cv2.fillPoly(img, [pts], colour, cv2.LINE_AA)
        else:
            end = (cx + int(rng.uniform(-2, 2) * size), cy + int(rng.uniform(-2, 2) * size))
            cv2.line(img, (cx, cy), end, colour, int(rng.integers(1, 4)), cv2.LINE_AA)


def _draw_text(rng, img, count, px_per_m):
    h, w = img.shape[:2]
    for _ in range(count):
        text = "".join(rng.choice(list(_GLYPHS), int(rng.integers(2, 9))))
        height_px = rng.uniform(0.025, 0.12) * px_per_m
        scale = height_px / 22.0
        org = (int(rng.integers(0, w)), int(rng.integers(0, h)))
        colour = _random_colour(rng) if rng.random() < 0.5 else (20, 20, 24)
        cv2.putText(img, text, org, _FONTS[rng.integers(0, len(_FONTS))], scale, colour,
                    max(1, int(scale * 1.5)), cv2.LINE_AA)


def _draw_tiles(rng, img, tile_m, lights_per_m2, px_per_m, size_m):
    h, w = img.shape[:2]
    step = tile_m * px_per_m
    # Each tile a little lighter or darker than its neighbours, so the grid does not repeat exactly.
    tiles = rng.normal(1.0, 0.04, (int(h / step) + 1, int(w / step) + 1, 1)).astype(np.float32)
    shade = cv2.resize(tiles, (int(tiles.shape[1] * step), int(tiles.shape[0] * step)),
                       interpolation=cv2.INTER_NEAREST)[:h, :w, None]
    img[:] = np.clip(img * shade, 0, 255).astype(np.uint8)
    line = (150, 150, 146)
    for x in np.arange(step, w, step):
        cv2.line(img, (int(x), 0), (int(x), h - 1), line, 1, cv2.LINE_AA)
    for y in np.arange(step, h, step):
        cv2.line(img, (0, int(y)), (w - 1, int(y)), line, 1, cv2.LINE_AA)
    nx, ny = max(1, int(size_m[0] / tile_m)), max(1, int(size_m[1] / tile_m))
    cells = rng.choice(nx * ny, min(nx * ny, rng.poisson(lights_per_m2 * size_m[0] * size_m[1])),
                       replace=False)
    for cell in cells:
        x0, y0 = (cell % nx) * step, (cell // nx) * step
        span = 2 * step if rng.random() < 0.5 else step
        cv2.rectangle(img, (int(x0 + 3), int(y0 + 3)), (int(x0 + span - 3), int(y0 + step - 3)),
                      (255, 255, 250), -1)


def surface_texture(rng, size_m, material, px_per_m) -> np.ndarray:
    """One surface's RGB texture [h, w, 3] uint8 at `px_per_m` texels per metre."""
    w = max(2, math.ceil(size_m[0] * px_per_m))
    h = max(2, math.ceil(size_m[1] * px_per_m))
    base = np.asarray(material["base"], np.float32)
    noise = _smooth_noise(rng, h, w, size_m, float(material["noise_scale_m"]))
    img = base * (1.0 + float(material["noise"]) * noise)
    img = np.clip(img, 0, 255).astype(np.uint8)
    area = size_m[0] * size_m[1]
    if "tile_m" in material:
        _draw_tiles(rng, img, float(material["tile_m"]), float(material["lights_per_m2"]),
                    px_per_m, size_m)
    _draw_shapes(rng, img, rng.poisson(float(material["shapes_per_m2"]) * area), px_per_m)
    _draw_text(rng, img, rng.poisson(float(material["text_per_m2"]) * area), px_per_m)
    grain = float(material["grain"])
    if grain > 0:
        g = 1.0 + grain * rng.standard_normal((h, w, 1)).astype(np.float32)
        img = np.clip(img * g, 0, 255).astype(np.uint8)
    return img


ATLAS_WIDTH = 8192  # OpenCV's remap needs images under 32767 pixels a side


@dataclass(frozen=True)
class Atlas:
    """Every surface's mip pyramid packed into one image, so OpenCV's remap can sample it.

    Each level sits in its own rectangle with a one-texel replicated border, so bilinear lookups
    never bleed into a neighbour. Tables are indexed [surface, level].
    """

    image: np.ndarray  # [H, ATLAS_WIDTH, 3] uint8 RGB
    x0: np.ndarray  # left texel of the level's interior
    y0: np.ndarray
    width: np.ndarray
    height: np.ndarray
    scale_s: np.ndarray  # texels per metre along s
    scale_t: np.ndarray  # texels per metre along t
    levels: int


def build_atlas(world: World, surfaces: Surfaces, seed: int, px_per_m: float, levels: int = 8) -> Atlas:
    n = len(surfaces.kind)
    pyramids = []
    for i in range(n):
        if surfaces.visible[i]:
            rng = np.random.default_rng(np.random.SeedSequence([seed, 0x7E, i]))
            level = surface_texture(rng, surfaces.size[i], world.materials[surfaces.material[i]], px_per_m)
        else:
            level = np.full((2, 2, 3), 128, np.uint8)
        pyramid = [level]
        for _ in range(levels - 1):
            if min(level.shape[:2]) >= 4:
                level = cv2.pyrDown(level)
            pyramid.append(level)
        pyramids.append(pyramid)
    # Shelf packing, tallest first.
    items = sorted(((p.shape[0], i, lv) for i, pyr in enumerate(pyramids) for lv, p in enumerate(pyr)),
                   reverse=True)
    x0 = np.zeros((n, levels), np.int64)
    y0 = np.zeros((n, levels), np.int64)
    x = y = shelf = 0
    for h, i, lv in items:
        w = pyramids[i][lv].shape[1]
        if x + w + 2 > ATLAS_WIDTH:
            x, y, shelf = 0, y + shelf, 0
        x0[i, lv], y0[i, lv] = x + 1, y + 1
        x, shelf = x + w + 2, max(shelf, h + 2)
    image = np.zeros((y + shelf, ATLAS_WIDTH, 3), np.uint8)
    width = np.zeros((n, levels), np.int64)
    height = np.zeros((n, levels), np.int64)
    for i, pyr in enumerate(pyramids):
        for lv, tex in enumerate(pyr):
            h, w = tex.shape[:2]
            height[i, lv], width[i, lv] = h, w
            image[y0[i, lv] - 1:y0[i, lv] + h + 1, x0[i, lv] - 1:x0[i, lv] + w + 1] = cv2.copyMakeBorder(
                tex, 1, 1, 1, 1, cv2.BORDER_REPLICATE)
    size = np.maximum(surfaces.size, 1e-6)
    return Atlas(image, x0.astype(np.float32), y0.astype(np.float32), width, height,
                 (width / size[:, :1]).astype(np.float32), (height / size[:, 1:2]).astype(np.float32),
                 levels)
