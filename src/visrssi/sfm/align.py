"""Step 5: put the model into world metres with Sim3s from the reference images' surveyed centres.

The model is aligned part by part, each part a Sim3 with the images it places on a drivable track,
so a model that grew into two parts at different scales keeps each part its references confirm;
the gates that fail a session loudly and the report's fields are in docs/sfm.md ("align").
"""

from __future__ import annotations

import json
import logging
import shutil
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

import numpy as np
import pandas as pd
import pycolmap

from visrssi.sfm.names import SfmError, reference_name, session_images
from visrssi.sfm.planar import PlanarPriorError, level_rotation, line_spread, robust_floor_sim3
from visrssi.sfm.settings import AlignSettings
from visrssi.sfm.track import drivable_pieces, runs

log = logging.getLogger(__name__)

RANSAC_SEED = 0


class AlignmentError(SfmError):
    """Too few reference images registered, they disagree with their survey, or too little of the
    session lies on a track they confirm."""


@dataclass
class Part:
    """One Sim3 and what it places: rows of the session track, and the references attached to it."""

    sim3: pycolmap.Sim3d
    rows: np.ndarray
    references: list[str]
    residual_m: dict[str, float]
    max_error_m: float

    @property
    def inliers(self) -> list[str]:
        return [name for name in self.references if self.residual_m[name] <= self.max_error_m]


def read_locations(path: Path | str) -> dict[str, np.ndarray]:
    """locations.txt ("<image name> X Y Z" per line, COLMAP model_aligner format) keyed by the
    reference image's database name."""
    locations = {}
    for number, line in enumerate(Path(path).read_text().splitlines(), start=1):
        fields = line.split()
        if not fields or fields[0].startswith("#"):
            continue
        try:
            if len(fields) != 4:
                raise ValueError
            locations[reference_name(fields[0])] = np.array([float(v) for v in fields[1:]])
        except ValueError:
            raise ValueError(f"{path}:{number}: expected '<image name> X Y Z' in metres, got {line!r}") from None
    if not locations:
        raise ValueError(f"{path}: no reference locations; add '<image name> X Y Z' lines")
    return locations


def ransac_options(settings: AlignSettings) -> pycolmap.RANSACOptions:
    return pycolmap.RANSACOptions(max_error=settings.max_error_m, random_seed=RANSAC_SEED)


def registered_references(rec: pycolmap.Reconstruction, locations: Mapping[str, np.ndarray],
                          settings: AlignSettings, session: str) -> list[str]:
    """The surveyed references with a pose, or AlignmentError naming those that are not registered."""
    registered = sorted(n for n in locations if (img := rec.find_image_with_name(n)) is not None and img.has_pose)
    missing = sorted(set(locations) - set(registered))
    minimum = settings.min_common_images
    if len(registered) < minimum:
        raise AlignmentError(
            f"session {session}: only {len(registered)} reference images are registered "
            f"({', '.join(registered) or 'none'}), align.min_common_images needs {minimum}; not registered: "
            f"{', '.join(missing)}. Survey more reference images where the walk passes, or see the "
            f"map step's settings to try.")
    return registered


def session_track(rec: pycolmap.Reconstruction, keyframes: pd.DataFrame, session: str) -> pd.DataFrame:
    """The registered session images in time order: image_id, name (session-relative), t_s,
    keyframe, and the camera centre in model units (cx, cy, cz)."""
    times = keyframes.set_index("image")
    rows = []
    for image_id, name, image in session_images(rec, session):
        rows.append((image_id, name, times.at[name, "t"] / 1e9, bool(times.at[name, "keyframe"]),
                     *image.projection_center()))
    track = pd.DataFrame(rows, columns=["image_id", "name", "t_s", "keyframe", "cx", "cy", "cz"])
    return track.sort_values(["t_s", "name"], ignore_index=True)


def shared_points(rec: pycolmap.Reconstruction, image_id: int) -> Counter:
    """How many 3-D points image `image_id` shares with each other registered image."""
    shared = Counter()
    for point2D in rec.image(image_id).points2D:
        if point2D.has_point3D():
            shared.update(el.image_id for el in rec.point3D(point2D.point3D_id).track.elements
                          if el.image_id != image_id)
    return shared


def in_world(sim3: pycolmap.Sim3d, points: np.ndarray) -> np.ndarray:
    """Model points (n x 3) mapped into world metres by `sim3`."""
    matrix = sim3.matrix()
    return points @ matrix[:, :3].T + matrix[:, 3]


def residual_m(rec: pycolmap.Reconstruction, sim3: pycolmap.Sim3d, locations: Mapping[str, np.ndarray],
               names: list[str]) -> dict[str, float]:
    """Distance in metres between each reference's camera centre, mapped by `sim3`, and its survey."""
    return {n: float(np.linalg.norm(sim3 * rec.find_image_with_name(n).projection_center() - locations[n]))
            for n in names}


def fit_sim3(rec: pycolmap.Reconstruction, track: pd.DataFrame, candidates: list[str],
             locations: Mapping[str, np.ndarray], settings: AlignSettings) -> pycolmap.Sim3d | None:
    """The Sim3 that most `candidates` agree with: a 3-D one (pycolmap, RANSAC) when they do not
    stand in a line, otherwise one in the floor plane of the camera centres (`planar.py`) when
    `align.planar_prior` allows it. None when no Sim3 has `align.min_common_images` inliers;
    AlignmentError when the references and the track cannot fix one."""
    survey = np.array([locations[n] for n in candidates])
    max_error, minimum = settings.max_error_m, settings.min_common_images
    if len(candidates) >= 3 and line_spread(survey) > max_error:
        return pycolmap.align_reconstruction_to_locations(rec, candidates, survey, minimum, ransac_options(settings))
    in_line = (f"the {len(candidates)} registered reference images ({', '.join(candidates)}) stand in a line "
               f"(their surveyed centres are {line_spread(survey):.2f} m from it on average, within "
               f"align.max_error_m={max_error} m), which leaves a 3-D Sim3 free to turn about that line")
    if not settings.planar_prior:
        raise AlignmentError(f"{in_line}: survey a reference image away from that line, or set "
                             "align.planar_prior: true to take the vertical from the plane the camera moves in")
    down = np.array([rec.image(i).cam_from_world().rotation.matrix()[1] for i in track["image_id"]])
    try:
        level = level_rotation(track[["cx", "cy", "cz"]].to_numpy(), down)
    except PlanarPriorError as error:
        raise AlignmentError(f"{in_line}, and the planar prior cannot fix it: {error}. Survey a reference "
                             "image away from that line") from None
    model = np.array([rec.find_image_with_name(n).projection_center() for n in candidates])
    return robust_floor_sim3(level, model, survey, max_error, minimum)


def find_part(rec: pycolmap.Reconstruction, track: pd.DataFrame, free: np.ndarray, candidates: list[str],
              locations: Mapping[str, np.ndarray], shared: Mapping[str, Counter],
              settings: AlignSettings) -> Part | None:
    """The Sim3 that most `candidates` agree with, and the drivable pieces of the `free` track rows
    that its inlier references are attached to; None when there is no such Sim3 or piece."""
    max_error = settings.max_error_m
    sim3 = fit_sim3(rec, track, candidates, locations, settings)
    if sim3 is None:
        return None
    rows = np.nonzero(free)[0]
    centres = in_world(sim3, track.loc[rows, ["cx", "cy", "cz"]].to_numpy())
    pieces = drivable_pieces(track.loc[rows, "t_s"].to_numpy(), centres, settings.max_speed_m_s, max_error)
    piece_of_image = dict(zip(track.loc[rows, "image_id"], pieces))
    residual = residual_m(rec, sim3, locations, candidates)
    attached = {}
    for name in candidates:
        per_piece = Counter()
        for image_id, count in shared[name].items():
            if image_id in piece_of_image:
                per_piece[piece_of_image[image_id]] += count
        if per_piece:
            attached[name] = min(per_piece, key=lambda piece: (-per_piece[piece], piece))
    anchors = sorted({attached[n] for n in attached if residual[n] <= max_error})
    if not anchors:
        return None
    references = sorted(n for n in attached if attached[n] in anchors)
    return Part(sim3, rows[np.isin(pieces, anchors)], references, {n: residual[n] for n in references}, max_error)


def find_parts(rec: pycolmap.Reconstruction, track: pd.DataFrame, registered: list[str],
               locations: Mapping[str, np.ndarray], shared: Mapping[str, Counter],
               settings: AlignSettings, session: str) -> list[Part]:
    """Parts one after the other, each among the references the earlier ones left (see the module)."""
    free = np.ones(len(track), dtype=bool)
    candidates, parts = registered, []
    while len(candidates) >= settings.min_common_images:
        try:
            part = find_part(rec, track, free, candidates, locations, shared, settings)
        except AlignmentError as error:
            if not parts:
                raise AlignmentError(f"session {session}: {error}") from None
            break  # the references left after the first part may stand in a line: they confirm no more
        if part is None:
            break
        parts.append(part)
        free[part.rows] = False
        candidates = [n for n in candidates if n not in part.references]
    if not parts:
        raise AlignmentError(
            f"session {session}: no Sim3 agrees with {settings.min_common_images} of the registered "
            f"reference images ({', '.join(registered)}) within align.max_error_m={settings.max_error_m} m "
            "on a drivable part of the track; check locations.txt for swapped or mistyped coordinates")
    return parts


def part_rmse(part: Part, track: pd.DataFrame, shared: Mapping[str, Counter],
              settings: AlignSettings) -> dict:
    """The part's RMSE over its references, without those at a joint and the worst allowed outliers."""
    max_error = settings.max_error_m
    inside = set(track.loc[part.rows, "image_id"])
    outside = set(track["image_id"]) - inside
    errors = part.residual_m
    at_joint = sorted(n for n in part.references if errors[n] > max_error and outside & set(shared[n]))
    counted = sorted((n for n in part.references if n not in at_joint), key=errors.get)
    may_leave_out = int(settings.max_outlier_fraction * len(counted))
    left_out = [n for n in counted[len(counted) - may_leave_out:] if errors[n] > max_error]
    kept = [n for n in counted if n not in left_out]
    return {"rmse_m": float(np.sqrt(np.mean(np.square([errors[n] for n in kept])))),
            "rmse_references": kept, "references_at_joint": at_joint, "left_out_references": left_out}


def part_report(part: Part, track: pd.DataFrame, rmse: dict) -> dict:
    names = track.loc[part.rows, "name"].tolist()
    return {"scale": float(part.sim3.scale), "rotation_xyzw": part.sim3.rotation.quat.tolist(),
            "translation": part.sim3.translation.tolist(), "images": len(names),
            "keyframes": int(track.loc[part.rows, "keyframe"].sum()), "first_image": names[0],
            "last_image": names[-1], "references": part.references, "inliers": part.inliers,
            "residual_m": part.residual_m, **rmse}


def to_world(rec: pycolmap.Reconstruction, parts: list[Part], track: pd.DataFrame) -> None:
    """Each part's images and points moved into world metres by its own Sim3, in place; every other
    image unregistered."""
    part_of_image = {}
    for index, part in enumerate(parts):
        part_of_image.update(dict.fromkeys(track.loc[part.rows, "image_id"], index))
        part_of_image.update(dict.fromkeys((rec.find_image_with_name(n).image_id for n in part.references), index))
    worlds = []
    for part in parts:
        world = pycolmap.Reconstruction(rec)
        world.transform(part.sim3)
        worlds.append(world)
    for image_id in rec.reg_image_ids():
        frame_id = rec.image(image_id).frame_id
        if image_id in part_of_image:
            rec.frame(frame_id).rig_from_world = worlds[part_of_image[image_id]].frame(frame_id).rig_from_world
        else:
            rec.deregister_frame(frame_id)
    for point_id in rec.point3D_ids():
        votes = Counter(part_of_image[el.image_id] for el in rec.point3D(point_id).track.elements)
        index = min(votes, key=lambda i: (-votes[i], i))
        rec.point3D(point_id).xyz = worlds[index].point3D(point_id).xyz


def write_aligned(rec: pycolmap.Reconstruction, parts: list[Part], track: pd.DataFrame,
                  aligned_dir: Path | str) -> None:
    to_world(rec, parts, track)
    aligned_dir = Path(aligned_dir)
    if aligned_dir.exists():
        shutil.rmtree(aligned_dir)
    aligned_dir.mkdir(parents=True)
    rec.write(aligned_dir)


def align_model(rec: pycolmap.Reconstruction, locations: Mapping[str, np.ndarray], keyframes: pd.DataFrame,
                session: str, settings: AlignSettings) -> tuple[list[Part], pd.DataFrame, dict]:
    """The kept parts, the session track and the alignment report of a model (left as it is), or
    AlignmentError. The map step also uses it to judge a model."""
    track = session_track(rec, keyframes, session)
    registered = registered_references(rec, locations, settings, session)
    shared = {n: shared_points(rec, rec.find_image_with_name(n).image_id) for n in registered}
    parts = find_parts(rec, track, registered, locations, shared, settings, session)
    rmses = [part_rmse(part, track, shared, settings) for part in parts]
    max_error = settings.max_error_m
    if rmses[0]["rmse_m"] > max_error:
        worst = ", ".join(f"{n} {parts[0].residual_m[n]:.3f} m"
                          for n in sorted(parts[0].references, key=parts[0].residual_m.get, reverse=True))
        raise AlignmentError(
            f"session {session}: the reference images' RMSE after alignment is {rmses[0]['rmse_m']:.3f} m, "
            f"above align.max_error_m={max_error} m, leaving out {len(rmses[0]['left_out_references'])} "
            f"(align.max_outlier_fraction={settings.max_outlier_fraction}) and "
            f"{len(rmses[0]['references_at_joint'])} at a joint between parts (residuals: {worst}); check the "
            "worst reference's survey in locations.txt, or whether it registered in the wrong place")
    for part, rmse in zip(parts, rmses):
        if rmse["rmse_m"] > max_error:
            log.warning("session %s: a further part (%d images from %s) has an RMSE of %.3f m; left unregistered",
                        session, len(part.rows), track.at[part.rows[0], "name"], rmse["rmse_m"])
    kept = [(part, rmse) for part, rmse in zip(parts, rmses) if rmse["rmse_m"] <= max_error]
    report = alignment_report(session, rec, kept, track, keyframes, registered, locations)
    log.info("alignment: %s", report)
    for name in report["left_out_references"]:
        log.warning("session %s: reference %s is %.2f m from its survey and left out of the RMSE (registered "
                    "in the wrong place, at a joint between parts, or mis-surveyed)",
                    session, name, report["residual_m"][name])
    if report["dropped_images"]:
        log.warning("session %s: %d registered images lie on no part of the track that the references "
                    "confirm and are left unregistered (first and last image of each run): %s", session,
                    report["dropped_image_count"], report["dropped_images"])
    if report["kept_keyframe_fraction"] < settings.min_kept_fraction:
        raise AlignmentError(
            f"session {session}: only {report['kept_keyframes']} of {report['keyframes']} keyframes lie on a "
            f"part of the track that the reference images confirm, below align.min_kept_fraction="
            f"{settings.min_kept_fraction}; left out (first and last image of each run): "
            f"{report['dropped_images']}. There the model jumps faster than align.max_speed_m_s="
            f"{settings.max_speed_m_s} m/s or no reference image confirms it; survey a reference image "
            "where those images look, re-record that stretch away from plain or close walls, or lower "
            "align.min_kept_fraction to keep the rest")
    return [part for part, _ in kept], track, report


def main(sparse_dir: Path | str, locations_path: Path | str, keyframes_path: Path | str, session: str,
         aligned_dir: Path | str, report_path: Path | str, settings: AlignSettings) -> dict:
    """Write the aligned model and the alignment report, or raise AlignmentError."""
    rec = pycolmap.Reconstruction(sparse_dir)
    parts, track, report = align_model(rec, read_locations(locations_path), pd.read_parquet(keyframes_path),
                                       session, settings)
    write_aligned(rec, parts, track, aligned_dir)
    Path(report_path).write_text(json.dumps(report, indent=2) + "\n")
    return report


def alignment_report(session: str, rec: pycolmap.Reconstruction, kept: list[tuple[Part, dict]],
                     track: pd.DataFrame, keyframes: pd.DataFrame, registered: list[str],
                     locations: Mapping[str, np.ndarray]) -> dict:
    """The first part's Sim3 and RMSE at the top (the only part of a model that holds together),
    every kept part, and the images and references no part kept. A reference outside every part
    has its residual under the first part's Sim3."""
    in_part = np.zeros(len(track), dtype=bool)
    for part, _ in kept:
        in_part[part.rows] = True
    first, first_rmse = kept[0]
    residual = residual_m(rec, first.sim3, locations, registered)
    for part, _ in kept:
        residual.update(part.residual_m)
    counted = {n for _, rmse in kept for n in rmse["rmse_references"]}
    keyframes_total = int(keyframes["keyframe"].sum())
    kept_keyframes = int(track.loc[in_part, "keyframe"].sum())
    top = part_report(first, track, first_rmse)
    return {
        "session": session,
        "scale": top["scale"], "rotation_xyzw": top["rotation_xyzw"], "translation": top["translation"],
        "rmse_m": top["rmse_m"],
        "rmse_all_m": float(np.sqrt(np.mean(np.square(list(residual.values()))))),
        "left_out_references": sorted(set(registered) - counted),
        "residual_m": residual,
        "inliers": sorted(n for part, _ in kept for n in part.inliers),
        "registered_references": registered,
        "unregistered_references": sorted(set(locations) - set(registered)),
        "parts": [part_report(part, track, rmse) for part, rmse in kept],
        "keyframes": keyframes_total,
        "kept_keyframes": kept_keyframes,
        "kept_keyframe_fraction": kept_keyframes / max(keyframes_total, 1),
        "dropped_image_count": int((~in_part).sum()),
        "dropped_images": runs(track["name"].tolist(), ~in_part),
    }
