"""Step 2: SIFT features of a session's images plus the reference images, with one shared camera.

The camera is the site.json one when given (its intrinsics then stay fixed in mapping), otherwise
a SIMPLE_RADIAL camera whose intrinsics SfM estimates.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import pandas as pd
import pycolmap

from visrssi.contract.site import load_site
from visrssi.sfm.database import rewrite_in_key_order
from visrssi.sfm.images import check_image
from visrssi.sfm.names import REFERENCE_DIR, in_database
from visrssi.sfm.settings import FeatureSettings

log = logging.getLogger(__name__)

# Fewer SIFT features than this on an image usually means a blank wall or heavy blur.
LOW_TEXTURE_FEATURES = 100
ESTIMATED_CAMERA_MODEL = "SIMPLE_RADIAL"


def reader_options(camera: Mapping[str, Any] | None) -> pycolmap.ImageReaderOptions:
    if camera is None:
        return pycolmap.ImageReaderOptions(camera_model=ESTIMATED_CAMERA_MODEL)
    return pycolmap.ImageReaderOptions(camera_model=camera["model"],
                                       camera_params=",".join(str(p) for p in camera["params"]))


def extraction_options(settings: FeatureSettings, num_threads: int) -> pycolmap.FeatureExtractionOptions:
    options = pycolmap.FeatureExtractionOptions(num_threads=num_threads)
    options.sift.max_num_features = settings.max_num_features
    options.sift.first_octave = settings.first_octave
    return options


def session_images(keyframes: pd.DataFrame, session: str, settings: FeatureSettings) -> list[str]:
    """Database names of the session images SfM needs: the keyframes, plus the other usable
    images when they are to be registered into the model."""
    wanted = keyframes["keyframe"]
    if settings.others == "register":
        wanted = keyframes["usable"]
    return [in_database(session, image) for image in keyframes.loc[wanted, "image"]]


def reference_images(raw_dir: Path, size: tuple[int, int]) -> list[str]:
    """Database names of the usable reference images; the others are logged with a reason."""
    names = []
    for path in sorted((raw_dir / REFERENCE_DIR).glob("*.jpg")):
        _, reason = check_image(path, size)
        if reason is None:
            names.append(str(REFERENCE_DIR / path.name))
        else:
            log.warning("skipping reference image %s: %s", path, reason)
    return names


def main(raw_dir: Path | str, session: str, keyframes_path: Path | str, database: Path | str,
         settings: FeatureSettings, num_threads: int) -> dict:
    """Write a new COLMAP database with one camera, the images and their SIFT features."""
    raw_dir, database = Path(raw_dir), Path(database)
    camera = load_site(raw_dir / "site.json").camera
    names = session_images(pd.read_parquet(keyframes_path), session, settings)
    if camera is not None:
        size = (camera["width"], camera["height"])
    else:
        height, width = check_image(raw_dir / names[0], None)[0].shape
        size = (width, height)
    names += reference_images(raw_dir, size)

    database.unlink(missing_ok=True)
    pycolmap.Database.open(database).close()
    # Importing first numbers the images in our (time) order; threaded extraction would not.
    pycolmap.import_images(database, raw_dir, camera_mode=pycolmap.CameraMode.SINGLE,
                           image_names=names, options=reader_options(camera))
    log.info("extracting SIFT features from %d images (%d threads)", len(names), num_threads)
    pycolmap.extract_features(database, raw_dir, image_names=names,
                              camera_mode=pycolmap.CameraMode.SINGLE,
                              reader_options=reader_options(camera),
                              extraction_options=extraction_options(settings, num_threads),
                              device=pycolmap.Device.cpu)
    rewrite_in_key_order(database)
    return _summary(database)


def _summary(database: Path) -> dict:
    db = pycolmap.Database.open(database)
    try:
        counts = {image.name: db.num_keypoints_for_image(image.image_id) for image in db.read_all_images()}
        cameras = db.read_all_cameras()
    finally:
        db.close()
    values = np.array(list(counts.values()))
    low = sorted(name for name, n in counts.items() if n < LOW_TEXTURE_FEATURES)
    if low:
        log.warning("%d images have fewer than %d features (plain surface or blur?): %s",
                    len(low), LOW_TEXTURE_FEATURES, ", ".join(low[:20]))
    summary = {"images": len(counts), "cameras": [str(c) for c in cameras],
               "features_min": int(values.min()), "features_median": float(np.median(values)),
               "features_max": int(values.max()), "low_texture_images": low}
    log.info("features: %s", summary)
    return summary
