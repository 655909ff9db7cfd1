"""The planar motion prior: a ground robot's camera moves at one height, so the plane of its camera
centres is the floor's, and its normal the vertical.

With the vertical known, the model-to-world similarity is a rotation about the vertical, a scale
and a shift: two reference images fix it, and so do references that stand in a line along a
corridor, which leave a full 3-D Sim3 free to spin about that line. The alignment step uses it
when the references are too few or in a line for a 3-D Sim3 (docs/sfm.md).
"""

from __future__ import annotations

from itertools import combinations

import numpy as np
import pycolmap
from scipy.spatial.transform import Rotation

# The plane of the camera centres is trusted as the floor when the track is this many times wider
# across its main direction than the centres scatter off the plane (a walk with turns, not a line).
MIN_PLANE_ASPECT = 10.0


class PlanarPriorError(ValueError):
    """The camera centres give no floor plane (they lie in a line)."""


def line_spread(points: np.ndarray) -> float:
    """RMS distance of `points` (n x 3) from their best-fitting straight line (0 for two points)."""
    centred = points - points.mean(axis=0)
    singular = np.linalg.svd(centred, compute_uv=False)
    return float(np.sqrt(np.sum(singular[1:] ** 2) / len(points)))


def level_rotation(centres: np.ndarray, down: np.ndarray) -> np.ndarray:
    """The rotation (3 x 3) that turns the normal of the camera centres' plane into +z, pointing up:
    away from the cameras' mean image-down direction `down` (n x 3, model frame)."""
    centred = centres - centres.mean(axis=0)
    _, singular, axes = np.linalg.svd(centred, full_matrices=False)
    if len(centres) < 3 or singular[1] < MIN_PLANE_ASPECT * singular[2]:
        raise PlanarPriorError(
            f"the {len(centres)} registered camera centres lie in a line rather than spanning a floor plane "
            f"(spread across the line {singular[1] / np.sqrt(len(centres)):.3g}, off the plane "
            f"{singular[2] / np.sqrt(len(centres)):.3g} model units)")
    up = axes[2] if axes[2] @ down.mean(axis=0) < 0 else -axes[2]
    return Rotation.align_vectors([[0.0, 0.0, 1.0]], [up])[0].as_matrix()


def similarity_2d(source: np.ndarray, target: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """Least-squares scale, rotation (2 x 2) and shift with target ~ scale * R @ source + shift
    (Umeyama, n x 2 points)."""
    mean_s, mean_t = source.mean(axis=0), target.mean(axis=0)
    s, t = source - mean_s, target - mean_t
    u, sigma, vt = np.linalg.svd(t.T @ s)
    sign = np.diag([1.0, np.sign(np.linalg.det(u @ vt))])
    rotation = u @ sign @ vt
    scale = float(np.trace(np.diag(sigma) @ sign) / np.sum(s ** 2))
    return scale, rotation, mean_t - scale * rotation @ mean_s


def floor_sim3(level: np.ndarray, model: np.ndarray, world: np.ndarray) -> pycolmap.Sim3d:
    """The Sim3 that levels model points (n x 3) by `level`, then maps them onto `world` by a
    similarity in the floor plane and a height shift."""
    levelled = model @ level.T
    scale, rotation_2d, shift = similarity_2d(levelled[:, :2], world[:, :2])
    rotation = np.eye(3)
    rotation[:2, :2] = rotation_2d
    height = float(np.mean(world[:, 2] - scale * levelled[:, 2]))
    return pycolmap.Sim3d(scale, pycolmap.Rotation3d(rotation @ level), np.array([*shift, height]))


def robust_floor_sim3(level: np.ndarray, model: np.ndarray, world: np.ndarray, max_error_m: float,
                      min_inliers: int) -> pycolmap.Sim3d | None:
    """`floor_sim3` from every pair of points in turn (the references are few, so all pairs are
    tried, which needs no random seed); the one with the most points within `max_error_m` (then the
    smallest error) is refitted on them. None when none has `min_inliers`."""
    best = None
    for pair in combinations(range(len(model)), 2):
        pair = list(pair)
        if np.linalg.norm(world[pair[0], :2] - world[pair[1], :2]) < max_error_m:
            continue
        sim3 = floor_sim3(level, model[pair], world[pair])
        errors = np.linalg.norm(np.array([sim3 * p for p in model]) - world, axis=1)
        inliers = errors <= max_error_m
        key = (int(inliers.sum()), -float(errors[inliers].sum()))
        if best is None or key > best[0]:
            best = (key, inliers)
    if best is None or best[0][0] < min_inliers:
        return None
    return floor_sim3(level, model[best[1]], world[best[1]])
