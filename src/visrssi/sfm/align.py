"""Step 5: put the model into world metres with a Sim3 from the reference images' surveyed centres.

The Sim3 comes from RANSAC over the registered reference images (inlier threshold
`align.max_error_m`), then the model is transformed (pycolmap's alignment leaves it in place).
Two gates fail loudly: fewer than `align.min_common_images` registered references, and an RMSE
above `align.max_error_m`. A reference image that matched the wrong part of the site registers far
from its survey while the session's own images are right, so the RMSE leaves out the worst
`align.max_outlier_fraction` of the registered references (rounded down, so with 4 references
none); each one left out is named in the report and the log.
"""

from __future__ import annotations

import json
import logging
import shutil
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import pycolmap

from visrssi.sfm.names import SfmError, reference_name

log = logging.getLogger(__name__)

RANSAC_SEED = 0


class AlignmentError(SfmError):
    """Too few reference images registered, or they disagree with their survey."""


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


def ransac_options(settings: Mapping[str, Any]) -> pycolmap.RANSACOptions:
    return pycolmap.RANSACOptions(max_error=settings["align.max_error_m"], random_seed=RANSAC_SEED)


def sim3_to_locations(rec: pycolmap.Reconstruction, locations: Mapping[str, np.ndarray],
                      settings: Mapping[str, Any], session: str) -> pycolmap.Sim3d:
    """The world-from-model Sim3, or AlignmentError naming the references that are not registered."""
    registered = sorted(n for n in locations if (img := rec.find_image_with_name(n)) is not None and img.has_pose)
    missing = sorted(set(locations) - set(registered))
    minimum = settings["align.min_common_images"]
    if len(registered) < minimum:
        raise AlignmentError(
            f"session {session}: only {len(registered)} reference images are registered "
            f"({', '.join(registered) or 'none'}), align.min_common_images needs {minimum}; not registered: "
            f"{', '.join(missing)}. Survey more reference images where the walk passes, or see the "
            f"map step's settings to try.")
    sim3 = pycolmap.align_reconstruction_to_locations(
        rec, registered, np.array([locations[n] for n in registered]), minimum, ransac_options(settings))
    if sim3 is None:
        raise AlignmentError(
            f"session {session}: no Sim3 agrees with {minimum} of the registered reference images "
            f"({', '.join(registered)}) within align.max_error_m={settings['align.max_error_m']} m; "
            "check locations.txt for swapped or mistyped coordinates")
    return sim3


def residuals(rec: pycolmap.Reconstruction, locations: Mapping[str, np.ndarray]) -> dict[str, float]:
    """Distance in metres between each registered reference's camera centre and its survey."""
    out = {}
    for name, surveyed in sorted(locations.items()):
        image = rec.find_image_with_name(name)
        if image is not None and image.has_pose:
            out[name] = float(np.linalg.norm(image.projection_center() - surveyed))
    return out


def align(sparse_dir: Path | str, locations_path: Path | str, session: str, aligned_dir: Path | str,
          report_path: Path | str, settings: Mapping[str, Any]) -> dict:
    """Write the aligned model and the alignment report, or raise AlignmentError."""
    rec = pycolmap.Reconstruction(sparse_dir)
    locations = read_locations(locations_path)
    sim3 = sim3_to_locations(rec, locations, settings, session)
    rec.transform(sim3)
    errors = residuals(rec, locations)
    by_error = sorted(errors, key=errors.get)
    may_leave_out = int(settings["align.max_outlier_fraction"] * len(errors))
    left_out = [n for n in by_error[len(by_error) - may_leave_out:] if errors[n] > settings["align.max_error_m"]]
    kept = [n for n in by_error if n not in left_out]
    rmse = float(np.sqrt(np.mean(np.square([errors[n] for n in kept]))))
    report = {
        "session": session,
        "scale": float(sim3.scale),
        "rotation_xyzw": sim3.rotation.quat.tolist(),
        "translation": sim3.translation.tolist(),
        "rmse_m": rmse,
        "rmse_all_m": float(np.sqrt(np.mean(np.square(list(errors.values()))))),
        "left_out_references": left_out,
        "residual_m": errors,
        "inliers": sorted(n for n, e in errors.items() if e <= settings["align.max_error_m"]),
        "registered_references": sorted(errors),
        "unregistered_references": sorted(set(locations) - set(errors)),
    }
    log.info("alignment: %s", report)
    for name in left_out:
        log.warning("session %s: reference %s is %.2f m from its survey and left out of the RMSE "
                    "(registered in the wrong place, or mis-surveyed)", session, name, errors[name])
    if rmse > settings["align.max_error_m"]:
        worst = ", ".join(f"{n} {errors[n]:.3f} m" for n in reversed(by_error))
        raise AlignmentError(
            f"session {session}: the reference images' RMSE after alignment is {rmse:.3f} m, above "
            f"align.max_error_m={settings['align.max_error_m']} m, leaving out {len(left_out)} "
            f"(align.max_outlier_fraction={settings['align.max_outlier_fraction']}) (residuals: {worst}); "
            "check the worst reference's survey in locations.txt, or whether it registered in the wrong place")
    aligned_dir = Path(aligned_dir)
    if aligned_dir.exists():
        shutil.rmtree(aligned_dir)
    aligned_dir.mkdir(parents=True)
    rec.write(aligned_dir)
    Path(report_path).write_text(json.dumps(report, indent=2) + "\n")
    return report
