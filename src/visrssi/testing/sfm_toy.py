"""A synthetic SfM model for the alignment tests: six surveyed reference cameras, a 12-image
session track, and 3-D points that the references share with track images."""

import numpy as np
import pandas as pd
import pycolmap

from visrssi.sfm.settings import AlignSettings

# World positions of six reference cameras, and a world-from-model Sim3 (scale 2, 90 deg about z).
SURVEY = {"r1.jpg": [1.0, 1.0, 1.2], "r2.jpg": [9.0, 1.0, 1.2], "r3.jpg": [9.0, 7.0, 1.2], "r4.jpg": [2.0, 6.0, 1.5],
          "r5.jpg": [14.0, 2.0, 1.2], "r6.jpg": [12.0, 9.0, 1.3]}
FOUR = ["r1.jpg", "r2.jpg", "r3.jpg", "r4.jpg"]
WORLD_FROM_MODEL = pycolmap.Sim3d(2.0, pycolmap.Rotation3d(np.array([0, 0, np.sqrt(0.5), np.sqrt(0.5)])),
                                  np.array([3.0, -1.0, 0.5]))
# A second part of the same model at a fifth of the first part's scale, as after a weak joint.
OTHER_WORLD_FROM_MODEL = pycolmap.Sim3d(10.0, pycolmap.Rotation3d(), np.array([-4.0, 2.0, 0.0]))
# The session: 12 images one second apart, driving east at 0.4 m/s.
TRACK = np.array([[1.0 + 0.4 * i, 4.0, 1.2] for i in range(12)])
POINTS_PER_PAIR = 5
# cam_from_world rotation of a level camera looking along world +y: image x is world x, image down world -z.
LEVEL_CAMERA = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
# write_model arguments for a model in two parts: images 6-11 and the references they see (r3, r5,
# r6) grew on at OTHER_WORLD_FROM_MODEL's scale, images 0-5 with r1, r2, r4 at WORLD_FROM_MODEL's.
TWO_PARTS = {
    "world_from_model": {i: OTHER_WORLD_FROM_MODEL for i in range(6, 12)}
    | dict.fromkeys(["r3.jpg", "r5.jpg", "r6.jpg"], OTHER_WORLD_FROM_MODEL),
    "shared": {r: range(6) for r in ("r1.jpg", "r2.jpg", "r4.jpg")} | {r: range(6, 12) for r in ("r3.jpg", "r5.jpg", "r6.jpg")},
}


def session_image(i: int) -> str:
    return f"images/{i:06d}.jpg"


def write_model(folder, references, survey=SURVEY, world_from_model=None, track_world=TRACK, shared=None,
                level=False):
    """A model whose cameras sit where their world-from-model Sim3 (WORLD_FROM_MODEL unless
    `world_from_model` names another, by reference or track index) maps them onto their world
    centres, with 3-D points that each reference shares with track images (`shared`, by default
    each with all of them). The cameras look along the model's axes, or with `level` as a ground
    robot's do: horizontally, image down along the world's -z."""
    world_from_model = world_from_model or {}
    shared = shared or {r: list(range(len(track_world))) for r in references}
    rec = pycolmap.Reconstruction()
    rec.add_camera_with_trivial_rig(pycolmap.Camera.create_from_model_name(1, "PINHOLE", 500.0, 640, 480))
    cameras = [(f"reference/images/{r}", survey[r], world_from_model.get(r, WORLD_FROM_MODEL)) for r in references]
    cameras += [(f"sessions/s01/{session_image(i)}", centre, world_from_model.get(i, WORLD_FROM_MODEL))
                for i, centre in enumerate(track_world)]
    points_per_image = POINTS_PER_PAIR * (len(references) + len(track_world))
    for image_id, (name, world_centre, sim3) in enumerate(cameras, start=1):
        centre = sim3.inverse() * np.asarray(world_centre, dtype=float)
        rotation = LEVEL_CAMERA @ sim3.rotation.matrix() if level else np.eye(3)
        points2D = pycolmap.Point2DList([pycolmap.Point2D(np.array([320.0, 240.0])) for _ in range(points_per_image)])
        rec.add_image_with_trivial_frame(pycolmap.Image(name=name, points2D=points2D, camera_id=1, image_id=image_id),
                                         pycolmap.Rigid3d(pycolmap.Rotation3d(rotation), -rotation @ centre))
    used: dict[int, int] = {}  # point2D slots taken per image
    for r_index, reference in enumerate(references, start=1):
        for i in shared.get(reference, []):
            image_id = len(references) + 1 + i
            for _ in range(POINTS_PER_PAIR):
                track = pycolmap.Track()
                for observer in (r_index, image_id):
                    track.add_element(observer, used.get(observer, 0))
                    used[observer] = used.get(observer, 0) + 1
                rec.add_point3D(rec.image(image_id).projection_center(), track)
    folder.mkdir()
    rec.write(folder)
    return folder


def write_locations(path, survey):
    path.write_text("".join(f"{name} {x} {y} {z}\n" for name, (x, y, z) in survey.items()))
    return path


def write_keyframes(path, count=len(TRACK)):
    pd.DataFrame({"image": [session_image(i) for i in range(count)], "t": np.arange(count, dtype="int64") * 10**9,
                  "usable": True, "keyframe": True}).to_parquet(path)
    return path


# The alignment settings the toy model is built for.
ALIGN_SETTINGS = AlignSettings(min_common_images=3, max_error_m=0.25, max_outlier_fraction=0.2, max_speed_m_s=1.0,
                               min_kept_fraction=0.5, planar_prior=True)


def aligned_centres(tmp_path) -> dict[int, np.ndarray]:
    """Track index -> camera centre of the session images registered in the aligned model."""
    aligned = pycolmap.Reconstruction(tmp_path / "aligned")
    out = {}
    for i in range(len(TRACK)):
        image = aligned.find_image_with_name(f"sessions/s01/{session_image(i)}")
        if image is not None and image.has_pose:
            out[i] = image.projection_center()
    return out
