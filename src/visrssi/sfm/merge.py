"""Join a session's chunk models into one: each chunk is moved into world metres by its own
reference images (align.py, part by part), then each is brought into the frame of a neighbour
through the keyframes they share, which places it more precisely than a few references do, unless
that puts it away from where its own references do. The points are then triangulated again from
all matches at those poses, one bundle adjustment of bounded cost refines the whole model, and
what it lacks is registered into it, each image against the points around it, then adjusted
together with the model's poses fixed. The merge so costs about the same per keyframe whatever
the session's length (0.079 CPU s at 900 s, 0.088 at 1800 s, where COLMAP's point triangulator,
its iterative solver and its pipeline registering into the whole model cost 0.32 at 1800 s); only
the one adjustment still grows faster than the session (docs/measurements/sfm.md, "A merge that
does not grow with the session").

Why the references check the joins: a chunk can hold a joint that nothing inside it shows (at
900 s, chunk c00's last 50 keyframes turned up to 3.7 m off while its references, all seen before
them, aligned within 3 cm; docs/measurements/sfm.md). Joined through those keyframes, every later
chunk took on the turn. Checked by their own references, the next chunk keeps its own placement,
the two chunks disagree about the shared keyframes, and a keyframe that overlapping chunks put
apart keeps neither pose: it is registered into the merged model afresh, against the points
around it.

A chunk can also bend away in its middle, far from any overlap, smoothly enough that its track does
not split (at 900 s, an incremental c00 put keyframes 82-144 up to 8 m off). Its own references
show it: the ones seen there lie metres from their survey while the others align the chunk. So
each reference that lies more than `align.max_error_m` off takes out the stretch of the chunk
nearer in time to it than to any other reference, and those keyframes are registered afresh.
This is what lets a chunk be mapped once, incrementally, without the global fallback that cost
as much again (docs/measurements/sfm.md).

The reference images are left out of the merged poses: a chunk that saw a reference only weakly
may hold it in the wrong place, and one such pose would bend the merge. They are registered into
the merged model afterwards, with the keyframes it lacks. `agreement` gives, per keyframe held by
several chunks, how far apart they put it and how far the merged model puts it from the nearest of
them; the poses step flags a label `chunks` that agrees with none.
"""

from __future__ import annotations

import logging
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pycolmap

from visrssi.sfm.align import AlignmentError, align_model, session_track, shared_points, to_world
from visrssi.sfm.chunks import Chunk
from visrssi.sfm.names import SfmError, is_reference, session_images
from visrssi.sfm.settings import AlignSettings
from visrssi.sfm.track import drivable_pieces

log = logging.getLogger(__name__)

# The least share of the shared images' 3D points that must reproject within the error below for
# two chunks to be joined (COLMAP's model_aligner defaults: 0.3 and 8 px).
MIN_INLIER_OBSERVATIONS = 0.3
MAX_REPROJECTION_PX = 8.0
# A join is kept when the shared keyframes' camera centres then agree to within this share of the
# chunk's median step between consecutive keyframes (a robot moves 0.3-0.5 m between keyframes,
# so 0.5 is a few decimetres): a wrong Sim3 puts them metres apart. Chunks that put one keyframe
# further apart than this leave it to be registered afresh.
MAX_JOIN_STEPS = 0.5
MIN_SHARED_KEYFRAMES = 3
# A chunk holds few references (3-8), and one seen from a stretch that bent away lies metres off:
# with the align step's outlier share (align.max_outlier_fraction, 0.2) none of 4 may be left out,
# and the chunk would not be placed at all. Such a chunk is placed by the majority of its
# references instead; without_disputed_stretches then takes out what the others dispute.
MAJORITY_OUTLIER_FRACTION = 0.5
# The merged model's one bundle adjustment: its poses start from the chunks' own adjustments, so
# a bounded number of Ceres iterations (its default: 100) bounds its cost (docs/sfm.md). It is what
# closes the session's loops across the chunks: without it the labels at 900 s lay 58 mm from the
# truth (median) instead of 8 mm (docs/measurements/sfm.md).
MERGE_BA_ITERATIONS = 20
# Above 1000 images COLMAP leaves Ceres' direct sparse solver for an iterative one, which on a
# session's chain of keyframes took 7x the time for 2x the images (227 s at 1800 s against 31 s at
# 900 s); kept, the direct one took 70 s at 1800 s (docs/measurements/sfm.md).
MERGE_BA_DIRECT_SPARSE_IMAGES = 100_000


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


def place_in_world(chunks: list[pycolmap.Reconstruction], spans: list[Chunk], keyframes: pd.DataFrame,
                   locations: dict, session: str, settings: AlignSettings) -> tuple[list[int], list[dict]]:
    """The indices of the chunks that their own reference images align (align.py), each moved into
    world metres in place, part by part (images on no part left out) and without the stretches a
    reference disputes (`without_disputed_stretches`), and those stretches."""
    placed, disputed = [], []
    held = [{name for _, name, _ in session_images(rec, session)} for rec in chunks]
    for index, (rec, span) in enumerate(zip(chunks, spans)):
        if not rec.num_reg_images():
            continue
        try:
            parts, track, _ = align_chunk(rec, locations, span.keyframes_in(keyframes), session, settings)
        except AlignmentError as error:
            log.warning("chunk %s does not align by its references (%s); it is joined through its keyframes",
                        span.name, error)
            continue
        to_world(rec, parts, track)
        elsewhere = set().union(*(names for k, names in enumerate(held) if k != index))
        disputed += [{"chunk": index, **stretch} for stretch in
                     without_disputed_stretches(rec, span.keyframes_in(keyframes), locations, session, settings,
                                                elsewhere)]
        placed.append(index)
    return placed, disputed


def align_chunk(rec: pycolmap.Reconstruction, locations: dict, keyframes: pd.DataFrame, session: str,
                settings: AlignSettings) -> tuple[list, pd.DataFrame, dict]:
    """`align.align_model` of a chunk, or where that fails, the same by the majority of its
    references (`MAJORITY_OUTLIER_FRACTION`)."""
    try:
        return align_model(rec, locations, keyframes, session, settings)
    except AlignmentError as error:
        log.info("aligning the chunk again by the majority of its references: %s", error)
        return align_model(rec, locations, keyframes, session,
                           replace(settings, max_outlier_fraction=MAJORITY_OUTLIER_FRACTION))


def distances_from_survey(rec: pycolmap.Reconstruction, locations: dict) -> dict[str, float]:
    """Per surveyed reference image with a pose in `rec` (world metres), how far (m) it lies from
    its survey."""
    distances = {}
    for name, survey in sorted(locations.items()):
        image = rec.find_image_with_name(name)
        if image is not None and image.has_pose:
            distances[name] = float(np.linalg.norm(image.projection_center() - survey))
    return distances


def without_references_off_survey(rec: pycolmap.Reconstruction, locations: dict,
                                  max_error_m: float) -> dict[str, float]:
    """Unregister from `rec` (world metres) each reference image more than `max_error_m` from its
    survey; return those and their distances (m)."""
    off = {name: distance for name, distance in distances_from_survey(rec, locations).items() if distance > max_error_m}
    for name in off:
        rec.deregister_frame(rec.find_image_with_name(name).frame_id)
    return off


def reference_sightings(rec: pycolmap.Reconstruction, track: pd.DataFrame, pieces: np.ndarray, locations: dict,
                        max_error_m: float) -> list[tuple[str, int, float, bool]]:
    """Per reference image in `rec` (world metres) that shares points with the `track`: its name,
    the piece and time (s) of the track image it shares the most points with, and whether it lies
    more than `max_error_m` from its survey."""
    row_of_image = {image_id: row for row, image_id in enumerate(track["image_id"])}
    sightings = []
    for name, distance in distances_from_survey(rec, locations).items():
        seen = shared_points(rec, rec.find_image_with_name(name).image_id)
        shared = {image_id: count for image_id, count in seen.items() if image_id in row_of_image}
        if shared:
            row = row_of_image[min(shared, key=lambda image_id: (-shared[image_id], image_id))]
            sightings.append((name, int(pieces[row]), float(track.at[row, "t_s"]), distance > max_error_m))
    return sightings


def without_disputed_stretches(rec: pycolmap.Reconstruction, keyframes: pd.DataFrame, locations: dict, session: str,
                               settings: AlignSettings, held_elsewhere: set[str] = frozenset()) -> list[dict]:
    """Take out of a chunk in world metres each reference image that lies more than
    `align.max_error_m` from its survey, with the stretch of the track it disputes: the images of
    its drivable piece (track.py) nearer in time to it than to any other reference of that piece,
    but none that another chunk holds too (`held_elsewhere`, session-relative names).
    Return the stretches taken out. Such a stretch bent away inside the chunk smoothly enough that
    the track does not split there, and away from the overlaps where a neighbour would dispute it
    (docs/sfm.md, "Long sessions"); the map step registers its keyframes afresh into the merged
    model, against the points of the chunks around it. In an overlap the two chunks' agreement
    decides instead (`chosen_poses`): a reference can lie off by itself, seen weakly, while its
    stretch is right, and taking that out would leave the other chunk's pose there unchecked (the
    tiny twin's c01 in tests/test_sfm_chunks.py, beside the turned end of c00)."""
    track = session_track(rec, keyframes, session)
    pieces = drivable_pieces(track["t_s"].to_numpy(), track[["cx", "cy", "cz"]].to_numpy(),
                             settings.max_speed_m_s, settings.max_error_m)
    sightings = reference_sightings(rec, track, pieces, locations, settings.max_error_m)
    t_s, taken_out, report = track["t_s"].to_numpy(), np.zeros(len(track), dtype=bool), []
    for name, piece, seen_s, off in sightings:
        if not off:
            continue
        others = [other_s for other, other_piece, other_s, _ in sightings if other_piece == piece and other != name]
        nearest = np.all([np.abs(t_s - seen_s) < np.abs(t_s - other_s) for other_s in others], axis=0)
        rows = (pieces == piece) & nearest & ~track["name"].isin(held_elsewhere).to_numpy()
        taken_out |= rows
        if rows.any():
            names = track.loc[rows, "name"]
            report.append({"reference": name, "images": int(rows.sum()), "first_image": names.iloc[0],
                           "last_image": names.iloc[-1]})
    without_references_off_survey(rec, locations, settings.max_error_m)
    for image_id in track.loc[taken_out, "image_id"]:
        rec.deregister_frame(rec.image(image_id).frame_id)
    return report


def centres_by_name(rec: pycolmap.Reconstruction) -> dict[str, np.ndarray]:
    return {rec.image(i).name: rec.image(i).projection_center() for i in rec.reg_image_ids()}


def join(chunks: list[pycolmap.Reconstruction], placed: list[int], max_error_m: float) -> tuple[list[int], list[dict]]:
    """The indices of the chunks in one frame, and how each got there. Each chunk after the first
    one there is moved (in place) into the frame of the nearest joined chunk that shares keyframes
    with it and agrees after the move, as precise as the shared points make it; but a chunk that
    its own references `placed` keeps that placement where the join puts it more than
    `max_error_m` (median) from it: the join then passed through a joint in the other chunk. The
    first chunk is the first placed one, or without any, the first that holds a model. A chunk
    that joins nowhere and is not placed is left out, and the map step registers its keyframes."""
    base = placed[0] if placed else next(k for k, rec in enumerate(chunks) if rec.num_reg_images())
    joined, report = [base], {base: {"chunk": base, "placed_by": "references" if placed else None}}
    for index in (k for k in range(len(chunks)) if k != base):
        chunk, entry = chunks[index], {"chunk": index, "placed_by": None, "tried": []}
        for target_index in sorted(joined, key=lambda k: (abs(k - index), k)):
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
            tried = {"chunk": target_index, "shared": len(shared), "error_steps": round(error, 3)}
            if index in placed:
                own, now = centres_by_name(chunk), centres_by_name(moved)
                moved_m = float(np.median([np.linalg.norm(now[name] - own[name]) for name in own]))
                tried["from_references_m"] = round(moved_m, 3)
            entry["tried"].append(tried)
            if tried["error_steps"] <= MAX_JOIN_STEPS and tried.get("from_references_m", 0.0) <= max_error_m:
                chunks[index] = moved
                entry.update(placed_by="keyframes", joined_to=target_index)
                break
        if entry["placed_by"] is None and index in placed:
            entry["placed_by"] = "references"
        if entry["placed_by"] is not None:
            joined.append(index)
        elif chunk.num_reg_images():
            log.warning("chunk %d joins no chunk and its references do not align it (tried: %s); its keyframes "
                        "are registered into the merged model instead", index, entry["tried"])
        report[index] = entry
    return sorted(joined), [report[k] for k in sorted(report)]


def chosen_poses(chunks: list[pycolmap.Reconstruction], joined: list[int], times: dict[str, float],
                 centres_s: list[float]) -> tuple[dict[str, tuple[int, int]], dict[str, np.ndarray]]:
    """Per keyframe, the (chunk, image id) whose pose it keeps, and per keyframe held by several
    joined chunks their camera centres (one row each). A keyframe in several chunks keeps the pose
    of the chunk whose middle lies nearest in time, farthest from that chunk's loose ends, where
    they put it within MAX_JOIN_STEPS keyframe steps of each other; further apart, it keeps none."""
    holders: dict[str, list[tuple[int, int]]] = {}
    for k in joined:
        for image_id in chunks[k].reg_image_ids():
            holders.setdefault(chunks[k].image(image_id).name, []).append((k, image_id))
    step = float(np.median([median_step(chunks[k]) for k in joined]))
    chosen, centres = {}, {}
    for name, held in holders.items():
        if len(held) > 1:
            centres[name] = np.array([chunks[k].image(i).projection_center() for k, i in held])
            if largest_distance(centres[name]) > MAX_JOIN_STEPS * step:
                continue
        chosen[name] = min(held, key=lambda h: abs(centres_s[h[0]] - times[name]))
    return chosen, centres


def largest_distance(points: np.ndarray) -> float:
    return float(max(np.linalg.norm(a - b) for a in points for b in points))


def agreement(rec: pycolmap.Reconstruction, centres: dict[str, np.ndarray]) -> list[dict]:
    """Per keyframe that several chunks hold and `rec` (the merged model) registers: how far apart
    the chunks put it (`apart`), and how far `rec` puts it from the nearest of them (`spread`), in
    `rec`'s units."""
    rows = []
    for image_id in rec.reg_image_ids():
        name = rec.image(image_id).name
        if name in centres:
            off = np.linalg.norm(centres[name] - rec.image(image_id).projection_center(), axis=1)
            rows.append({"name": name, "chunks": len(centres[name]), "apart": largest_distance(centres[name]),
                         "spread": float(off.min())})
    return sorted(rows, key=lambda row: row["name"])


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


def adjustment_options(options: pycolmap.IncrementalPipelineOptions) -> pycolmap.BundleAdjustmentOptions:
    """The merge's bundle adjustments: at most MERGE_BA_ITERATIONS, on Ceres' direct sparse solver,
    with the camera refined or not as the mapping refines it, and a robust loss (COLMAP's local
    adjustments' soft L1): with squared errors the observations that the chunks' own rounds of
    filtering would have removed bent a stretch before a gap at 1800 s up to 0.24 m off; robust,
    the labels lay 6.3 mm from the truth (median) against 9.0 mm (docs/measurements/sfm.md)."""
    ba = pycolmap.BundleAdjustmentOptions(refine_focal_length=options.ba_refine_focal_length,
                                          refine_extra_params=options.ba_refine_extra_params, print_summary=False)
    ba.ceres.loss_function_type = pycolmap.LossFunctionType.SOFT_L1
    ba.ceres.max_num_images_direct_sparse_cpu_solver = MERGE_BA_DIRECT_SPARSE_IMAGES
    ba.ceres.solver_options.num_threads = options.num_threads
    ba.ceres.solver_options.max_num_iterations = MERGE_BA_ITERATIONS
    return ba


def refine(rec: pycolmap.Reconstruction, options: pycolmap.IncrementalPipelineOptions) -> None:
    """One bundle adjustment of the whole merged model (the chunks were adjusted one by one)."""
    pycolmap.bundle_adjustment(rec, adjustment_options(options))


def adjust_registered(rec: pycolmap.Reconstruction, image_ids: list[int],
                      options: pycolmap.IncrementalPipelineOptions) -> None:
    """One bundle adjustment of the images registered into `rec` and the points they see, every other
    pose held fixed: registered one at a time, a run of them bridging a stretch drifts from one to
    the next (at 900 s, keyframes 258-291, registered where two chunks disagreed, lay 49 mm from
    the truth, median, and 14 mm once adjusted together; docs/measurements/sfm.md). Its size is
    theirs, not the model's."""
    if not image_ids:
        return
    config = pycolmap.BundleAdjustmentConfig()
    for image_id in image_ids:
        config.add_image(image_id)
        # Variable points bring in their other observations, from fixed poses (a point seen beyond the
        # adjusted images is otherwise held fixed).
        for point2D in rec.image(image_id).points2D:
            if point2D.has_point3D():
                config.add_variable_point(point2D.point3D_id)
    pycolmap.create_default_bundle_adjuster(adjustment_options(options), config, rec).solve()


def database_cache(database: Path, options: pycolmap.IncrementalPipelineOptions,
                   names: list[str]) -> pycolmap.DatabaseCache:
    """The matches among `names` as COLMAP's incremental mapper reads them."""
    db = pycolmap.Database.open(database)
    try:
        return pycolmap.DatabaseCache.create(db, pycolmap.DatabaseCacheOptions(
            min_num_matches=options.min_num_matches, ignore_watermarks=options.ignore_watermarks,
            image_names=set(names)))
    finally:
        db.close()


def triangulate(mapper: pycolmap.IncrementalMapper, rec: pycolmap.Reconstruction,
                options: pycolmap.IncrementalPipelineOptions) -> None:
    """The points of every posed image of `rec` from all its matches, at the chunks' poses, those
    with a large reprojection error or a small triangulation angle left out; without the
    points-only adjustments of `pycolmap.triangulate_points` (133 s at 1800 s): `refine` adjusts
    them with the poses. Without this filtering (and `adjust_registered`) the labels at 1800 s lay
    23 mm from the truth (median) against 9 mm with them (docs/measurements/sfm.md)."""
    triangulation = options.get_triangulation()
    for image_id in sorted(rec.reg_image_ids()):
        mapper.triangulate_image(triangulation, image_id)
    mapper.complete_and_merge_tracks(triangulation)
    mapper.filter_points(options.get_mapper())


def register_locally(mapper: pycolmap.IncrementalMapper, rec: pycolmap.Reconstruction,
                     options: pycolmap.IncrementalPipelineOptions) -> list[str]:
    """Register into `rec` what it lacks of the mapper's images, best seen first, each against
    the points around it (absolute pose from its 2D-3D matches, its points triangulated, a local
    bundle adjustment of the images it shares points with), the poses `rec` holds fixed; return
    the names registered. Each image costs what its neighbourhood does, whatever the model's size:
    COLMAP's pipeline (`mapping.register_into`) also refines the whole model as it goes, which at
    1800 s was 213 of its 283 s (docs/measurements/sfm.md)."""
    mapper_options = options.get_mapper()
    mapper_options.fix_existing_frames = True
    triangulation, local = options.get_triangulation(), options.get_local_bundle_adjustment()
    registered = []
    while candidates := mapper.find_next_images(mapper_options, structure_less=False):
        image_id = next((i for i in candidates if mapper.register_next_image(mapper_options, i)), None)
        if image_id is None:
            break
        mapper.triangulate_image(triangulation, image_id)
        mapper.iterative_local_refinement(options.ba_local_max_refinements, options.ba_local_max_refinement_change,
                                          mapper_options, local, triangulation, image_id)
        registered.append(rec.image(image_id).name)
    return registered


def merge(chunk_dirs: list[Path], spans: list[Chunk], database: Path, names: list[str], keyframes: pd.DataFrame,
          times: dict[str, float], locations: dict, session: str, align_settings: AlignSettings,
          options: pycolmap.IncrementalPipelineOptions) -> tuple[pycolmap.Reconstruction, dict, dict[str, np.ndarray]]:
    """The merged model of the images among `names` (the session's keyframes and the reference
    images; in world metres where a chunk's references align it), the merge's report and the camera
    centres of each keyframe several chunks hold (for `agreement`). `times`: each keyframe's
    seconds from the session's start."""
    started = time.perf_counter()
    chunks = [pycolmap.Reconstruction(str(path)) for path in chunk_dirs]
    if not any(rec.num_reg_images() for rec in chunks):
        raise SfmError(f"no chunk of {chunk_dirs[0].parent} holds a model to merge")
    placed, disputed = place_in_world(chunks, spans, keyframes, locations, session, align_settings)
    chunks = [without_references(rec) for rec in chunks]
    joined, joins = join(chunks, placed, align_settings.max_error_m)
    chosen, centres = chosen_poses(chunks, joined, times, [(span.start_s + span.end_s) / 2 for span in spans])
    triangulation_started = time.perf_counter()
    merged = posed_model(chunks, chosen, database)
    cache = database_cache(database, options, names)
    mapper = pycolmap.IncrementalMapper(cache)
    mapper.begin_reconstruction(merged)
    log.info("triangulating the merged model of %d keyframes from all matches", merged.num_reg_images())
    triangulate(mapper, merged, options)
    ba_started = time.perf_counter()
    log.info("bundle adjustment of the merged model (%d images, %d points)", merged.num_reg_images(),
             merged.num_points3D())
    refine(merged, options)
    adjusted_s = time.perf_counter()
    registered = register_locally(mapper, merged, options)
    adjust_registered(merged, [merged.find_image_with_name(name).image_id for name in registered], options)
    mapper.end_reconstruction(False)
    missing = [name for name in names if not is_reference(name) and name not in chosen]
    report = {"chunks": len(chunks), "joined": len(joined), "in_world": bool(placed), "joins": joins,
              "disputed": disputed,
              "images": len(chosen), "keyframes_apart": len(centres) - sum(n in chosen for n in centres),
              "points3D": merged.num_points3D(),
              "registered": {"missing": len(missing), "registered": sum(not is_reference(n) for n in registered),
                             "references_registered": sum(is_reference(n) for n in registered),
                             "seconds": round(time.perf_counter() - adjusted_s, 2)},
              "triangulation_s": round(ba_started - triangulation_started, 2),
              "bundle_adjustment_s": round(adjusted_s - ba_started, 2),
              "seconds": round(time.perf_counter() - started, 2)}
    log.info("merge: %s", {k: v for k, v in report.items() if k != "joins"})
    return merged, report, centres
