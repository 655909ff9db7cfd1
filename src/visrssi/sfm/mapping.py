"""Step 4: map the keyframes and reference images into a sparse model, keep the largest one.

Incremental mapping (COLMAP) by default; global mapping (GLOMAP) above `sfm.global_above`
keyframes with `sfm.mapper: auto`, where incremental mapping grows super-linearly (see docs/sfm.md
for the measurement). Where the camera faces close or plain walls, an incremental model can grow
across a weak joint into parts at different scales, or bend; global mapping, which places all
images at once, often gets such a session right while it bends others (docs/sfm.md). So with
`sfm.fallback` an incremental model is judged by the alignment step's own check
(`align.align_model`). The keyframes a model lacks are first registered into it (absolute pose
against its points, then a local bundle adjustment, its own poses held fixed), which costs seconds
where mapping again costs minutes. Only when it then still misses a real part of the session (a
stretch longer than `poses.max_gap_s`, which interpolation cannot bridge) or holds a joint (more
than one part) is a global model mapped too, and kept when it aligns at least as many keyframes
with more reference images agreeing (or as many, in fewer parts); map.json says why it ran. With
`keyframes.others: register` the other images are then registered into the kept model the same way.
"""

from __future__ import annotations

import json
import logging
import shutil
import tempfile
import time
from pathlib import Path
from typing import Callable

import numpy as np
import pandas as pd
import pycolmap
from tqdm import tqdm

from visrssi.sfm import merge
from visrssi.sfm.align import AlignmentError, align_model, read_locations
from visrssi.sfm.chunks import Chunk
from visrssi.sfm.names import SfmError, database_images, in_database, in_session, is_reference
from visrssi.sfm.settings import AlignSettings, MapSettings
from visrssi.sfm.track import runs

log = logging.getLogger(__name__)

# Global bundle adjustment once the model has grown by this ratio (COLMAP: 1.1): faster at the
# same accuracy (docs/sfm.md, docs/design.md §6).
INCREMENTAL = {"ba_global_frames_ratio": 1.3, "ba_global_points_ratio": 1.3, "extract_colors": False}
# A robot turning in place sees new walls from one spot, with no parallax to triangulate them. So
# register images from fewer 2D-3D inliers (COLMAP: 30) and keep points from smaller triangulation
# angles (COLMAP: 1.5 deg): the default twin's sessions then form one model instead of 2-3 (docs/sfm.md).
INCREMENTAL_MAPPER = {"abs_pose_min_num_inliers": 15, "filter_min_tri_angle": 1.0}
INCREMENTAL_TRIANGULATION = {"min_angle": 1.0}

SETTINGS_TO_TRY = ("sfm.matcher: exhaustive", "a larger sfm.overlap", "a smaller keyframes.interval_s "
                   "(or keyframes.select: all)", "a larger sfm.max_num_features",
                   "sfm.mapper: incremental or global")


def choose_mapper(settings: MapSettings, num_keyframes: int) -> str:
    """The mapper of a session mapped in one piece: `auto` maps globally above `global_above`
    keyframes; `chunks` maps a session that fits in one chunk incrementally (chunks.plan gives
    longer ones their chunks)."""
    if settings.mapper == "auto":
        return "global" if num_keyframes > settings.global_above else "incremental"
    return "global" if settings.mapper == "global" else "incremental"


def _camera_is_known(database: Path | str) -> bool:
    """site.json intrinsics were given (features.py), so mapping keeps them fixed."""
    db = pycolmap.Database.open(database)
    try:
        return all(camera.has_prior_focal_length for camera in db.read_all_cameras())
    finally:
        db.close()


def incremental_options(settings: MapSettings, num_threads: int, fixed_camera: bool,
                        image_names: list[str]) -> pycolmap.IncrementalPipelineOptions:
    options = pycolmap.IncrementalPipelineOptions(num_threads=num_threads, random_seed=settings.seed,
                                                  image_names=image_names, **INCREMENTAL)
    for key, value in INCREMENTAL_MAPPER.items():
        setattr(options.mapper, key, value)
    for key, value in INCREMENTAL_TRIANGULATION.items():
        setattr(options.triangulation, key, value)
    if fixed_camera:
        options.ba_refine_focal_length = options.ba_refine_extra_params = False
        options.mapper.abs_pose_refine_focal_length = options.mapper.abs_pose_refine_extra_params = False
    return options


def global_options(settings: MapSettings, num_threads: int, fixed_camera: bool,
                   image_names: list[str]) -> pycolmap.GlobalPipelineOptions:
    options = pycolmap.GlobalPipelineOptions(num_threads=num_threads, random_seed=settings.seed,
                                             image_names=image_names)
    if fixed_camera:
        ba = options.mapper.bundle_adjustment
        ba.refine_focal_length = ba.refine_extra_params = False
    return options


def run_mapper(mapper: str, database: Path, image_root: Path, work_dir: Path, settings: MapSettings,
               num_threads: int, image_names: list[str]) -> dict[int, pycolmap.Reconstruction]:
    """All models pycolmap finds among `image_names`, written under `work_dir/<index>/`."""
    fixed_camera = _camera_is_known(database)
    log.info("%s mapping of %d images (%d threads, camera %s)", mapper, len(image_names), num_threads,
             "fixed from site.json" if fixed_camera else "estimated")
    if mapper == "global":
        return pycolmap.global_mapping(database, image_root, work_dir,
                                       global_options(settings, num_threads, fixed_camera, image_names))
    with tqdm(total=len(image_names), desc="register images", unit="image", mininterval=2) as progress:
        return pycolmap.incremental_mapping(
            database, image_root, work_dir, incremental_options(settings, num_threads, fixed_camera, image_names),
            next_image_callback=lambda: progress.update())


def register_into(rec: pycolmap.Reconstruction, database: Path, image_root: Path, work_dir: Path,
                  settings: MapSettings, num_threads: int,
                  image_names: list[str]) -> pycolmap.Reconstruction:
    """The model with those of `image_names` it lacks registered into it (COLMAP's image
    registration: absolute pose from 2D-3D matches, triangulation, local bundle adjustment) while
    its existing poses stay fixed. No new model is started from images that do not register."""
    model_dir, output_dir = work_dir / "input", work_dir / "output"
    model_dir.mkdir(parents=True), output_dir.mkdir()
    rec.write(model_dir)
    options = incremental_options(settings, num_threads, _camera_is_known(database), image_names)
    options.fix_existing_frames = True
    options.multiple_models = False
    models = pycolmap.incremental_mapping(database, image_root, output_dir, options, input_path=model_dir)
    return largest(models)[1]


def register_leftovers(rec: pycolmap.Reconstruction, database: Path, image_root: Path, work_dir: Path,
                       settings: MapSettings, num_threads: int, names: list[str],
                       wanted: list[str]) -> tuple[pycolmap.Reconstruction, dict]:
    """`rec` with the `wanted` images (its keyframes) it lacks registered into it, and what that
    did (for map.json). The reference images among `names` it lacks are tried too: each one more
    strengthens the alignment."""
    registered = {rec.image(image_id).name for image_id in rec.reg_image_ids()}
    missing = [name for name in wanted if name not in registered]
    if not missing:
        return rec, {"missing": 0, "registered": 0, "seconds": 0.0}
    started = time.perf_counter()
    log.info("registering the %d keyframes the model lacks into it", len(missing))
    completed = register_into(rec, database, image_root, work_dir, settings, num_threads, names)
    now = {completed.image(image_id).name for image_id in completed.reg_image_ids()}
    report = {"missing": len(missing), "registered": sum(name in now for name in missing),
              "references_registered": sum(is_reference(name) and name not in registered for name in now),
              "seconds": round(time.perf_counter() - started, 2)}
    log.info("leftover keyframes: %s", report)
    return completed, report


def with_leftovers(models: dict[int, pycolmap.Reconstruction], database: Path, image_root: Path, work_dir: Path,
                   settings: MapSettings, num_threads: int, names: list[str],
                   wanted: list[str]) -> tuple[dict[int, pycolmap.Reconstruction], dict | None]:
    """The models with the `wanted` images the largest one lacks registered into it
    (`register_leftovers`), and what that did; None without a model."""
    if not models:
        return models, None
    index, rec = largest(models)
    models[index], leftovers = register_leftovers(rec, database, image_root, work_dir, settings, num_threads, names,
                                                  wanted)
    return models, leftovers


def counts(rec: pycolmap.Reconstruction, keyframe_names: set[str]) -> dict:
    names = [rec.image(image_id).name for image_id in rec.reg_image_ids()]
    return {"images": len(names), "keyframes": sum(n in keyframe_names for n in names),
            "references": sum(is_reference(n) for n in names), "points3D": rec.num_points3D()}


def largest(models: dict[int, pycolmap.Reconstruction]) -> tuple[int | None, pycolmap.Reconstruction | None]:
    """The index and the model with the most registered images; (None, None) without any."""
    return max(models.items(), key=lambda item: item[1].num_reg_images()) if models else (None, None)


def judge(mapper: str, rec: pycolmap.Reconstruction | None, locations: dict, keyframes: pd.DataFrame,
          session: str, align: AlignSettings) -> dict:
    """How many keyframes of a model the alignment keeps on a confirmed part of the track (0 when
    the alignment fails), in how many parts, how many references agree (inliers), and the RMSE."""
    if rec is None:
        return {"mapper": mapper, "aligned_keyframes": 0, "error": "no model"}
    log.info("judging the %s model by the alignment", mapper)
    try:
        parts, track, report = align_model(rec, locations, keyframes, session, align)
    except AlignmentError as error:
        log.info("the %s model does not align: %s", mapper, error)
        return {"mapper": mapper, "aligned_keyframes": 0, "error": str(error)}
    aligned = {name for part in parts for name in track.loc[part.rows, "name"]}
    key = keyframes.loc[keyframes["keyframe"]].sort_values(["t", "image"])
    gap = longest_gap_s(key["t"].to_numpy() / 1e9, key["image"].isin(aligned).to_numpy())
    return {"mapper": mapper, "aligned_keyframes": report["kept_keyframes"], "parts": len(report["parts"]),
            "inliers": len(report["inliers"]), "rmse_m": report["rmse_m"], "longest_gap_s": gap}


def longest_gap_s(t_s: np.ndarray, aligned: np.ndarray) -> float:
    """The longest time (s) between aligned keyframes around a run of unaligned ones, or from a run
    at either end of the session to the nearest aligned keyframe: what the poses step would have
    to bridge. 0 when every keyframe is aligned, inf when none is."""
    if aligned.all():
        return 0.0
    if not aligned.any():
        return float("inf")
    known = t_s[aligned]
    interior = np.diff(known)[np.diff(np.flatnonzero(aligned)) > 1]
    ends = [known[0] - t_s[0], t_s[-1] - known[-1]]
    return float(max([*interior, *ends]))


def unplaced_reason(verdict: dict) -> str | None:
    """Why a model needs a second mapper where only its placement by the references counts (a
    chunk: the merge takes out what they dispute and registers what it misses), or None."""
    return None if verdict["aligned_keyframes"] else f"it does not align: {verdict.get('error', '')}"


def second_mapper_reason(verdict: dict, num_keyframes: int, max_gap_s: float) -> str | None:
    """Why a model needs a second mapper, or None when it labels the whole session: it does not
    align, holds a joint between parts, or misses a stretch longer than the poses step bridges
    (`max_gap_s`, poses.max_gap_s)."""
    if unplaced := unplaced_reason(verdict):
        return unplaced
    if verdict["parts"] > 1:
        return f"it aligns in {verdict['parts']} parts (a joint between them)"
    if verdict["longest_gap_s"] > max_gap_s:
        return (f"it aligns {verdict['aligned_keyframes']} of {num_keyframes} keyframes, with a stretch of "
                f"{verdict['longest_gap_s']:.1f} s missing, longer than poses.max_gap_s={max_gap_s}")
    return None


def better_aligned(candidate: dict, kept: dict) -> bool:
    """Whether `candidate` aligns at least as many keyframes as `kept` with more reference images
    agreeing with it, or as many in fewer parts (one rigid model over one with a joint). The
    references are the only evidence that does not come from the model itself: a bent global
    model can align more keyframes while it fits fewer references (default twin s03, docs/sfm.md)."""
    evidence = lambda verdict: (verdict.get("inliers", 0), -verdict.get("parts", 0))  # noqa: E731
    return candidate["aligned_keyframes"] >= kept["aligned_keyframes"] and evidence(candidate) > evidence(kept)


def with_global_fallback(models: dict[int, pycolmap.Reconstruction],
                         map_globally: Callable[[], dict[int, pycolmap.Reconstruction]], locations: dict,
                         keyframes: pd.DataFrame, session: str, align: AlignSettings,
                         second_mapper: Callable[[dict], str | None]) -> tuple[str, dict[int, pycolmap.Reconstruction],
                                                                              list[dict]]:
    """The mapper and models to keep, and the verdicts: the incremental models unless
    `second_mapper` gives a reason against their verdict (`second_mapper_reason` for a session,
    `unplaced_reason` for a chunk) and the global ones align better."""
    verdicts = [judge("incremental", largest(models)[1], locations, keyframes, session, align)]
    reason = second_mapper(verdicts[0])
    verdicts[0]["second_mapper"] = reason
    if reason is None:
        return "incremental", models, verdicts
    log.warning("session %s: mapping globally too, as the incremental model falls short: %s", session, reason)
    global_models = map_globally()
    verdicts.append(judge("global", largest(global_models)[1], locations, keyframes, session, align))
    if better_aligned(verdicts[1], verdicts[0]):
        return "global", global_models, verdicts
    return "incremental", models, verdicts


def session_names(keyframes: pd.DataFrame, session: str) -> tuple[list[str], list[str]]:
    """The database names of the session's keyframes, and of its other usable images."""
    keyframe_names = [in_database(session, i) for i in keyframes.loc[keyframes["keyframe"], "image"]]
    other_names = [in_database(session, i) for i in keyframes.loc[keyframes["usable"] & ~keyframes["keyframe"], "image"]]
    return keyframe_names, other_names


def keyframe_times_s(keyframes: pd.DataFrame, session: str) -> dict[str, float]:
    """Each keyframe's database name and its time in seconds from the session's first image."""
    key = keyframes.loc[keyframes["keyframe"]]
    return dict(zip([in_database(session, i) for i in key["image"]], (key["t"] - keyframes["t"].min()) / 1e9))


def working_copy(database: Path, work: Path) -> Path:
    """Opening a COLMAP database writes to it (SQLite's change counter), and this one is the match
    step's output: mapping reads a copy, so that output keeps the bytes match wrote."""
    return Path(shutil.copyfile(database, work / "database.db"))


def write_model(rec: pycolmap.Reconstruction, sparse_dir: Path) -> None:
    if sparse_dir.exists():
        shutil.rmtree(sparse_dir)
    sparse_dir.mkdir(parents=True)
    rec.write(sparse_dir)


def main(database: Path | str, image_root: Path | str, keyframes_path: Path | str,
         locations_path: Path | str, session: str, sparse_dir: Path | str, report_path: Path | str,
         settings: MapSettings, num_threads: int, chunks: list[tuple[Chunk, Path | str]] = ()) -> dict:
    """Map the session, or merge its `chunks` (each chunk with its model folder), write the
    largest model to `sparse_dir` and a report of all models."""
    database, image_root, sparse_dir = Path(database), Path(image_root), Path(sparse_dir)
    started = time.perf_counter()
    keyframes = pd.read_parquet(keyframes_path)
    keyframe_names, other_names = session_names(keyframes, session)
    mapper = "chunks" if chunks else choose_mapper(settings, len(keyframe_names))
    sparse_dir.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=sparse_dir.parent, prefix="mapping-") as work:
        work = Path(work)
        database = working_copy(database, work)
        references = [name for name in database_images(database) if is_reference(name)]
        names = keyframe_names + references
        fixed_camera = _camera_is_known(database)

        def map_with(name: str) -> dict[int, pycolmap.Reconstruction]:
            (work / name).mkdir()
            return run_mapper(name, database, image_root, work / name, settings, num_threads, names)

        merge_report, chunk_centres = None, {}
        if chunks:
            locations = read_locations(locations_path)
            merged, merge_report, chunk_centres = merge.merge(
                [Path(folder) for _, folder in chunks], [chunk for chunk, _ in chunks], database, names, keyframes,
                keyframe_times_s(keyframes, session), locations, session, settings.align,
                incremental_options(settings, num_threads, fixed_camera, names))
            # The merge registers the keyframes it lacks and the reference images itself (merge.py).
            models, leftovers = {0: merged}, merge_report["registered"]
        else:
            models, leftovers = with_leftovers(map_with(mapper), database, image_root, work / "leftovers", settings,
                                               num_threads, names, keyframe_names)
        if chunks and merge_report["in_world"] and models:
            # A reference registered from keyframes registered afresh beside it may lie where they
            # went wrong, metres off: one such pose would fail the align step, which with few
            # references may leave none out (docs/sfm.md, "Long sessions").
            merge_report["references_off_survey"] = merge.without_references_off_survey(
                largest(models)[1], locations, settings.align.max_error_m)
        candidates = []
        if settings.fallback and mapper == "incremental":
            mapper, models, candidates = with_global_fallback(
                models, lambda: map_with("global"), read_locations(locations_path), keyframes, session,
                settings.align, lambda verdict: second_mapper_reason(verdict, len(keyframe_names), settings.max_gap_s))
        report = {"session": session, "mapper": mapper, "keyframes": len(keyframe_names),
                  "references": len(references),
                  "models": [counts(rec, set(keyframe_names)) for rec in models.values()],
                  "leftover_keyframes": leftovers, "candidates": candidates, "merge": merge_report,
                  "chunk_spread": merge.agreement(largest(models)[1], chunk_centres) if models else []}
        if not models:
            raise SfmError(_failure(session, report, None))
        kept = largest(models)[1]
        kept_counts = counts(kept, set(keyframe_names))
        report["unregistered_keyframes"] = unregistered_runs(kept, keyframe_names, session)
        if report["unregistered_keyframes"]:
            log.warning("session %s: keyframes not in the kept model (first and last of each run): %s", session,
                        report["unregistered_keyframes"])
        if kept_counts["keyframes"] < settings.min_registered_fraction * len(keyframe_names):
            raise SfmError(_failure(session, report, kept_counts, settings.min_registered_fraction))
        if settings.others == "register" and other_names:
            log.info("registering the %d other images into the model", len(other_names))
            kept = register_into(kept, database, image_root, work / "registered", settings, num_threads,
                                 names + other_names)
        write_model(kept, sparse_dir)
    report["kept"] = counts(kept, set(keyframe_names))
    report["others_registered"] = report["kept"]["images"] - report["kept"]["keyframes"] - report["kept"]["references"]
    report["others"] = len(other_names)
    report["seconds"] = round(time.perf_counter() - started, 2)
    if len(models) > 1:
        log.warning("%d models found; kept the largest (%d images), dropped: %s", len(models),
                    report["kept"]["images"], [m["images"] for m in report["models"]])
    Path(report_path).write_text(json.dumps(report, indent=2) + "\n")
    log.info("mapping: %s", report)
    return report


def unregistered_runs(rec: pycolmap.Reconstruction, keyframe_names: list[str], session: str) -> list[list[str]]:
    """The runs of consecutive keyframes (in time order) without a pose in `rec`, as [first, last]
    session image names: a chunk or stretch that did not register, for the report and the error."""
    registered = {rec.image(image_id).name for image_id in rec.reg_image_ids()}
    return runs([in_session(session, name) for name in keyframe_names],
                np.array([name not in registered for name in keyframe_names]))


def _failure(session: str, report: dict, kept: dict | None, min_fraction: float | None = None) -> str:
    if kept is None:
        found = "no model at all"
    else:
        found = (f"only {kept['keyframes']} of {report['keyframes']} keyframes (and {kept['references']} "
                 f"of {report['references']} reference images) in its largest model, below "
                 f"sfm.min_registered_fraction={min_fraction}; keyframes not in it (first and last of each run): "
                 f"{report['unregistered_keyframes']}")
    sizes = [m["images"] for m in report["models"]]
    return (f"session {session} does not reconstruct with {report['mapper']} mapping: {found}; "
            f"models found (images each): {sizes}. Settings to try: {'; '.join(SETTINGS_TO_TRY)}. "
            f"If the images are blurred or show plain walls, the session may need re-recording.")
