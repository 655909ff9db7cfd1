"""Step 3: match features between image pairs and verify them geometrically.

`sequential` (the default) matches each keyframe with the next `overlap` keyframes in time, every
reference image with every keyframe (so references register wherever the walk saw them, and
they close loops), and each other image with its nearest keyframes when those are registered
too. `exhaustive` matches every pair. The pair list is written out, one "name1 name2" per line.
"""

from __future__ import annotations

import logging
import shutil
from collections import Counter
from itertools import combinations
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import pandas as pd
import pycolmap

from visrssi.sfm.names import database_images, in_database, is_reference

log = logging.getLogger(__name__)

# A non-keyframe being registered is matched with this many keyframes before and after it.
OTHER_IMAGE_NEIGHBOURS = 2


def image_pairs(keyframes: pd.DataFrame, session: str, references: list[str],
                settings: Mapping[str, Any]) -> list[tuple[str, str]]:
    """The pairs to match, as database names, in a fixed order."""
    table = keyframes.loc[keyframes["usable"]].sort_values(["t", "image"])
    key = table.loc[table["keyframe"]]
    key_names = [in_database(session, image) for image in key["image"]]
    overlap = settings["sfm.overlap"]
    pairs = [(a, b) for i, a in enumerate(key_names) for b in key_names[i + 1:i + 1 + overlap]]
    pairs += list(combinations(references, 2))
    pairs += [(ref, name) for ref in references for name in key_names]
    if settings["keyframes.others"] == "register":
        key_t = key["t"].to_numpy()
        for other in table.loc[~table["keyframe"]].itertuples():
            after = int(np.searchsorted(key_t, other.t))
            for j in range(max(after - OTHER_IMAGE_NEIGHBOURS, 0), min(after + OTHER_IMAGE_NEIGHBOURS, len(key_names))):
                pairs.append((in_database(session, other.image), key_names[j]))
    return pairs


def write_pairs(pairs: list[tuple[str, str]], path: Path | str) -> None:
    Path(path).write_text("".join(f"{a} {b}\n" for a, b in pairs))


def matching_options(num_threads: int) -> pycolmap.FeatureMatchingOptions:
    return pycolmap.FeatureMatchingOptions(num_threads=num_threads)


def verification_options(seed: int) -> pycolmap.TwoViewGeometryOptions:
    """Two-view RANSAC seeded per pair. COLMAP's default (-1) draws from per-thread generators, so
    with 2 threads about a quarter of the verified pairs changed from run to run (docs/sfm.md)."""
    options = pycolmap.TwoViewGeometryOptions()
    options.ransac.random_seed = seed
    return options


def match(features_db: Path | str, keyframes_path: Path | str, session: str, database: Path | str,
          pairs_path: Path | str, settings: Mapping[str, Any], num_threads: int) -> dict:
    """Copy the features database to `database` and add the verified matches to it."""
    shutil.copyfile(features_db, database)
    references = [name for name in database_images(database) if is_reference(name)]
    pairs = image_pairs(pd.read_parquet(keyframes_path), session, references, settings)
    write_pairs(pairs, pairs_path)
    if settings["sfm.matcher"] == "exhaustive":
        log.info("matching all image pairs (%d threads)", num_threads)
        pycolmap.match_exhaustive(database, matching_options=matching_options(num_threads),
                                  verification_options=verification_options(settings["sfm.seed"]),
                                  device=pycolmap.Device.cpu)
    else:
        log.info("matching %d image pairs from %s (%d threads)", len(pairs), pairs_path, num_threads)
        pycolmap.match_image_pairs(database, matching_options=matching_options(num_threads),
                                   pairing_options=pycolmap.ImportedPairingOptions(match_list_path=pairs_path),
                                   verification_options=verification_options(settings["sfm.seed"]),
                                   device=pycolmap.Device.cpu)
    return _summary(database, references)


def _summary(database: Path | str, references: list[str]) -> dict:
    """Verified pairs in all, and per reference image (one without any will not register)."""
    db = pycolmap.Database.open(database)
    try:
        names = {image.image_id: image.name for image in db.read_all_images()}
        pair_ids, inliers = db.read_two_view_geometry_num_inliers()
    finally:
        db.close()
    verified = Counter()
    for pair_id, count in zip(pair_ids, inliers):
        if count > 0:
            for image_id in pycolmap.pair_id_to_image_pair(pair_id):
                verified[names[image_id]] += 1
    per_reference = {ref: verified[ref] for ref in references}
    for ref, count in per_reference.items():
        if count == 0:
            log.warning("reference image %s has no verified match: it cannot register", ref)
    summary = {"verified_pairs": sum(1 for n in inliers if n > 0),
               "images_without_verified_pair": sorted(set(names.values()) - set(verified)),
               "verified_pairs_per_reference": per_reference}
    log.info("matching: %s", summary)
    return summary
