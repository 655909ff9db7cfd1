"""Join a session's chunk models into one: each chunk is brought into the first one's frame
through the keyframes it shares with the chunks before it, the points are triangulated again from
all matches at those poses, and one bundle adjustment of bounded cost refines the whole model.

The reference images are left out of the join and of the merged poses: a chunk that saw a
reference only weakly may hold it in the wrong place, and one such pose would bend the merge. The
map step registers them into the merged model afterwards, against all of the session's points.
Where overlapping chunks put the same keyframe in different places, the spread is kept per image
(`spread`), and the poses step flags such labels `chunks`.
"""

from __future__ import annotations

import logging
import time
from pathlib import Path

import numpy as np
import pycolmap

from visrssi.sfm.names import SfmError, is_reference

log = logging.getLogger(__name__)

# The least share of the shared images' 3D points that must reproject within the error below for
# two chunks to be joined (COLMAP's model_aligner defaults: 0.3 and 8 px).
MIN_INLIER_OBSERVATIONS = 0.3
MAX_REPROJECTION_PX = 8.0
# A join is kept when the shared keyframes' camera centres then agree to within this share of the
# chunk's median step between consecutive keyframes (a robot moves 0.3-0.5 m between keyframes,
# so 0.5 is a few decimetres): a wrong Sim3 puts them metres apart.
MAX_JOIN_STEPS = 0.5
MIN_SHARED_KEYFRAMES = 3
# The merged model's one bundle adjustment: its poses start from the chunks' own adjustments, so
# a bounded number of Ceres iterations (its default: 100) bounds its cost (docs/sfm.md).
MERGE_BA_ITERATIONS = 20


def without_references(rec: pycolmap.Reconstruction) -> pycolmap.Reconstruction:
    for image_id in list(rec.reg_image_ids()):
        if is_reference(rec.image(image_id).name):
            rec.deregister_frame(rec.image(image_id).frame_id)
    return rec


def median_step(rec: pycolmap.Reconstruction) -> float:
    centres = np.array([rec.image(i).projection_center() for i in sorted(rec.reg_image_ids())])
    return float(np.median(np.linalg.norm(np.diff(centres, axis=0), axis=1))) if len(centres) > 1 else 0.0


def join_error_steps(chunk: pycolmap.Reconstruction, target: pycolmap.Reconstruction,
                     shared: list[tuple[int, int]]) -> float:
    """The median distance between the shared keyframes' centres in `chunk` (already moved) and
    `target`, in `target`'s median keyframe steps."""
    distances = [np.linalg.norm(chunk.image(a).projection_center() - target.image(b).projection_center())
                 for a, b in shared]
    return float(np.median(distances)) / max(median_step(target), 1e-12)


def join(chunks: list[pycolmap.Reconstruction]) -> tuple[list[int], list[dict]]:
    """The indices of the chunks joined to the first one that holds a model (each moved into its
    frame, in place), and what each join found. A chunk is aligned to the nearest joined chunk
    before it that shares keyframes with it and agrees after the move, so a chunk that failed to
    join does not cut the session in two; one that joins nowhere is left out, and the map step
    registers its keyframes."""
    base = next(k for k, rec in enumerate(chunks) if rec.num_reg_images())
    joined, report = [base], [{"chunk": base, "joined_to": None}]
    for index in (k for k in range(len(chunks)) if k != base):
        chunk, entry = chunks[index], {"chunk": index, "joined_to": None, "tried": []}
        for target_index in reversed(joined):
            target = chunks[target_index]
            shared = chunk.find_common_reg_image_ids(target)
            if len(shared) < MIN_SHARED_KEYFRAMES:
                continue
            sim3 = pycolmap.align_reconstructions_via_reprojections(
                chunk, target, min_inlier_observations=MIN_INLIER_OBSERVATIONS, max_reproj_error=MAX_REPROJECTION_PX)
            if sim3 is None:
                entry["tried"].append({"chunk": target_index, "shared": len(shared), "error_steps": None})
                continue
            moved = pycolmap.Reconstruction(chunk)
            moved.transform(sim3)
            error = join_error_steps(moved, target, shared)
            entry["tried"].append({"chunk": target_index, "shared": len(shared), "error_steps": round(error, 3)})
            if error <= MAX_JOIN_STEPS:
                chunks[index] = moved
                joined.append(index)
                entry.update(joined_to=target_index, shared_keyframes=len(shared), error_steps=round(error, 3))
                break
        if entry["joined_to"] is None:
            log.warning("chunk %d joins no chunk before it (tried: %s); its keyframes are registered into the "
                        "merged model instead", index, entry["tried"])
        report.append(entry)
    return joined, report


def chosen_poses(chunks: list[pycolmap.Reconstruction], joined: list[int], times: dict[str, float],
                 centres_s: list[float]) -> tuple[dict[str, tuple[int, int]], list[dict]]:
    """Per keyframe, the (chunk, image id) whose pose it keeps, and the spread of its camera centre
    over the joined chunks that hold it (the farthest from their median). A keyframe in several
    chunks keeps the pose of the chunk whose middle lies nearest in time: farthest from that
    chunk's loose ends."""
    holders: dict[str, list[tuple[int, int]]] = {}
    for k in joined:
        for image_id in chunks[k].reg_image_ids():
            holders.setdefault(chunks[k].image(image_id).name, []).append((k, image_id))
    chosen, spread = {}, []
    for name, held in holders.items():
        chosen[name] = min(held, key=lambda h: abs(centres_s[h[0]] - times[name]))
        if len(held) > 1:
            points = np.array([chunks[k].image(i).projection_center() for k, i in held])
            spread.append({"name": name, "chunks": len(held),
                           "spread": float(np.max(np.linalg.norm(points - np.median(points, axis=0), axis=1)))})
    return chosen, spread


def posed_model(chunks: list[pycolmap.Reconstruction], chosen: dict[str, tuple[int, int]],
                database: Path) -> pycolmap.Reconstruction:
    """A model of every chosen image at its chosen pose, with its keypoints and no 3D points yet."""
    merged = pycolmap.Reconstruction()
    db = pycolmap.Database.open(database)
    try:
        for k, image_id in chosen.values():
            source = chunks[k].image(image_id)
            if not merged.exists_camera(source.camera_id):
                merged.add_camera_with_trivial_rig(chunks[k].camera(source.camera_id))
            keypoints = db.read_keypoints(image_id)[:, :2].astype(np.float64)
            image = pycolmap.Image(name=source.name, keypoints=keypoints, camera_id=source.camera_id,
                                   image_id=image_id)
            merged.add_image_with_trivial_frame(image, source.cam_from_world())
    finally:
        db.close()
    return merged


def refine(rec: pycolmap.Reconstruction, fixed_camera: bool, num_threads: int) -> None:
    """One bundle adjustment of the whole merged model (the chunks were adjusted one by one)."""
    options = pycolmap.BundleAdjustmentOptions(refine_focal_length=not fixed_camera,
                                               refine_extra_params=not fixed_camera, print_summary=False)
    options.ceres.solver_options.num_threads = num_threads
    options.ceres.solver_options.max_num_iterations = MERGE_BA_ITERATIONS
    pycolmap.bundle_adjustment(rec, options)


def merge(chunk_dirs: list[Path], database: Path, image_root: Path, work_dir: Path, times: dict[str, float],
          centres_s: list[float], options: pycolmap.IncrementalPipelineOptions, fixed_camera: bool,
          num_threads: int) -> tuple[pycolmap.Reconstruction, dict, list[dict]]:
    """The merged model (keyframes only), the merge's report and the per-keyframe spread (model
    units) between chunks. `times`: each keyframe's seconds from the session's start; `centres_s`:
    each chunk's middle."""
    started = time.perf_counter()
    chunks = [without_references(pycolmap.Reconstruction(str(path))) for path in chunk_dirs]
    if not any(rec.num_reg_images() for rec in chunks):
        raise SfmError(f"no chunk of {chunk_dirs[0].parent} holds a model to merge")
    joined, joins = join(chunks)
    chosen, spread = chosen_poses(chunks, joined, times, centres_s)
    merged = posed_model(chunks, chosen, database)
    work_dir.mkdir(parents=True, exist_ok=True)
    log.info("triangulating the merged model of %d keyframes from all matches", merged.num_reg_images())
    merged = pycolmap.triangulate_points(merged, database, image_root, work_dir, clear_points=True, options=options)
    ba_started = time.perf_counter()
    log.info("bundle adjustment of the merged model (%d images, %d points)", merged.num_reg_images(),
             merged.num_points3D())
    refine(merged, fixed_camera, num_threads)
    report = {"chunks": len(chunks), "joined": len(joined), "joins": joins, "images": merged.num_reg_images(),
              "points3D": merged.num_points3D(), "bundle_adjustment_s": round(time.perf_counter() - ba_started, 2),
              "seconds": round(time.perf_counter() - started, 2)}
    log.info("merge: %s", {k: v for k, v in report.items() if k != "joins"})
    return merged, report, spread
