"""Step 3: match features between image pairs and verify them geometrically.

`sequential` (the default) matches each keyframe with the next `overlap` keyframes in time, every
reference image with every other reference image and with the `sfm.reference_pairs` keyframes that
look most like it (image retrieval, `retrieval.py`), each keyframe with the `sfm.loop_pairs`
keyframes most like it outside its sequential overlap (loop closures: a walk that comes back to a
place), and each other image with its nearest keyframes when those are registered too.
`exhaustive` matches every pair. The pair list is written out, one "name1 name2" per line.
"""

from __future__ import annotations

import logging
import shutil
import tempfile
from collections import Counter
from itertools import combinations
from pathlib import Path
from typing import Mapping

import numpy as np
import pandas as pd
import pycolmap

from visrssi.sfm.database import rewrite_in_key_order
from visrssi.sfm.names import database_images, in_database, is_reference
from visrssi.sfm.retrieval import build_vocabulary, most_similar
from visrssi.sfm.settings import MatchSettings

log = logging.getLogger(__name__)

# A non-keyframe being registered is matched with this many keyframes before and after it.
OTHER_IMAGE_NEIGHBOURS = 2


def image_pairs(keyframes: pd.DataFrame, session: str, references: list[str],
                settings: MatchSettings, similar: Mapping[str, list[str]]) -> list[tuple[str, str]]:
    """The pairs to match, as database names, in a fixed order. `similar` ranks the database
    images that look most like each reference image and keyframe (`retrieval.most_similar`)."""
    table = keyframes.loc[keyframes["usable"]].sort_values(["t", "image"])
    key = table.loc[table["keyframe"]]
    key_names = keyframe_names(keyframes, session)
    overlap = settings.overlap
    pairs = [(a, b) for i, a in enumerate(key_names) for b in key_names[i + 1:i + 1 + overlap]]
    pairs += list(combinations(references, 2))
    pairs += [(ref, name) for ref in references for name in reference_partners(ref, key_names, similar, settings)]
    pairs += loop_pairs(key_names, similar, settings)
    if settings.others == "register":
        key_t = key["t"].to_numpy()
        for other in table.loc[~table["keyframe"]].itertuples():
            after = int(np.searchsorted(key_t, other.t))
            for j in range(max(after - OTHER_IMAGE_NEIGHBOURS, 0), min(after + OTHER_IMAGE_NEIGHBOURS, len(key_names))):
                pairs.append((in_database(session, other.image), key_names[j]))
    return pairs


def keyframe_names(keyframes: pd.DataFrame, session: str) -> list[str]:
    """Database names of the keyframes in time order."""
    key = keyframes.loc[keyframes["usable"] & keyframes["keyframe"]].sort_values(["t", "image"])
    return [in_database(session, image) for image in key["image"]]


def reference_partners(reference: str, key_names: list[str], similar: Mapping[str, list[str]],
                       settings: MatchSettings) -> list[str]:
    """The keyframes a reference image is matched with: the `sfm.reference_pairs` most like it
    (in time order), or every keyframe when that is 0 or the session has no more."""
    wanted = settings.reference_pairs
    if wanted == 0 or wanted >= len(key_names):
        return key_names
    keyframes = set(key_names)
    chosen = set([name for name in similar[reference] if name in keyframes][:wanted])
    return [name for name in key_names if name in chosen]


def loop_pairs(key_names: list[str], similar: Mapping[str, list[str]],
               settings: MatchSettings) -> list[tuple[str, str]]:
    """Each keyframe with the `sfm.loop_pairs` keyframes most like it that lie further apart in
    time than the sequential overlap, each pair once, earlier keyframe first."""
    wanted, overlap = settings.loop_pairs, settings.overlap
    order = {name: i for i, name in enumerate(key_names)}
    pairs = set()
    for i, name in enumerate(key_names if wanted else []):
        far = [order[other] for other in similar[name] if other in order and abs(order[other] - i) > overlap]
        pairs.update((min(i, j), max(i, j)) for j in far[:wanted])
    return [(key_names[i], key_names[j]) for i, j in sorted(pairs)]


def retrieve(database: Path, key_names: list[str], references: list[str], settings: MatchSettings,
             num_threads: int) -> dict[str, list[str]]:
    """The most similar images of each reference image and keyframe that the pairs need."""
    queries = references if 0 < settings.reference_pairs < len(key_names) else []
    queries = queries + (key_names if settings.loop_pairs else [])
    if not queries:
        return {}
    # Enough ranks that, after the references, the other images and a keyframe's own sequential
    # neighbours are passed over, the wanted number of keyframes remains.
    per_keyframe = len(database_images(database)) / len(key_names)
    wanted = max(settings.reference_pairs, settings.loop_pairs + 2 * settings.overlap)
    num_images = int(np.ceil(wanted * per_keyframe)) + len(references)
    with tempfile.TemporaryDirectory(dir=database.parent, prefix="vocabulary-") as work:
        vocabulary = Path(work) / "vocabulary.bin"
        build_vocabulary(database, vocabulary, settings.vocabulary_words, settings.seed, num_threads)
        log.info("ranking the %d images most like each of %d images", num_images, len(queries))
        return most_similar(database, vocabulary, queries, num_images)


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


def main(features_db: Path | str, keyframes_path: Path | str, session: str, database: Path | str,
         pairs_path: Path | str, settings: MatchSettings, num_threads: int) -> dict:
    """Copy the features database to `database` and add the verified matches to it."""
    database = Path(shutil.copyfile(features_db, database))
    references = [name for name in database_images(database) if is_reference(name)]
    keyframes = pd.read_parquet(keyframes_path)
    if settings.matcher == "exhaustive":
        pairs = list(combinations(database_images(database), 2))
    else:
        similar = retrieve(database, keyframe_names(keyframes, session), references, settings, num_threads)
        pairs = image_pairs(keyframes, session, references, settings, similar)
    write_pairs(pairs, pairs_path)
    if settings.matcher == "exhaustive":
        log.info("matching all image pairs (%d threads)", num_threads)
        pycolmap.match_exhaustive(database, matching_options=matching_options(num_threads),
                                  verification_options=verification_options(settings.seed),
                                  device=pycolmap.Device.cpu)
    else:
        log.info("matching %d image pairs from %s (%d threads)", len(pairs), pairs_path, num_threads)
        pycolmap.match_image_pairs(database, matching_options=matching_options(num_threads),
                                   pairing_options=pycolmap.ImportedPairingOptions(match_list_path=pairs_path),
                                   verification_options=verification_options(settings.seed),
                                   device=pycolmap.Device.cpu)
    rewrite_in_key_order(database)
    return _summary(database, references)


def verified_pairs(database: Path | str) -> tuple[list[str], dict[frozenset[str], int]]:
    """Every image name in a COLMAP database, and the name pairs with a verified two-view geometry
    (pair -> inliers)."""
    db = pycolmap.Database.open(database)
    try:
        names = {image.image_id: image.name for image in db.read_all_images()}
        pair_ids, inliers = db.read_two_view_geometry_num_inliers()
    finally:
        db.close()
    return list(names.values()), {frozenset(names[i] for i in pycolmap.pair_id_to_image_pair(pair_id)): int(count)
                                  for pair_id, count in zip(pair_ids, inliers) if count > 0}


def _summary(database: Path | str, references: list[str]) -> dict:
    """Verified pairs in all, and per reference image (one without any will not register)."""
    images, pairs = verified_pairs(database)
    verified = Counter(name for pair in pairs for name in pair)
    per_reference = {ref: verified[ref] for ref in references}
    for ref, count in per_reference.items():
        if count == 0:
            log.warning("reference image %s has no verified match: it cannot register", ref)
    summary = {"verified_pairs": len(pairs),
               "images_without_verified_pair": sorted(set(images) - set(verified)),
               "verified_pairs_per_reference": per_reference}
    log.info("matching: %s", summary)
    return summary
